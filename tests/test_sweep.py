"""`biped sweep` on a local Ray with two workers (no DDS): its rows equal the same runs made serially with
run_scenario_loop, every metrics key but the wall times; a run past --timeout is a row; a worker killed in
the middle of a run is a row and the sweep goes on; Ctrl-C (SIGINT to the command's process group, as a
terminal sends it) keeps the rows finished so far as valid JSON lines."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml
from biped_bringup.loop_runner import run_scenario_loop
from biped_bringup.sweep import WALL_TIME_KEYS, run_sweep
from biped_bringup.sweep_report import read_rows
from biped_bringup.sweep_variants import expand, parse_grid, variant_scenario

SCENARIO = Path(__file__).resolve().parent / "scenarios" / "random_stairs_short.yaml"
NAME = "random_stairs_short"


def test_sweep_rows_equal_serial_runs(tmp_path):
    """2 seeds x 2 grid values on two Ray workers = the four serial plain-loop runs, bit for bit."""
    raw = yaml.safe_load(SCENARIO.read_text())
    variants = expand([0, 1], [], parse_grid(["mpc_node.swing_apex_height=0.08,0.10"]))
    res = run_sweep(raw, variants, tmp_path / "sweep", name=NAME, workers=2)
    assert not res.interrupted and res.resources["cpus"] == 2
    rows = read_rows(tmp_path / "sweep" / "runs.jsonl")
    assert rows == json.loads(json.dumps(res.rows))
    assert sorted(r["run"] for r in rows) == [0, 1, 2, 3]
    by_run = {r["run"]: r for r in rows}
    for v in variants:
        row = by_run[v.run]
        assert row["error"] is None and row["seed"] == v.seed
        assert row["overrides"] == {"mpc_node.swing_apex_height": float(v.settings[0].split("=")[1])}
        scenario, overrides = variant_scenario(raw, v, NAME)
        serial = json.loads(json.dumps(run_scenario_loop(scenario, overrides=overrides)))
        compared = serial.keys() - WALL_TIME_KEYS
        assert len(compared) > 20
        assert {k: row[k] for k in compared} == {k: serial[k] for k in compared}, f"run {v.run}"
    # the seed and the grid value each change the run (the terrain, the swing)
    assert by_run[0]["distance_x_m"] != by_run[2]["distance_x_m"]
    assert by_run[0]["distance_x_m"] != by_run[1]["distance_x_m"]
    summary = (tmp_path / "sweep" / "summary.md").read_text()
    assert "4 of 4 runs" in summary and "mpc_node.swing_apex_height=0.1 | 2 |" in summary
    assert (tmp_path / "sweep" / "plots" / "pass_rate_per_speed.png").stat().st_size > 0


def test_run_past_timeout_is_a_row(tmp_path):
    """A run that has not returned after --timeout is cancelled (its worker killed) and written as a row."""
    raw = yaml.safe_load(SCENARIO.read_text())
    res = run_sweep(raw, expand([0, 1], [], []), tmp_path / "t", name=NAME, workers=2, timeout_s=0.5)
    rows = read_rows(tmp_path / "t" / "runs.jsonl")
    assert len(rows) == 2 and not res.interrupted
    assert all(r["error"] == "timeout: no result after 0.5 s" and r["passed"] is False for r in rows)
    assert "| timeout: no result after 0.5 s |" in (tmp_path / "t" / "summary.md").read_text()


def test_ctrl_c_keeps_finished_rows(tmp_path):
    out = tmp_path / "int"
    cmd = [sys.executable, "-m", "biped_bringup.cli", "sweep", str(SCENARIO), "--seeds", "0-9",
           "--workers", "2", "--out", str(out)]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    rows_file = out / "runs.jsonl"
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and p.poll() is None and not (
            rows_file.exists() and rows_file.read_text().count("\n") >= 1):
        time.sleep(0.2)
    assert p.poll() is None, p.communicate()
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    rows = read_rows(rows_file)  # every line a JSON object
    assert rows_file.read_text().endswith("\n")
    assert 1 <= len(rows) < 10
    assert all(r["error"] is None for r in rows), [r["error"] for r in rows]  # no interrupted run as a row
    assert "(interrupted)" in (out / "summary.md").read_text()
    assert json.loads((out / "sweep.json").read_text())["interrupted"] is True
    assert "interrupted after" in err


def _descendants(pid: int) -> list[int]:
    """The pids below process `pid` (from /proc: each process's parent)."""
    parent = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parent[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    out, frontier = [], [pid]
    while frontier:
        kids = [c for c, p in parent.items() if p in frontier]
        out += kids
        frontier = kids
    return out


def _running_task(pid: int) -> int | None:
    """A Ray worker below process `pid` that is executing a run (Ray names the process after the task)."""
    for child in _descendants(pid):
        try:
            if b"ray::run_variant" in Path(f"/proc/{child}/cmdline").read_bytes():
                return child
        except OSError:
            continue
    return None


def test_killed_worker_is_a_row(tmp_path):
    """SIGKILL of the worker executing a run: that run is a row with Ray's error, the others finish."""
    out = tmp_path / "kill"
    cmd = [sys.executable, "-m", "biped_bringup.cli", "sweep", str(SCENARIO), "--seeds", "0-3",
           "--workers", "2", "--out", str(out)]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60.0
    victim = None
    while victim is None and time.monotonic() < deadline and p.poll() is None:
        victim = _running_task(p.pid)
        time.sleep(0.1)
    assert victim is not None, p.communicate()
    os.kill(victim, signal.SIGKILL)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    rows = read_rows(out / "runs.jsonl")
    assert sorted(r["run"] for r in rows) == [0, 1, 2, 3]
    crashed = [r for r in rows if r["error"] is not None]
    assert len(crashed) == 1 and "Worker" in crashed[0]["error"] and crashed[0]["passed"] is False, crashed
    assert all("distance_x_m" in r for r in rows if r["error"] is None)
