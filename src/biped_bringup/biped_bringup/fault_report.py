"""metrics.json of a run that a node fault stopped early (`biped run`): the report of the bag up to the fault,
plus what happened. No rclpy.

The supervisor (runner.GraphSession) stops the run when a node exits, is stopped (SIGSTOP) or the sim makes
no progress; every other node is then stopped in order, the recorder last with SIGINT, so that it drains
and closes its bag: the bag is complete up to the fault. When the recorder itself was SIGKILLed only its
closed segments are readable (bagio.SegmentedBagWriter: metadata.yaml lists them); its open segment (at
most ``segment_seconds`` of sim time or ``segment_wall_seconds`` of wall time) and everything after the kill
are lost, and the report says how much sim time the bag still covers (`bag_complete` false: also when the
kill came while it closed a segment and so left none open; `biped bag-recover` closes an open one).

metrics.json then holds the usual metrics of what was recorded (report.report) and a ``run`` object:
``{"exit_code", "fault": {"node", "cause", "sim_time_s"} | None, "respawns": {node: n},
"bag_complete": bool, "recorded_sim_time_s", "note"}``; with no closed segment at all only ``run`` (and
``scenario``) are written.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from biped_bringup.bagio import BagError, bag_info
from biped_bringup.report import report


def run_summary(out: Path, code: int, fault: Mapping[str, Any] | None, respawns: Mapping[str, int],
                plots: bool = False, echo: Callable[[str], None] = print) -> dict[str, Any]:
    """Write ``out/metrics.json`` for a run that ended with exit code ``code`` after ``fault`` (or with
    ``respawns``; module docstring) from ``out/bag``; returns the metrics."""
    bag = out / "bag"
    # the recorder's process: its own, or the sim's when it records there (sim_container, --record-in-sim)
    recorder_lost = fault is not None and fault.get("node") in ("recorder_node", "sim_container")
    run: dict[str, Any] = {"exit_code": code, "fault": dict(fault) if fault else None,
                           "respawns": dict(respawns)}
    try:
        info = bag_info(bag)
    except BagError as e:
        run.update(bag_complete=False, recorded_sim_time_s=0.0, note=f"nothing recoverable: {e}")
        m: dict[str, Any] = {"scenario": out.name, "run": run}
        _write(out, m)
        echo(f"run: {run['note']}; wrote {out / 'metrics.json'}")
        return m
    # a dead recorder recorded nothing after it died, whether or not it had a segment open at that moment
    # (killed while closing one, between its close and the next open, it leaves none)
    complete = not info.unclosed and not recorder_lost
    m = report(bag, out, plots=plots)
    recorded = float(m.get("sim_time_s") or 0.0)  # of the sim's state in the bag (not the commands' stamps,
    run.update(bag_complete=complete, recorded_sim_time_s=round(recorded, 3))  # published ahead of /clock)
    if recorder_lost or not complete:
        run["note"] = (f"the recorder did not close its bag: its closed segments are readable and cover "
                       f"{recorded:.2f} s of sim time; the open segment ({len(info.unclosed)} file(s)) and "
                       "everything after the recorder's end are lost")
    else:
        run["note"] = f"the bag is complete up to the end of the run ({recorded:.2f} s of sim time)"
    m["run"] = run
    _write(out, m)
    echo(f"run: {run['note']}; wrote {out / 'metrics.json'}")
    return m


def _write(out: Path, m: Mapping[str, Any]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
