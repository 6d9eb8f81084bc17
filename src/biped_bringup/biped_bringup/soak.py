"""`biped bench soak`: a long lockstep walk in place on the node graph, with the resident memory of every node
sampled (issue 13, item 5). No rclpy here (cli.py passes its ROS client).

    biped bench soak --minutes 10 [--out DIR] [--json FILE] [--period 10]

Runs ``biped run`` (runner.run, recorded, reported) of a walk in place lasting ``--minutes`` of sim time,
while a thread reads every ``--period`` s wall the resident set size (VmRSS in /proc/<pid>/status, summed
over the node's process group) of each node the launcher started (pids from DIR/logs/launcher.log). Reports
per node the RSS after the first minute of wall time (the warm-up: imports, first QP builds, DDS buffers)
and at the end, and the growth between them in percent (issue 13 wants < 5 %); the samples go to the JSON.
Exit code: the run's, or 3 if a node's growth is 5 % or more.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from biped_bringup.runner import RunClient, run

GROWTH_LIMIT_PCT = 5.0
WARMUP_S = 60.0  # s wall: the baseline sample is the first one after this


def group_rss_kb(pgid: int) -> int:
    """kB resident of every process of process group ``pgid`` (0 if none is left)."""
    total = 0
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            stat = Path(f"/proc/{d}/stat").read_text()
            if int(stat.rsplit(")", 1)[1].split()[2]) != pgid:
                continue
            for line in Path(f"/proc/{d}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1])
        except (OSError, ValueError, IndexError):
            continue
    return total


def _pids(log: Path) -> dict[str, int]:
    try:
        text = log.read_text()
    except OSError:
        return {}
    return {name: int(pid) for name, pid in re.findall(r"started (\S+) \(pid (\d+)\)", text)}


def summarize(samples: list[tuple[float, dict[str, int]]], warmup_s: float = WARMUP_S) -> dict[str, Any]:
    """{node: {"rss_start_kb", "rss_end_kb", "growth_pct"}} from (wall s since start, {node: kB}) samples:
    start = the first sample at or after ``warmup_s`` (the first sample if none is), end = the last."""
    out: dict[str, Any] = {}
    nodes = sorted({n for _, s in samples for n in s})
    for n in nodes:
        series = [(t, s[n]) for t, s in samples if s.get(n)]
        if not series:
            continue
        start = next((v for t, v in series if t >= warmup_s), series[0][1])
        end = series[-1][1]
        out[n] = {"rss_start_kb": start, "rss_end_kb": end,
                  "growth_pct": round(100.0 * (end - start) / start, 2) if start else None}
    return out


def main(argv: Sequence[str], client: RunClient) -> int:
    p = argparse.ArgumentParser(prog="biped bench soak", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--minutes", type=float, default=10.0, help="sim time of the walk in place (minutes)")
    p.add_argument("--period", type=float, default=10.0, help="s wall between two memory samples")
    p.add_argument("--warmup", type=float, default=WARMUP_S, help="s wall before the baseline sample")
    p.add_argument("--out", help="run directory (default: a temporary one)")
    p.add_argument("--json", help="write the samples and the summary here")
    a = p.parse_args(argv)
    out = Path(a.out) if a.out else Path(tempfile.mkdtemp(prefix="biped_soak_"))
    out.mkdir(parents=True, exist_ok=True)
    scenario = out / "soak.yaml"
    scenario.write_text(yaml.safe_dump({
        "name": "soak", "description": f"walk in place {a.minutes} min (biped bench soak)",
        "duration": 60.0 * a.minutes, "gait": "walk", "model": 3, "commands": [{"t": 0.0}]}))
    samples: list[tuple[float, dict[str, int]]] = []
    done = threading.Event()
    t0 = time.monotonic()

    def sample() -> None:
        while not done.wait(a.period):
            pids = _pids(out / "run" / "logs" / "launcher.log")
            samples.append((time.monotonic() - t0, {n: group_rss_kb(pid) for n, pid in pids.items()}))

    thread = threading.Thread(target=sample, daemon=True)
    thread.start()
    try:
        code = run(scenario, out / "run", client, plots=False)
    finally:
        done.set()
        thread.join(timeout=5.0)
    wall = time.monotonic() - t0
    summary = summarize(samples, a.warmup)
    print(f"soak: {a.minutes} min of sim time in {wall:.0f} s wall, {len(samples)} samples, exit code {code}")
    for n, v in summary.items():
        print(f"  {n:<16} RSS {v['rss_start_kb'] / 1024:7.1f} -> {v['rss_end_kb'] / 1024:7.1f} MB"
              f"   growth {v['growth_pct']} %")
    if a.json:
        Path(a.json).write_text(json.dumps({"minutes": a.minutes, "wall_s": wall, "exit_code": code,
                                            "summary": summary, "samples": samples}, indent=2) + "\n")
    grew = any((v["growth_pct"] or 0.0) >= GROWTH_LIMIT_PCT for v in summary.values())
    return code if code else (3 if grew else 0)
