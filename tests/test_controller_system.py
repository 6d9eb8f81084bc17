"""System tests of the controller graph (sim_node, estimator_node, mpc_node, lowlevel_node, recorder_node as
separate processes, lockstep, on a ROS_DOMAIN_ID of this module's own; conftest.py's graph_run and
runner.GraphSession start them), judged from ground truth and the bag.

- stand 3 s then walk 3 s at 0.3 m/s (tests/scenarios/stand3_walk3.yaml): the scenario format has no gait
  schedule, so the run starts in gait ``stand`` (double support) and this file's helper process publishes
  std_msgs/String "walk" on the mpc_node's ``/gait_cmd`` at sim t in [2.75, 2.9] s; the scheduler switches at
  the next cycle boundary, t = 3.0 s (checked on /gait_state). The command ramps 0 -> 0.3 m/s over 3.0-3.5 s.
  No fall, mean forward velocity over the last 1.5 s within 0.05 m/s of 0.3 (from /ground_truth/odom),
  trunk height in [0.45, 0.55] m, no torque limit violation, no MPC failure, estimator "kf".
- NaN / inf on /cmd_vel during a standing run: refused (mpc_node's /diagnostics ``cmd_refused`` counts every
  one), the robot keeps standing, nothing non-finite on /joint_command or /foot_wrenches. A /cmd_vel_stamped
  stamped 60 s ahead is refused (``stamped_refused``) and a volatile publisher on that transient-local topic
  is reported in mpc_node's log.
- the low-level watchdog: mpc_node is SIGKILLed mid-run; the low level keeps answering every tick (its
  lockstep plan wait times out), goes to JointCommand.MODE_SAFE_DAMPING exactly when the last plan is older
  than max_plan_age (90 ticks), publishes damping torques -d*dq (finite, within the limit) and says
  "safe mode" on /diagnostics.

Helper: ``python tests/test_controller_system.py helper OUT.json [--gait T0 T1 NAME] [--bad-cmd T...]
[--exit-at T] [--until-safe N]`` (an rclpy node following /clock).
Skipped ONLY when the executables are not installed.
About 1.5 min of wall time on a loaded 2-core machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from installed import ROOT, requires_install

SCENARIOS = ROOT / "tests/scenarios"
pytestmark = requires_install()

# bad /cmd_vel messages: (vx, vy, wz)
BAD_CMDS = [(math.nan, 0.0, 0.0), (math.inf, 0.0, 0.0), (0.0, -math.inf, 0.0), (0.0, 0.0, math.nan),
            (math.nan, math.nan, math.nan)]


def _tick(m) -> int:
    return m.header.stamp.sec * 1000 + m.header.stamp.nanosec // 1_000_000


def _start_helper(tmp: Path, *args: str) -> tuple[subprocess.Popen, Path]:
    """The helper process (helper_main), on the ROS_DOMAIN_ID of os.environ (ros_domain_module)."""
    out = tmp / "helper.json"
    log = open(tmp / "helper.log", "w")
    p = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "helper", str(out), *args],
                         stdout=log, stderr=subprocess.STDOUT)
    return p, out


def _stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def biped_run(graph_run, tmp: Path, scenario: Path, *helper_args: str) -> tuple[Path, dict, dict]:
    """`biped run` (conftest's graph_run) with the helper on the same domain; returns (run dir, metrics,
    what the helper did)."""
    helper, helper_out = _start_helper(tmp, *helper_args)
    try:
        r = graph_run(scenario, tmp / "r")
        assert r.code == 0, r.output[-3000:]
        helper.wait(timeout=30)  # it leaves on the sim's "done" event
    finally:
        _stop(helper)
    assert helper_out.exists(), (tmp / "helper.log").read_text()
    return r.out, r.metrics, json.loads(helper_out.read_text())


def last_diagnostics(bag: dict) -> dict[str, list[tuple[int, str, dict[str, str]]]]:
    """status name -> [(stamp tick, message, values)] in bag order."""
    out: dict[str, list] = {}
    for _, arr in bag.get("/diagnostics", []):
        for st in arr.status:
            vals = {kv.key: kv.value for kv in st.values}
            out.setdefault(st.name, []).append((_tick(arr), st.message, vals))
    return out


def assert_finite_outputs(bag: dict) -> None:
    jc = bag["/joint_command"]
    assert jc and all(np.all(np.isfinite(m.effort)) and len(m.effort) == 10 for _, m in jc)
    fw = bag["/foot_wrenches"]
    assert fw
    for _, m in fw:
        vals = [v for f in m.feet for v in (f.force.x, f.force.y, f.force.z, f.moment.x, f.moment.y,
                                            f.moment.z, f.moment_y, f.moment_z, f.foot_yaw)]
        assert np.all(np.isfinite(vals)), (m.tick, vals)


# ---------------------------------------------------------------------------------------------------------
def test_stand_then_walk_0p3(tmp_path: Path, graph_run) -> None:
    from biped_bringup.bagio import read_bag
    from biped_bringup.metrics import rotation_matrices

    run, m, helper = biped_run(graph_run, tmp_path, SCENARIOS / "stand3_walk3.yaml",
                               "--gait", "2.75", "2.9", "walk")
    assert helper["gait_sent"], helper
    assert (m["fell"], m["estimator"], m["gait"]) == (False, "kf", "stand"), m
    assert m["sim_time_s"] == pytest.approx(6.0, abs=0.01)
    assert m["torque_limit_violations"] == 0, m["max_abs_torque_nm"]
    assert m["mpc_failures"] == 0 and m["mpc_updates"] >= 190
    bag = read_bag(run / "bag",
                   topics=["/ground_truth/odom", "/gait_state", "/joint_command", "/foot_wrenches"])
    # the gait switch happened at the cycle boundary 3.0 s, not before
    gaits = {int(g.tick): g.gait for _, g in bag["/gait_state"]}
    assert {g for k, g in gaits.items() if k < 3000} == {"stand"}, sorted(gaits.items())[-120:-95]
    assert {g for k, g in gaits.items() if k >= 3000} == {"walk"}
    odom = bag["/ground_truth/odom"]
    t = np.array([_tick(o) * 1e-3 for _, o in odom])
    z = np.array([o.pose.pose.position.z for _, o in odom])
    quat = np.array([[o.pose.pose.orientation.w, o.pose.pose.orientation.x, o.pose.pose.orientation.y,
                      o.pose.pose.orientation.z] for _, o in odom])
    v_body = np.array([[o.twist.twist.linear.x, o.twist.twist.linear.y, o.twist.twist.linear.z]
                       for _, o in odom])  # nav_msgs/Odometry: the twist in child_frame_id (base_link)
    v = np.einsum("nij,nj->ni", rotation_matrices(quat), v_body)
    heading = rotation_matrices(quat)[:, :, 0]  # trunk x axis in the world
    heading[:, 2] = 0.0
    heading /= np.linalg.norm(heading, axis=1, keepdims=True)
    forward = np.einsum("ni,ni->n", v, heading)
    assert t[-1] >= 5.99 and t[0] <= 0.3
    last = t >= t[-1] - 1.5
    assert abs(forward[last].mean() - 0.3) <= 0.05, forward[last].mean()
    stand = (t >= 1.0) & (t < 3.0)
    assert np.abs(forward[stand]).mean() < 0.05  # it stood still before the switch
    assert 0.45 <= z.min() and z.max() <= 0.55, (z.min(), z.max())
    assert_finite_outputs(bag)


def test_bad_cmd_vel_refused(tmp_path: Path, graph_run) -> None:
    from biped_bringup.bagio import read_bag

    times = ["0.6", "0.8", "1.0", "1.2", "1.4"]
    run, m, helper = biped_run(graph_run, tmp_path, SCENARIOS / "stand_2s.yaml", "--bad-cmd", *times,
                               "--future-stamped", "0.7")
    sent = helper["bad_sent"]
    assert len(sent) == len(BAD_CMDS), helper
    # a /cmd_vel_stamped 60 s ahead: refused (it would turn the lockstep wait off), and a volatile publisher
    # on the transient-local topic: not connected, which mpc_node says in its log
    assert helper["future_sent"] and helper["future_sent"][1] >= 1 and helper["future_sent"][2] == 0, helper
    assert m["fell"] is False and m["mpc_failures"] == 0 and m["torque_limit_violations"] == 0, m
    assert 0.49 <= m["height_min_m"] and m["height_mean_m"] <= 0.51, m
    bag = read_bag(run / "bag", topics=["/cmd_vel", "/joint_command", "/foot_wrenches", "/diagnostics",
                                        "/ground_truth/odom"])
    # they really went out: the recorder has them next to the runner's zero commands
    bad_in_bag = [c for _, c in bag["/cmd_vel"]
                  if not np.all(np.isfinite([c.linear.x, c.linear.y, c.angular.z]))]
    assert len(bad_in_bag) == len(BAD_CMDS)
    diag = last_diagnostics(bag)["mpc_node"]
    after = [vals for tick, _, vals in diag if tick >= 1500]
    assert after, diag[-3:]
    assert int(after[-1]["cmd_refused"]) == len(BAD_CMDS), after[-1]
    assert int(diag[0][2]["cmd_refused"]) <= int(after[-1]["cmd_refused"])
    assert int(after[-1]["stamped_refused"]) == 1 and int(after[-1]["scripted_timeouts"]) == 0, after[-1]
    mpc_log = (run / "logs/mpc_node.log").read_text()
    assert "incompatible QoS" in mpc_log and "/cmd_vel_stamped" in mpc_log, mpc_log[-2000:]
    assert_finite_outputs(bag)
    assert all(c.mode == 0 for _, c in bag["/joint_command"])  # never the safe mode
    xy = np.array([[o.pose.pose.position.x, o.pose.pose.position.y] for _, o in bag["/ground_truth/odom"]])
    assert np.abs(xy - xy[0]).max() < 0.05  # it stayed where it stood


def test_lowlevel_watchdog_when_mpc_dies(tmp_path: Path, ros_domain_module: str) -> None:
    from biped_bringup.bagio import read_bag
    from biped_bringup.cli import RosRunClient
    from biped_bringup.runner import scenario_session
    from biped_bringup.scenario import load_scenario

    scen = dataclasses.replace(load_scenario(SCENARIOS / "stand_2s.yaml"), duration=3.0)  # an upper bound
    out = tmp_path / "r"
    out.mkdir()
    # shorter lockstep waits once the MPC is gone (the watchdog under test is the plan age, not these waits):
    # the estimator waits for the missing /gait_state on EVERY tick, so with its default 0.5 s the graph
    # would crawl at ~2 ticks/s wall; the sim's own lockstep timeout (1 s) stays above the sum of both waits
    waits = {"estimator_node": {"gait_wait_timeout": 0.05}, "lowlevel_node": {"plan_wait_timeout": 0.1}}
    kill_at, safe_ticks = 0.5, 40
    helper, _ = _start_helper(tmp_path, "--exit-at", str(kill_at))
    watcher = None
    # the order biped run uses (runner.GraphSession): recorder, client, controller, then the sim; left
    # with `with`: sim, controller, then the recorder closes the bag
    with scenario_session(scen, out, RosRunClient(), echo=lambda s: None, overrides=waits) as session:
        try:
            session.start(scen)
            ctrl, sim = session.controller, session.sim
            helper.wait(timeout=120)  # sim time reached kill_at
            mpc = next(r for r in ctrl.running if r.spec.name == "mpc_node")
            os.killpg(mpc.proc.pid, signal.SIGKILL)
            mpc.proc.wait(timeout=10)
            (tmp_path / "helper.json").rename(tmp_path / "helper_kill.json")
            watcher, _ = _start_helper(tmp_path, "--until-safe", str(safe_ticks), "--timeout", "120")
            log = (tmp_path / "helper.log").read_text
            assert watcher.wait(timeout=150) == 0, f"no safe-mode commands: {log()}"
            assert sim.running[0].proc.poll() is None, "sim_node stopped early"
            for r in ctrl.running:
                if r.spec.name != "mpc_node":
                    assert r.proc.poll() is None, f"{r.spec.name} died"
        finally:
            for p in (helper, watcher):
                if p is not None:
                    _stop(p)
    bag = read_bag(out / "bag", topics=["/joint_command", "/joint_states", "/foot_wrenches", "/diagnostics"])
    cmds = {}
    for _, c in bag["/joint_command"]:
        cmds.setdefault(int(c.tick), c)
    ticks = sorted(cmds)
    assert ticks[0] <= 300 and ticks[-1] - ticks[0] + 1 == len(ticks), (ticks[0], ticks[-1], len(ticks))
    last_plan = max(int(w.tick) for _, w in bag["/foot_wrenches"])
    assert kill_at * 1000 - 30 <= last_plan <= ticks[-1] - 30 - safe_ticks + 1, (last_plan, ticks[-1])
    first_safe = min(k for k in ticks if cmds[k].mode == 1)
    # the plan of the next MPC tick never came (plan_wait_timeout): the low level drops the old plan and
    # damps from that tick on, within one MPC period (not only once the plan is max_plan_age = 90 ticks old)
    assert first_safe == last_plan + 30
    assert all(cmds[k].mode == 0 for k in ticks if k < first_safe)
    assert all(cmds[k].mode == 1 for k in ticks if k >= first_safe)  # and it stays: no plan comes back
    # safe mode = joint damping -d*dq of the very state it answers (safe_damping 1 N m s/rad), clamped
    dq = {}
    for _, js in bag["/joint_states"]:
        dq.setdefault(_tick(js), np.asarray(js.velocity))
    for k in ticks:
        eff = np.asarray(cmds[k].effort)
        assert len(eff) == 10 and np.all(np.isfinite(eff)) and np.all(np.abs(eff) <= 33.5), (k, eff)
        if k >= first_safe:
            np.testing.assert_allclose(eff, np.clip(-1.0 * dq[k], -33.5, 33.5), rtol=0, atol=1e-12)
    low = last_diagnostics(bag)["lowlevel_node"]
    assert any(vals["mode"] == "normal" for tick, _, vals in low if tick < last_plan)
    late = [(msg, vals) for tick, msg, vals in low if tick >= first_safe]
    assert late and late[-1][0].startswith("safe mode") and late[-1][1]["mode"] == "safe_damping", low[-3:]
    assert int(late[-1][1]["safe_entries"]) == 1 and int(late[-1][1]["plan_timeouts"]) >= 1, late[-1]
    # /diagnostics levels: OK while it ran normally, ERROR in the safe mode
    levels = [(_tick(arr), int(st.level if isinstance(st.level, int) else st.level[0]))
              for _, arr in bag["/diagnostics"] for st in arr.status if st.name == "lowlevel_node"]
    assert all(level == 0 for tick, level in levels if tick < last_plan - 100), levels[:20]
    assert all(level == 2 for tick, level in levels if tick >= first_safe), levels[-20:]


# ---------------------------------------------------------------------------------------------------------
def helper_main(argv: list[str]) -> int:
    """rclpy node following /clock: publishes /gait_cmd and bad /cmd_vel at given sim times; writes OUT.json
    and exits on the sim's done/fall event, at --exit-at, or after --timeout s wall."""
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--gait", nargs=3, metavar=("T0", "T1", "NAME"))
    ap.add_argument("--bad-cmd", nargs="*", type=float, default=[])
    ap.add_argument("--future-stamped", type=float,
                    help="at this sim time publish /cmd_vel_stamped stamped 60 s ahead (transient local, "
                    "refused by mpc_node) and one from a volatile publisher (not connected)")
    ap.add_argument("--exit-at", type=float)
    ap.add_argument("--until-safe", type=int, help="exit after this many /joint_command in MODE_SAFE_DAMPING")
    ap.add_argument("--timeout", type=float, default=300.0)
    a = ap.parse_args(argv)

    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    rclpy.init()
    node = rclpy.create_node("controller_test_helper")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub_gait = node.create_publisher(String, "/gait_cmd", qos)
    pub_cmd = node.create_publisher(Twist, "/cmd_vel", qos)
    if a.future_stamped is not None:
        from geometry_msgs.msg import TwistStamped
        from rclpy.qos import DurabilityPolicy

        pub_future = node.create_publisher(TwistStamped, "/cmd_vel_stamped", QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        pub_volatile = node.create_publisher(TwistStamped, "/cmd_vel_stamped", qos)
    rec: dict = {"gait_sent": [], "bad_sent": [], "t_last": 0.0, "events": [], "future_sent": []}
    bad = sorted(a.bad_cmd)
    state = {"finished": False, "next_gait": float(a.gait[0]) if a.gait else math.inf}

    def on_clock(msg: Clock) -> None:
        t = msg.clock.sec + 1e-9 * msg.clock.nanosec
        rec["t_last"] = t
        if a.gait and t >= state["next_gait"] and t <= float(a.gait[1]):
            pub_gait.publish(String(data=a.gait[2]))
            rec["gait_sent"].append([t, pub_gait.get_subscription_count()])
            state["next_gait"] = t + 0.01
        while bad and t >= bad[0]:
            bad.pop(0)
            vx, vy, wz = BAD_CMDS[len(rec["bad_sent"]) % len(BAD_CMDS)]
            tw = Twist()
            tw.linear.x, tw.linear.y, tw.angular.z = vx, vy, wz
            pub_cmd.publish(tw)
            rec["bad_sent"].append([t, vx, vy, wz, pub_cmd.get_subscription_count()])
        if a.future_stamped is not None and t >= a.future_stamped and not rec["future_sent"]:
            far = TwistStamped()
            far.header.stamp.sec = int(t) + 60
            far.twist.linear.x = 1.0
            pub_future.publish(far)
            pub_volatile.publish(far)
            rec["future_sent"] = [t, pub_future.get_subscription_count(),
                                  pub_volatile.get_subscription_count()]
        if a.exit_at is not None and t >= a.exit_at:
            state["finished"] = True

    def on_event(msg: String) -> None:
        ev = json.loads(msg.data)
        rec["events"].append(ev)
        if ev.get("event") in ("done", "fall", "divergence"):
            state["finished"] = True

    def on_command(msg) -> None:
        if msg.mode == 1:
            rec.setdefault("safe_ticks", []).append(int(msg.tick))
            if len(rec["safe_ticks"]) >= a.until_safe:
                state["finished"] = True

    node.create_subscription(Clock, "/clock", on_clock, qos)
    if a.until_safe:
        from biped_msgs.msg import JointCommand

        node.create_subscription(JointCommand, "/joint_command", on_command, qos)
    node.create_subscription(String, "/sim/events", on_event, QoSProfile(depth=100,
                             reliability=ReliabilityPolicy.RELIABLE))
    t_end = time.monotonic() + a.timeout
    try:
        while not state["finished"] and time.monotonic() < t_end:
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    Path(a.out).write_text(json.dumps(rec))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if state["finished"] else 1


if __name__ == "__main__" and len(sys.argv) > 1 and sys.argv[1] == "helper":
    sys.exit(helper_main(sys.argv[2:]))
