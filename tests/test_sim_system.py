"""System tests of sim_node: the install-space executable with a responder process, each test on a
ROS_DOMAIN_ID of its own (conftest.py's ros_domain).

- zero torque: /joint_states at 1 kHz of sim time (stamps 1 ms apart, none missing), the robot falls, the fall
  is reported on /sim/events and in /diagnostics, "done" at ``duration`` and exit code 0;
- two lockstep runs with the same scripted torques give identical joint trajectories;
- NaN, wrong-length and unknown-name commands are refused and counted, a permutation of the names is not,
  and the sim keeps stepping.
Needs the workspace environment (``make test`` sources scripts/env.sh).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from installed import requires_install

ROOT = Path(__file__).resolve().parents[1]
SIM = ROOT / "ros2_ws/install/biped_sim/lib/biped_sim/sim_node"
RESPONDER = ROOT / "tests/sim_responder.py"
PARAMS = ROOT / "src/biped_bringup/config/sim_node.yaml"

pytestmark = [requires_install(SIM), pytest.mark.usefixtures("ros_domain")]


def run_sim(tmp_path: Path, mode: str, duration: float, tag: str, *params: str) -> dict:
    """Start sim_node (params file + overrides) and the responder; return what the responder recorded."""
    env = dict(os.environ)  # ROS_DOMAIN_ID: the test's own (conftest ros_domain)
    out = tmp_path / f"{tag}.json"
    sim_log = open(tmp_path / f"{tag}.sim.log", "w")
    resp = subprocess.Popen(
        [sys.executable, str(RESPONDER), str(out), "--mode", mode, "--timeout", "60"],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.STDOUT,
    )
    sim = subprocess.Popen(
        [
            str(SIM),
            "--ros-args",
            "--params-file",
            str(PARAMS),
            "-p",
            f"duration:={duration}",
            *[a for p in params for a in ("-p", p)],
        ],
        env=env,
        cwd=tmp_path,
        stdout=sim_log,
        stderr=subprocess.STDOUT,
    )
    try:
        sim_rc = sim.wait(timeout=90)
        resp_rc = resp.wait(timeout=30)
    finally:
        for p in (sim, resp):
            if p.poll() is None:
                p.kill()
                p.wait()
        sim_log.close()
    log = (tmp_path / f"{tag}.sim.log").read_text()
    assert sim_rc == 0, f"sim_node exit code {sim_rc}:\n{log}"
    assert resp_rc == 0, f"responder saw no 'done' event (exit code {resp_rc}); sim log:\n{log}"
    rec = json.loads(out.read_text())
    rec["sim_log"] = log
    return rec


def unique_ticks(rec: dict) -> tuple[list[int], list[list[float]]]:
    """Ticks in arrival order with the re-published state 0 (discovery) counted once."""
    ticks, pos, seen = [], [], set()
    for k, q in zip(rec["ticks"], rec["positions"], strict=True):
        if k not in seen:
            seen.add(k)
            ticks.append(k)
            pos.append(q)
    return ticks, pos


def test_zero_torque_1khz_fall_reported(tmp_path):
    rec = run_sim(tmp_path, "zero", 1.5, "zero")
    ticks, _ = unique_ticks(rec)
    assert ticks == list(range(0, 1501))  # every 1 ms stamp of sim time, in order, none missing
    assert rec["done"] and rec["events"][-1] == {"event": "done", "t": 1.5, "tick": 1500}
    falls = [e for e in rec["events"] if e["event"] == "fall"]
    assert len(falls) == 1 and 0 < falls[0]["tick"] < 1500
    assert falls[0]["height"] < 0.25 or falls[0]["tilt_deg"] > 60.0
    d = rec["diagnostics"]
    assert d["fell"] == "true" and d["tick"] == "1500" and d["refused_commands"] == "0"
    assert d["timeouts"] == "0"
    assert "fall" in rec["sim_log"]  # logged too
    # /diagnostics: one status per 0.1 s of sim time (stamps 0, 100, ..., 1500, and the final one at "done";
    # wall heartbeats, "(no sim tick ...)", come only while no tick does), OK before the fall, ERROR from it
    hist = [h for h in rec["diagnostics_history"] if "no sim tick" not in h[2]]
    stamps = [k for k, _, _ in hist if k > 0]
    assert stamps == list(range(100, 1501, 100)) + [1500], rec["diagnostics_history"]
    fall_tick = falls[0]["tick"]
    assert all(level == 0 for k, level, _ in hist if 0 < k < fall_tick), hist
    after = [(level, message) for k, level, message in hist if k >= fall_tick + 100]
    assert after and all(level == 2 and message.startswith("fell") for level, message in after), hist
    print(f"lockstep with a zero-torque responder: {1500 / rec['wall_s']:.0f} ticks/s")


def test_frames_and_robot_description(tmp_path):
    """/robot_description is the generated URDF, /tf_static its fixed joints, /tf every 5 ms of sim time
    (odom -> base_link and every joint), all received by a node started before the sim."""
    from biped_sim.urdf import KinematicTree, load_robot_model, robot_urdf

    rec = run_sim(tmp_path, "zero", 0.3, "frames")
    assert rec["robot_description"] == robot_urdf()
    tree = KinematicTree(load_robot_model())
    assert sorted(map(tuple, rec["tf_static"])) == sorted((j.parent, j.child) for j in tree.fixed)
    assert rec["tf_frames"] == [["odom", "base_link"]] + [[j.parent, j.child] for j in tree.revolute]
    ticks = sorted(set(rec["tf_ticks"]))  # tick 0 is re-published while the sim waits for its first command
    assert ticks == list(range(0, 301, 5)), ticks


def test_two_lockstep_runs_identical(tmp_path):
    a = run_sim(tmp_path, "wave", 0.6, "a")
    b = run_sim(tmp_path, "wave", 0.6, "b")
    ta, qa = unique_ticks(a)
    tb, qb = unique_ticks(b)
    assert ta == tb == list(range(0, 601))
    assert qa == qb  # bit-identical joint positions at every tick
    assert qa[600] != qa[0]  # and the torques did move the joints


def test_bad_commands_refused_and_sim_keeps_stepping(tmp_path):
    rec = run_sim(tmp_path, "bad", 0.3, "bad")
    ticks, _ = unique_ticks(rec)
    assert ticks == list(range(0, 301))
    d = rec["diagnostics"]
    # NaN at ticks 10-14, 9 efforts at 20-24, an unknown joint at 30-34; reversed names at 40-44 are fine
    assert d["refused_commands"] == "15"
    assert d["tick"] == "300"
    assert "refused a /joint_command message [non_finite]" in rec["sim_log"]  # biped_ros.refusals
    assert "REFUSED_NONFINITE" in rec["sim_log"]


def test_lockstep_timeout_counted_and_sim_steps_on(tmp_path):
    """Only tick 0 is answered: every later tick steps after lockstep_timeout (0.05 s) and is counted."""
    rec = run_sim(tmp_path, "once", 0.02, "once", "lockstep_timeout:=0.05")
    ticks, _ = unique_ticks(rec)
    assert ticks == list(range(0, 21))
    assert rec["diagnostics"]["timeouts"] == "19"  # ticks 1-19 (tick 0 was answered)
    assert [e["count"] for e in rec["events"] if e["event"] == "timeout"] == list(range(1, 20))


def test_bad_terrain_file_refused_at_start(tmp_path):
    bad = tmp_path / "t.yaml"
    bad.write_text("type: stairs\nstairs:\n  steps:\n    - {length: -0.3, height: 0.05}\n")
    env = dict(os.environ)  # ROS_DOMAIN_ID: the test's own (conftest ros_domain)
    p = subprocess.run(
        [str(SIM), "--ros-args", "-p", f"terrain_file:={bad}"],
        env=env,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2
    assert "stairs.steps[0].length" in p.stderr and "(0.0, 5.0]" in p.stderr
