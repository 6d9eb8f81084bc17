"""Bad input into a live walking lockstep graph (issue 13): nothing from the network crashes a node, trips the
robot, puts a non-finite number on the graph's topics or costs the recording.

A separate rclpy process (this file's `inject` helper) follows /clock and, from sim t = 0.8 s, publishes one
bad message every 25 ticks on every topic a node subscribes to (`cases`: NaN, +-inf, +-1e300, -0.0
quaternions, arrays of 0/9/11/1000 elements, unknown/duplicated/reordered joint names, huge and unknown
strings, far-future ticks and stamps, negative and overflowing stamps, truncated CDR). Each case names the
refusal counter it must raise in a node's /diagnostics (`refused <topic> <cause>`, biped_ros.refusals).
Injected messages with a header carry frame_id "inject", so the graph's own messages can be told apart in the
bag. Asserts: the run ends normally with no fall and no Traceback in any node's log; every node reports until
the end; each (node, topic, cause) counter equals the number of cases expecting it; the graph's own messages
in the bag are all finite; the bag covers the run's duration on every 1 kHz topic; metrics.json counts the
injected non-finite samples instead of reporting inf. About 1 min of wall time.

Helper: ``python tests/test_bad_input_system.py inject OUT.json`` (writes the cases it sent).
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from installed import ROOT, requires_install

pytestmark = requires_install()
SCENARIO = ROOT / "tests/scenarios/walk_bad_input.yaml"
START_TICK, SPACING = 800, 25  # first injection, ticks between two
FAR = 10**6  # ticks: far ahead of any node's latest tick
# ticks: a stamp the sim publishes ~0.1 s of wall time later, so an injected sample of it is the first of its
# stamp in the bag, the one the metrics read (of two with the same stamp they keep the first received)
AHEAD = 50
MARK = "inject"
EST, LOW, MPC, SIM = "estimator_node", "lowlevel_node", "mpc_node", "sim_node: simulator"
MPC_STATE = "/state_estimate/mpc_ticks"  # the estimates the MPC plans from (estimator_node)


def cases(names: list[str]):
    """[(case name, topic, build(S, P) -> message or bytes, {diagnostic status: (topic, cause)})]: S the
    current sim tick, P a past MPC tick (multiple of 30)."""
    from biped_ros.stamps import tick_to_stamp
    from geometry_msgs.msg import Twist, TwistStamped, Vector3, Vector3Stamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import String

    from biped_msgs.msg import BipedState, FootSwitches, FootWrenches, GaitState, JointCommand

    nan, inf = math.nan, math.inf
    out = []

    def add(name, topic, build, expect):
        out.append((name, topic, build, expect))

    def stamp(msg, tick, sec=None, nanosec=None):
        msg.header.frame_id = MARK
        tick_to_stamp(tick, msg.header.stamp)
        if sec is not None:
            msg.header.stamp.sec = sec
        if nanosec is not None:
            msg.header.stamp.nanosec = nanosec
        return msg

    for v in (nan, inf, -inf):
        for j in range(2):
            def twist(S, P, v=v, j=j):
                m = Twist()
                setattr(m.linear if j == 0 else m.angular, "x" if j == 0 else "z", v)
                return m
            add(f"cmd_vel {v} {'vx' if j == 0 else 'wz'}", "/cmd_vel", twist,
                {MPC: ("/cmd_vel", "non_finite")})
    for v, cause in ((nan, "non_finite"), (inf, "non_finite"), (1e300, "magnitude"), (-1e300, "magnitude"),
                     (0.5, "magnitude")):
        add(f"posture_cmd {v}", "/posture_cmd", lambda S, P, v=v: Vector3(x=0.0, y=v),
            {MPC: ("/posture_cmd", cause)})
    for s in ("moonwalk", "", "x" * 100_000, "walk ", "WALK"):
        add(f"gait_cmd {s[:10]!r}", "/gait_cmd", lambda S, P, s=s: String(data=s),
            {MPC: ("/gait_cmd", "value")})

    def tws(S, P, vx=0.0, tick=None, sec=None):
        m = stamp(TwistStamped(), S if tick is None else tick, sec)
        m.twist.linear.x = vx
        return m
    add("cmd_vel_stamped nan", "/cmd_vel_stamped", lambda S, P: tws(S, P, nan),
        {MPC: ("/cmd_vel_stamped", "non_finite")})
    add("cmd_vel_stamped 60 s ahead", "/cmd_vel_stamped", lambda S, P: tws(S, P, tick=S + 60_000),
        {MPC: ("/cmd_vel_stamped", "stamp_range")})
    add("cmd_vel_stamped sec -1", "/cmd_vel_stamped", lambda S, P: tws(S, P, sec=-1),
        {MPC: ("/cmd_vel_stamped", "stamp_range")})

    def v3s(S, P, y=0.0, tick=None):
        m = stamp(Vector3Stamped(), S if tick is None else tick)
        m.vector.y = y
        return m
    add("posture_cmd_stamped nan", "/posture_cmd_stamped", lambda S, P: v3s(S, P, nan),
        {MPC: ("/posture_cmd_stamped", "non_finite")})
    add("posture_cmd_stamped 60 s ahead", "/posture_cmd_stamped", lambda S, P: v3s(S, P, tick=S + 60_000),
        {MPC: ("/posture_cmd_stamped", "stamp_range")})

    def jc(S, P, effort=None, nm=None):
        m = stamp(JointCommand(), S)
        m.tick = S
        m.name = list(names) if nm is None else nm
        m.effort = [0.0] * 10 if effort is None else effort
        return m
    for label, kw, cause in (("nan", {"effort": [nan] * 10}, "non_finite"),
                             ("inf", {"effort": [inf] + [0.0] * 9}, "non_finite"),
                             ("9 efforts", {"effort": [0.0] * 9}, "length"),
                             ("1000 efforts", {"effort": [0.0] * 1000}, "length"),
                             ("unknown names", {"nm": ["evil"] * 10}, "names"),
                             ("duplicated names", {"nm": [names[0]] * 10}, "names")):
        add(f"joint_command {label}", "/joint_command", lambda S, P, kw=kw: jc(S, P, **kw),
            {SIM: ("/joint_command", cause)})
    # the sim takes /joint_command raw (biped_core.cdr): bytes that are no JointCommand are refused
    add("joint_command truncated CDR (40 bytes)", "/joint_command",
        lambda S, P: serialize_message(jc(S, P))[:40], {SIM: ("/joint_command", "cdr")})

    def est(S, P, tick=None, q=None, nm=None, x=0.0, quat=(1.0, 0.0, 0.0, 0.0), vx=0.0, source="kf"):
        k = P if tick is None else tick
        m = stamp(BipedState(), k)
        m.tick, m.source = k, source
        m.pose.position.x, m.pose.position.z = x, 0.5
        o = m.pose.orientation
        o.w, o.x, o.y, o.z = quat
        m.linear_velocity.x = vx
        m.name = list(names) if nm is None else nm
        m.position = [0.0] * 10 if q is None else q
        m.velocity = [0.0] * 10
        return m
    # the low level reads /state_estimate, the MPC the copies of its ticks on /state_estimate/mpc_ticks
    for label, kw, cause in (("0 joints", {"q": []}, "length"), ("9 joints", {"q": [0.0] * 9}, "length"),
                             ("1000 joints", {"q": [0.0] * 1000}, "length"),
                             ("nan x", {"x": nan}, "non_finite"), ("1e300 x", {"x": 1e300}, "magnitude"),
                             ("-0.0 quaternion", {"quat": (-0.0,) * 4}, "magnitude"),
                             ("inf velocity", {"vx": inf}, "non_finite"),
                             ("9 names", {"nm": names[:9]}, "names"),
                             ("odd source", {"source": "x" * 1000}, "value")):
        for node, topic in ((LOW, "/state_estimate"), (MPC, MPC_STATE)):
            add(f"{topic[1:]} {label}", topic, lambda S, P, kw=kw: est(S, P, **kw), {node: (topic, cause)})
    add("state_estimate far-future tick", "/state_estimate", lambda S, P: est(S, P, tick=S + FAR),
        {LOW: ("/state_estimate", "tick_range")})
    add("state_estimate/mpc_ticks far-future tick", MPC_STATE, lambda S, P: est(S, P, tick=S + FAR),
        {MPC: (MPC_STATE, "stamp_range")})
    for size in (8, 40):
        add(f"state_estimate truncated CDR ({size} bytes)", "/state_estimate",
            lambda S, P, size=size: serialize_message(est(S, P))[:size], {LOW: ("/state_estimate", "cdr")})
        add(f"state_estimate/mpc_ticks truncated CDR ({size} bytes)", MPC_STATE,
            lambda S, P, size=size: serialize_message(est(S, P))[:size], {MPC: (MPC_STATE, "cdr")})

    def fw(S, P, f=0.0, mom=0.0, yaw=0.0, tick=None):
        m = stamp(FootWrenches(), P if tick is None else tick)
        m.tick = P if tick is None else tick
        m.feet[0].force.z, m.feet[1].moment.y, m.feet[0].foot_yaw = f, mom, yaw
        return m
    for label, kw, cause in (("1e300 force", {"f": 1e300}, "magnitude"),
                             ("nan force", {"f": nan}, "non_finite"),
                             ("inf moment", {"mom": inf}, "non_finite"),
                             ("nan yaw", {"yaw": nan}, "non_finite"),
                             ("far-future tick", {"tick": None}, "tick_range")):
        if label == "far-future tick":
            def build(S, P):
                return fw(S, P, tick=S + FAR)
        else:
            def build(S, P, kw=kw):
                return fw(S, P, **kw)
        add(f"foot_wrenches {label}", "/foot_wrenches", build, {LOW: ("/foot_wrenches", cause)})

    def gs(S, P, tick=None, gait="walk", hc=20, phase=0.0, sd=0.15, cycle=0.3, td=0.0):
        k = P if tick is None else tick
        m = stamp(GaitState(), k)
        m.tick, m.gait, m.phase, m.cycle_time = k, gait, phase, cycle
        m.horizon_contact = [1] * hc
        m.swing_duration = [sd, 0.15]
        m.touchdown[0].x = td
        m.apex_height = 0.05
        return m
    for label, kw, cause in (("11 horizon entries", {"hc": 11}, "length"),
                             ("0 horizon", {"hc": 0}, "length"),
                             ("unknown gait", {"gait": "moonwalk"}, "value"),
                             ("nan phase", {"phase": nan}, "non_finite"),
                             ("negative swing", {"sd": -1.0}, "magnitude"),
                             ("inf cycle", {"cycle": inf}, "non_finite"),
                             ("1e300 touchdown", {"td": 1e300}, "magnitude")):
        add(f"gait_state {label}", "/gait_state", lambda S, P, kw=kw: gs(S, P, **kw),
            {EST: ("/gait_state", cause), LOW: ("/gait_state", cause)})
    add("gait_state far-future tick", "/gait_state", lambda S, P: gs(S, P, tick=S + FAR),
        {EST: ("/gait_state", "tick_range"), LOW: ("/gait_state", "tick_range")})

    def js(S, P, nm=None, q=None, dq=None, sec=None, nanosec=None, tick=None):
        m = stamp(JointState(), S - 3 if tick is None else tick, sec, nanosec)
        m.name = list(names) if nm is None else nm
        m.position = [0.0] * 10 if q is None else q
        m.velocity = [0.0] * 10 if dq is None else dq
        return m
    for label, kw, cause in (("9 names", {"nm": names[:9]}, "names"),
                             ("reversed names", {"nm": names[::-1]}, "names"),
                             ("1000 positions", {"q": [0.0] * 1000}, "length"),
                             ("nan velocity", {"dq": [nan] * 10}, "non_finite"),
                             ("1e300 velocity", {"dq": [1e300] * 10}, "magnitude"),
                             ("negative stamp", {"sec": -1}, "stamp_range"),
                             ("overflowing stamp", {"sec": 2**31 - 1}, "stamp_range"),
                             ("far-future stamp", {"tick": None}, "stamp_range")):
        if label == "far-future stamp":
            def build(S, P):
                return js(S, P, tick=S + FAR)
        elif label == "nan velocity":  # a tick the sim has not published yet: the bag's first of its stamp
            def build(S, P, kw=kw):
                return js(S, P, tick=S + AHEAD, **kw)
        else:
            def build(S, P, kw=kw):
                return js(S, P, **kw)
        add(f"joint_states {label}", "/joint_states", build, {EST: ("/joint_states", cause)})

    def imu(S, P, quat=(1.0, 0.0, 0.0, 0.0), gyro=0.0, acc=9.81, sec=None, nanosec=None):
        m = stamp(Imu(), S - 3, sec, nanosec)
        o = m.orientation
        o.w, o.x, o.y, o.z = quat
        m.angular_velocity.x, m.linear_acceleration.z = gyro, acc
        return m
    for label, kw, cause in (("nan orientation", {"quat": (nan, 0.0, 0.0, 0.0)}, "non_finite"),
                             ("inf gyro", {"gyro": inf}, "non_finite"),
                             ("1e300 accel", {"acc": 1e300}, "magnitude"),
                             ("zero quaternion", {"quat": (-0.0,) * 4}, "magnitude"),
                             ("quaternion norm 2", {"quat": (2.0, 0.0, 0.0, 0.0)}, "magnitude"),
                             ("nanosec 2e9", {"nanosec": 2_000_000_000}, "stamp_range"),
                             ("negative stamp", {"sec": -5}, "stamp_range")):
        add(f"imu {label}", "/imu", lambda S, P, kw=kw: imu(S, P, **kw), {EST: ("/imu", cause)})

    def switches(S, P, sec=None, nanosec=None, tick=None):
        m = stamp(FootSwitches(), S - 3 if tick is None else tick, sec, nanosec)
        m.pressed = [True, True]
        return m
    for label, kw, cause in (("negative stamp", {"sec": -5}, "stamp_range"),
                             ("nanosec 2e9", {"nanosec": 2_000_000_000}, "stamp_range")):
        add(f"foot_switches {label}", "/foot_switches", lambda S, P, kw=kw: switches(S, P, **kw),
            {EST: ("/foot_switches", cause)})
    add("foot_switches far-future stamp", "/foot_switches", lambda S, P: switches(S, P, tick=S + FAR),
        {EST: ("/foot_switches", "stamp_range")})

    def odom(S, P):
        m = stamp(Odometry(), S + AHEAD)  # as the nan velocity above: the metrics read it, and skip it
        m.pose.pose.position.x = nan
        m.pose.pose.orientation.w = 1.0
        return m
    add("ground_truth/odom nan (recorded, skipped by the metrics)", "/ground_truth/odom", odom, {})
    # a stranger's well-formed messages on the controlled topics (item 3): no run MAC, refused as unsigned;
    # 30 N m on every joint of the current tick would throw the robot over if the sim took it
    add("joint_command from a stranger (valid, 30 N m)", "/joint_command",
        lambda S, P: jc(S, P, effort=[30.0] * 10), {SIM: ("/joint_command", "unsigned")})
    for node, topic in ((LOW, "/state_estimate"), (MPC, MPC_STATE)):
        add(f"{topic[1:]} from a stranger (valid)", topic, lambda S, P: est(S, P),
            {node: (topic, "unsigned")})
    add("foot_wrenches from a stranger (valid)", "/foot_wrenches", lambda S, P: fw(S, P, f=500.0),
        {LOW: ("/foot_wrenches", "unsigned")})
    add("gait_state from a stranger (valid)", "/gait_state", lambda S, P: gs(S, P),
        {EST: ("/gait_state", "unsigned"), LOW: ("/gait_state", "unsigned")})
    return out


# ---------------------------------------------------------------------------------------------- helper
def inject_main(argv: list[str]) -> int:
    """Follow /clock; from START_TICK publish one case every SPACING ticks; write OUT.json; exit."""
    import rclpy
    from biped_mpc.kinematics import BipedKinematics
    from biped_ros.node import CONTROL_QOS, SCRIPTED_COMMAND_QOS
    from rosgraph_msgs.msg import Clock

    out = Path(argv[0])
    rclpy.init()
    node = rclpy.create_node("bad_input_injector")
    tick = [-1]

    def on_clock(m: Clock) -> None:
        tick[0] = max(tick[0], m.clock.sec * 1000 + m.clock.nanosec // 1_000_000)

    node.create_subscription(Clock, "/clock", on_clock, CONTROL_QOS)
    todo = cases(list(BipedKinematics().joint_names))
    pubs = {}
    for _, topic, build, _ in todo:
        if topic not in pubs:
            sample = build(1000, 990)
            typ = type(sample) if not isinstance(sample, bytes) else None
            pubs[topic] = typ
    from biped_msgs.msg import BipedState
    pubs["/state_estimate"] = pubs[MPC_STATE] = BipedState
    qos = {"/cmd_vel": 10, "/posture_cmd": 10, "/gait_cmd": 10, "/cmd_vel_stamped": SCRIPTED_COMMAND_QOS,
           "/posture_cmd_stamped": SCRIPTED_COMMAND_QOS}
    publishers = {t: node.create_publisher(typ, t, qos.get(t, CONTROL_QOS)) for t, typ in pubs.items()}
    sent: list[tuple[str, int]] = []
    deadline = time.monotonic() + 300.0
    next_tick = START_TICK
    time.sleep(1.0)  # discovery of the graph's subscriptions
    while len(sent) < len(todo) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.005)
        s = tick[0]
        if s < next_tick:
            continue
        name, topic, build, _ = todo[len(sent)]
        publishers[topic].publish(build(s, 30 * (s // 30) - 30))
        sent.append((name, s))
        next_tick = s + SPACING
    time.sleep(0.5)
    out.write_text(json.dumps({"sent": sent}))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if len(sent) == len(todo) else 1


# ---------------------------------------------------------------------------------------------- the test
def _diag(bag: dict) -> dict[str, dict[str, str]]:
    last: dict[str, dict[str, str]] = {}
    for _, arr in bag["/diagnostics"]:
        for st in arr.status:
            last[st.name] = {kv.key: kv.value for kv in st.values}
    return last


def _floats(m) -> list[float]:
    """Every float of a deserialized (rosbags) message, recursively."""
    out: list[float] = []

    def walk(x) -> None:
        if isinstance(x, float):
            out.append(x)
        elif isinstance(x, np.ndarray):
            if x.dtype.kind == "f":
                out.extend(x.ravel().tolist())
            elif x.dtype == object:
                for y in x:
                    walk(y)
        elif isinstance(x, (list, tuple)):
            for y in x:
                walk(y)
        elif hasattr(x, "__dataclass_fields__"):
            for k in x.__dataclass_fields__:
                walk(getattr(x, k))
    walk(m)
    return out


def test_bad_input_into_a_walking_graph(tmp_path: Path, graph_run) -> None:
    from biped_bringup.bagio import bag_info, read_bag
    from biped_mpc.kinematics import BipedKinematics

    todo = cases(list(BipedKinematics().joint_names))
    assert len(todo) >= 60
    log = open(tmp_path / "inject.log", "w")
    helper = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "inject",
                               str(tmp_path / "sent.json")], stdout=log, stderr=subprocess.STDOUT)
    try:
        r = graph_run(SCENARIO, tmp_path / "r")
        helper.wait(timeout=60)
    finally:
        if helper.poll() is None:
            helper.send_signal(signal.SIGINT)
            helper.wait(timeout=10)
    assert r.code == 0, r.output[-3000:]
    sent = json.loads((tmp_path / "sent.json").read_text())["sent"]
    assert len(sent) == len(todo), (tmp_path / "inject.log").read_text()[-2000:]
    assert sent[-1][1] < 4500 - 1000, sent[-1]  # the nodes report their counters after the last one

    m = r.metrics
    assert m["fell"] is False and m["sim_time_s"] == pytest.approx(4.5, abs=0.01), m
    assert m["non_finite_samples"] >= 2, m  # the injected /joint_states and /ground_truth/odom NaN
    assert math.isfinite(m["max_abs_joint_speed_radps"]), m  # not inf: the NaN sample was skipped
    for f in sorted((r.out / "logs").glob("*.log")):  # 0 crashes
        assert "Traceback" not in f.read_text(), (f.name, f.read_text()[-3000:])

    bag = read_bag(r.out / "bag")
    last = _diag(bag)
    expected = Counter((node, *key) for _, _, _, exp in todo for node, key in exp.items())
    missing = {}
    for (node, topic, cause), n in expected.items():
        got = int(last.get(node, {}).get(f"refused {topic} {cause}", "0"))
        if got != n:
            missing[(node, topic, cause)] = (got, n)
    assert not missing, (missing, {k: {kk: v for kk, v in vals.items() if kk.startswith("refused")}
                                   for k, vals in last.items()})
    assert int(last[SIM]["tick"]) == 4500

    # the graph's own messages (not frame_id "inject") on every topic the nodes publish: all finite
    for topic in ("/joint_states", "/imu", "/ground_truth/odom", "/state_estimate", "/foot_wrenches",
                  "/gait_state", "/joint_command", "/mpc/diagnostics", "/clock"):
        own = [msg for _, msg in bag[topic] if getattr(getattr(msg, "header", None), "frame_id", "") != MARK]
        bad = [i for i, msg in enumerate(own) if not np.all(np.isfinite(_floats(msg)))]
        assert not bad, (topic, len(bad), own[bad[0]])

    # a complete bag: every tick of the run on the sim's topics, the controller's answers to the end
    info = bag_info(r.out / "bag")
    assert not info.unclosed and info.end_ns >= 4_499_000_000, info
    ticks = {msg.clock.sec * 1000 + msg.clock.nanosec // 1_000_000 for _, msg in bag["/clock"]}
    assert ticks == set(range(4501)), sorted(set(range(4501)) - ticks)[:10]
    assert max(int(msg.tick) for _, msg in bag["/joint_command"]) >= 4499
    odd = json.loads(info.custom_data["recorder.odd_stamps"])
    assert odd.get("/joint_states", 0) >= 3 and odd.get("/imu", 0) >= 2, info.custom_data
    assert json.loads(info.custom_data["recorder.refused"]) == {}, info.custom_data


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "inject":
        sys.exit(inject_main(sys.argv[2:]))
    sys.exit(f"usage: {sys.argv[0]} inject OUT.json")
