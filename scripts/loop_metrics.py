"""Plain-loop metrics of every shipped scenario, and the check that a change kept them exactly.

    python scripts/loop_metrics.py OUT.json                     # run all (about 75 s on one core)
    python scripts/loop_metrics.py OUT.json --compare BASE.json  # and list every metric that changed
    python scripts/loop_metrics.py OUT.json --set lowlevel_node.late_extend_speed=0.5 --compare BASE.json
                                                                 # a parameter against the whole set

A refactoring that claims "behaviour unchanged" runs it before (on the parent commit) and after: every
metrics.json key except the wall-time ones (wall_time_s, real_time_factor, mpc_solve_ms) must be equal,
bit for bit. Exit status 1 when --compare finds a difference. Run with the environment loaded
(`source scripts/env.sh`) from the repository root.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

WALL_TIME_KEYS = frozenset({"wall_time_s", "real_time_factor", "mpc_solve_ms"})
SCENARIOS = Path(__file__).resolve().parents[1] / "src" / "biped_bringup" / "scenarios"


def run_all(overrides: list[str] | None = None) -> dict[str, dict]:
    from biped_bringup.loop_runner import parse_overrides, run_scenario_loop
    from biped_bringup.scenario import load_scenario

    out = {}
    for f in sorted(SCENARIOS.glob("*.yaml")):
        out[f.stem] = run_scenario_loop(load_scenario(f), overrides=parse_overrides(overrides or []))
        print(f"{f.stem}: fell {out[f.stem]['fell']}", flush=True)
    return out


def differences(base: dict[str, dict], new: dict[str, dict]) -> list[str]:
    """One line per scenario missing on either side and per metric whose value changed."""
    lines = []
    for name in sorted(set(base) | set(new)):
        if name not in base or name not in new:
            lines.append(f"{name}: only in {'the new run' if name in new else 'the base'}")
            continue
        for key in sorted((set(base[name]) | set(new[name])) - WALL_TIME_KEYS):
            if base[name].get(key) != new[name].get(key):
                lines.append(f"{name}.{key}: {base[name].get(key)!r} -> {new[name].get(key)!r}")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", help="JSON file of {scenario: metrics}")
    ap.add_argument("--compare", metavar="BASE.json", help="a previous output to compare with")
    ap.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                    help="a node parameter for every run (as biped loop --set); repeatable")
    a = ap.parse_args(argv)
    results = run_all(a.set)
    Path(a.out).write_text(json.dumps(results, indent=1, default=str) + "\n")
    if not a.compare:
        return 0
    base = json.loads(Path(a.compare).read_text())
    new = json.loads(Path(a.out).read_text())  # the same JSON round trip as the base went through
    diff = differences(base, new)
    print("\n".join(diff) if diff else f"identical: {len(new)} scenarios, every metric but wall times")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
