"""Instructions per plain-loop tick, counted by valgrind (callgrind): a speed figure the machine's load does
not move, for comparing two versions of the cores on a shared machine.

    python scripts/loop_instructions.py                          # walk_0p5, ticks 200-700, this tree
    python scripts/loop_instructions.py --against HEAD~3         # also that commit's packages, and the ratio

It runs the scenario's plain loop (`PlainLoop`, as `biped loop` does, command and posture profiles included)
under `valgrind --tool=callgrind` twice, to tick FROM and to tick TO, and prints (Ir(TO) - Ir(FROM)) / (TO -
FROM): the instructions of the ticks in between, without the start-up (imports, model compilation). With
--against REV the Python packages of that commit (`git archive REV src/...`) come first on PYTHONPATH for a
second measurement. Each run takes about a minute per 500 ticks (valgrind is ~50x slower). Instructions are
not time (a cache miss costs no instruction), but for this Python-bound loop they follow the CPU time of a
quiet machine closely. Needs valgrind (Debian: apt install valgrind) and the environment loaded (`source
scripts/env.sh`), from the repository root.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("biped_core", "biped_gait", "biped_mpc", "biped_sim", "biped_bringup")
RUN = """
import sys
from pathlib import Path
from biped_bringup.loop_runner import PlainLoop
from biped_bringup.scenario import load_scenario
sc = load_scenario(Path(sys.argv[1]))
loop = PlainLoop(sc)
while loop.tick < int(sys.argv[2]):
    loop.control(sc.command_at(loop.t), sc.posture_at(loop.t))
    if loop.advance():
        raise SystemExit("fell at tick %d" % loop.tick)
"""


def instructions(scenario: Path, ticks: int, pythonpath: str, workdir: Path) -> int:
    """Instructions (callgrind's Ir, all processes) of a plain-loop run to `ticks`."""
    env = dict(os.environ, PYTHONPATH=pythonpath)
    out = subprocess.run(["valgrind", "--tool=callgrind", "--trace-children=yes",
                          f"--callgrind-out-file={workdir}/callgrind.%p", sys.executable, "-c", RUN,
                          str(scenario), str(ticks)], env=env, capture_output=True, text=True, check=False)
    counts = [int(c.replace(",", "")) for c in re.findall(r"Collected : ([\d,]+)", out.stderr)]
    if out.returncode != 0 or not counts:
        raise SystemExit(f"valgrind run to tick {ticks} failed (exit {out.returncode}):\n"
                         f"{out.stderr[-2000:]}")
    return sum(counts)


def per_tick(scenario: Path, first: int, last: int, pythonpath: str, workdir: Path) -> float:
    return (instructions(scenario, last, pythonpath, workdir)
            - instructions(scenario, first, pythonpath, workdir)) / (last - first)


def archived_packages(rev: str, dest: Path) -> str:
    """PYTHONPATH entries holding commit `rev`'s Python packages (extracted from `git archive`)."""
    paths = [f"src/{p}/{p}" for p in PACKAGES]
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, *paths], capture_output=True,
                             check=False)
    if archive.returncode != 0:
        raise SystemExit(f"git archive {rev}: {archive.stderr.decode().strip()}")
    dest.mkdir(parents=True, exist_ok=True)
    tar_path = dest / "packages.tar"
    tar_path.write_bytes(archive.stdout)
    with tarfile.open(tar_path) as tar:
        tar.extractall(dest, filter="data")
    return os.pathsep.join(str(dest / "src" / p) for p in PACKAGES)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="walk_0p5", help="a shipped scenario's name (default walk_0p5)")
    p.add_argument("--from", dest="first", type=int, default=200, help="first tick counted (default 200)")
    p.add_argument("--to", dest="last", type=int, default=700, help="last tick counted (default 700)")
    p.add_argument("--against", metavar="REV", help="also measure this commit's packages")
    a = p.parse_args()
    if shutil.which("valgrind") is None:
        print("valgrind not found (Debian: apt install valgrind)", file=sys.stderr)
        return 1
    if not 0 <= a.first < a.last:
        print("--from must be >= 0 and below --to", file=sys.stderr)
        return 2
    scenario = ROOT / "src" / "biped_bringup" / "scenarios" / f"{a.scenario}.yaml"
    base = os.environ.get("PYTHONPATH", "")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        here = per_tick(scenario, a.first, a.last, base, work)
        print(f"{a.scenario} ticks {a.first}-{a.last}: {here / 1e6:.3f} M instructions per tick (this tree)",
              flush=True)
        if a.against:
            old_path = archived_packages(a.against, work / "old") + os.pathsep + base
            old = per_tick(scenario, a.first, a.last, old_path, work)
            print(f"{a.scenario} ticks {a.first}-{a.last}: {old / 1e6:.3f} M instructions per tick "
                  f"({a.against}); this tree / {a.against} = {here / old:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
