"""ROS adapters of the controller nodes: message <-> numpy conversions of the controller messages (a shell
module: it imports message packages, the cores never do). Stamps, QoS, spin, diagnostics: biped_ros."""

from __future__ import annotations

import math

import numpy as np
from biped_core.authority import Authority
from biped_core.cdr import BipedStateFields, KnownNames, read_biped_state
from biped_core.ticks import tick_to_sec_nanosec, tick_to_seconds
from biped_core.validate import Refusal
from biped_ros.authority import command_content, estimate_content
from biped_ros.stamps import tick_to_stamp
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path

from biped_mpc.controller_cdr import BipedStateCdr, JointCommandCdr
from biped_mpc.inputs import (
    BOUNDS,
    GaitHalf,
    InputBounds,
    WrenchHalf,
    check_estimate,
    check_foot_wrenches,
    check_gait_state,
    check_odometry,
    plan_of,
)
from biped_mpc.state import BodyEstimate, Plan, quat_to_rot
from biped_msgs.msg import FootWrenches, GaitState, MpcDiagnostics

LEGS = ("left", "right")


def ground_truth_arrays(gt: Odometry, b: InputBounds = BOUNDS) -> tuple[np.ndarray, ...] | Refusal:
    """(position (3,) odom, quaternion (4,), linear velocity (3,) and angular velocity (3,), both in the
    trunk frame base_link as nav_msgs/Odometry defines its twist) of the simulator's ground truth, checked,
    or the Refusal."""
    p, q = gt.pose.pose.position, gt.pose.pose.orientation
    v, av = gt.twist.twist.linear, gt.twist.twist.angular
    return check_odometry([p.x, p.y, p.z], [q.w, q.x, q.y, q.z], [v.x, v.y, v.z], [av.x, av.y, av.z], b)


def ground_truth_estimate(gt: tuple[np.ndarray, ...], est: BodyEstimate) -> BodyEstimate:
    """`est` with the trunk pose and velocities of the simulator's ground truth (`ground_truth_arrays`;
    source "ground_truth"); the odometry's twist is in the trunk frame, the estimate's in the world
    frame."""
    pos, gq, lin, ang = gt
    rot = quat_to_rot(gq)
    return BodyEstimate(est.tick, pos, gq, rot @ lin, rot @ ang, est.q, est.dq, est.foot_contact,
                        "ground_truth", est.foot_switch)


def estimate_to_cdr(est: BodyEstimate, enc: BipedStateCdr, auth: Authority) -> bytes:
    """The /state_estimate of `est` as CDR bytes, signed with the run MAC: what `sign` of the
    message built field by field would publish (src/biped_mpc/test/test_controller_cdr.py)."""
    sec, nsec = tick_to_sec_nanosec(est.tick)
    wxyz = (*est.position.tolist(), *est.quat.tolist(), *est.linear_velocity.tolist(),
            *est.angular_velocity.tolist())
    switch = [] if est.foot_switch is None else [bool(c) for c in est.foot_switch]
    contact = [bool(c) for c in est.foot_contact]
    mac = auth.mac("/state_estimate", int(est.tick),
                   estimate_content(sec, nsec, wxyz, contact, switch, est.source, enc.names, est.q, est.dq)) \
        if auth.enabled else ""
    xyzw = np.array((*wxyz[:3], *wxyz[4:7], wxyz[3], *wxyz[7:]))
    return enc.encode(sec, nsec, int(est.tick), est.source, xyzw, est.q, est.dq, contact,
                      None if est.foot_switch is None else switch, mac)


def estimate_of_cdr(raw: bytes, names: KnownNames, b: InputBounds = BOUNDS,
                    latest: int = -1) -> tuple[BodyEstimate, BipedStateFields] | Refusal:
    """(the BodyEstimate, the fields read) of a serialized /state_estimate (read by biped_core.cdr, no
    message object), checked (biped_mpc.inputs.check_estimate) against the model's joint names `names`
    (biped_core.cdr.known_names), or the Refusal (cdr when the bytes do not parse). The fields are for the
    run MAC's check (biped_ros.authority.verify_fields)."""
    f = read_biped_state(raw, names)
    if isinstance(f, Refusal):
        return f
    est = check_estimate(f.tick, f.position, f.quat, f.linear_velocity, f.angular_velocity, f.names, f.q,
                         f.dq, f.foot_contact, f.source, names.names, b, latest, f.foot_switch)
    return est if isinstance(est, Refusal) else (est, f)


def plan_to_msgs(plan: Plan, model: int, fw: FootWrenches, gs: GaitState) -> tuple[FootWrenches, GaitState]:
    for msg in (fw, gs):
        tick_to_stamp(plan.tick, msg.header.stamp)
        msg.header.frame_id = "odom"
        msg.tick = int(plan.tick)
    fw.model = int(model)
    fw.valid = bool(plan.valid)
    for i, foot in enumerate(fw.feet):
        w = plan.wrenches[i]
        foot.name = LEGS[i]
        foot.in_contact = bool(plan.mpc_contact[i])
        foot.force.x, foot.force.y, foot.force.z = w[:3].tolist()  # Python floats
        foot.moment.x, foot.moment.y, foot.moment.z = w[3:].tolist()  # Python floats
        yaw = float(plan.touchdown_yaw[i]) if not plan.mpc_contact[i] else float(plan.foot_yaw[i])
        c, s = np.cos(yaw), np.sin(yaw)
        foot.moment_y = float(-s * w[3] + c * w[4])
        foot.moment_z = float(w[5])
        foot.foot_yaw = yaw
    gs.gait = plan.gait
    gs.cycle_time = float(plan.cycle_time)
    gs.phase = float(plan.phase)
    t = tick_to_seconds(plan.tick)
    gs.contact = [bool(not s) for s in plan.in_swing(t)]
    gs.swing_phase = [float(v) for v in plan.swing_phase(t)]
    gs.horizon_contact = plan.horizon_contact.astype(np.uint8).reshape(-1).tolist()
    for i in range(2):
        gs.touchdown[i].x, gs.touchdown[i].y, gs.touchdown[i].z = plan.touchdown[i].tolist()  # Python floats
    gs.touchdown_yaw = [float(v) for v in plan.touchdown_yaw]
    # a leg that never swings (duration 0, e.g. gait stand) has start +inf in the core: 0.0 on the wire,
    # where no number is non-finite (every consumer looks at the start only when the duration is > 0)
    gs.swing_start = [float(v) if d > 0 else 0.0 for v, d in zip(plan.swing_start, plan.swing_duration,
                                                                   strict=True)]
    gs.swing_duration = [float(v) for v in plan.swing_duration]
    gs.apex_height = float(plan.apex_height)
    return fw, gs


def wrenches_half(fw: FootWrenches, b: InputBounds = BOUNDS, latest: int = -1) -> WrenchHalf | Refusal:
    """The checked /foot_wrenches half of a plan (biped_mpc.inputs.check_foot_wrenches), or the Refusal."""
    feet = fw.feet
    return check_foot_wrenches(fw.tick, [[f.force.x, f.force.y, f.force.z] for f in feet],
                               [[f.moment.x, f.moment.y, f.moment.z] for f in feet],
                               [f.in_contact for f in feet], [f.foot_yaw for f in feet], fw.valid, b, latest)


def gait_half(gs: GaitState, b: InputBounds = BOUNDS, latest: int = -1) -> GaitHalf | Refusal:
    """The checked /gait_state half of a plan (biped_mpc.inputs.check_gait_state), or the Refusal."""
    return check_gait_state(gs.tick, gs.gait, gs.phase, gs.cycle_time, gs.swing_start, gs.swing_duration,
                            [[p.x, p.y, p.z] for p in gs.touchdown], gs.touchdown_yaw, gs.apex_height,
                            gs.horizon_contact, b, latest)


def msgs_to_plan(fw: FootWrenches, gs: GaitState) -> Plan | Refusal:
    """The Plan of a /foot_wrenches + /gait_state pair, checked, or the first half's Refusal."""
    w, g = wrenches_half(fw), gait_half(gs)
    if isinstance(w, Refusal):
        return w
    if isinstance(g, Refusal):
        return g
    return plan_of(w, g)


def gait_timing_plan(gs: GaitState) -> Plan | Refusal:
    """A Plan carrying only the swing timing of a GaitState (all the estimator needs), or the Refusal."""
    g = gait_half(gs)
    return g if isinstance(g, Refusal) else plan_of(None, g)


def solve_diagnostics_msg(tick: int, model: int, res, msg: MpcDiagnostics,
                          command: np.ndarray | None = None, delay_s: float = 0.0) -> MpcDiagnostics:
    """Fill /mpc/diagnostics of MPC tick `tick` from a solve result (biped_mpc.mpc), the filtered command
    (3,) [vx, vy m/s, wz rad/s] the plan tracks and the compensated delay (s); a non-finite cost is sent
    as 0."""
    tick_to_stamp(tick, msg.header.stamp)
    msg.tick, msg.model = tick, int(model)
    msg.success, msg.status = bool(res.success), str(res.status)
    msg.iterations = int(res.iterations)
    msg.solve_time_ms, msg.update_time_ms = float(res.solve_time_ms), float(res.update_time_ms)
    msg.cost = float(res.cost) if math.isfinite(res.cost) else 0.0
    if command is not None:
        msg.command = [float(v) for v in command]
    msg.delay_compensation_ms = float(delay_s) * 1e3
    return msg


def command_to_cdr(tick: int, tau: np.ndarray, mode: int, enc: JointCommandCdr, auth: Authority) -> bytes:
    """The /joint_command of the torques `tau` (n,) N m for `tick` as CDR bytes, signed: what `sign` of the
    message built field by field would publish (src/biped_mpc/test/test_controller_cdr.py)."""
    sec, nsec = tick_to_sec_nanosec(tick)
    mac = auth.mac("/joint_command", int(tick), command_content(sec, nsec, int(mode), enc.names, tau)) \
        if auth.enabled else ""
    return enc.encode(sec, nsec, int(tick), tau, int(mode), mac)


def predicted_path_msg(tick: int, predicted: np.ndarray, frame_id: str = "odom") -> Path:
    """nav_msgs/Path of the MPC's predicted states (k, 13) (ConvexMpc.predicted_states): pose i is the CoM
    position x[3:6] m after step i + 1 (i + 1 MPC periods after the plan's tick); every pose carries the
    plan's stamp, orientation identity."""
    msg = Path()
    tick_to_stamp(tick, msg.header.stamp)
    msg.header.frame_id = frame_id
    poses = []
    for x in predicted:
        ps = PoseStamped()
        ps.header = msg.header
        p = ps.pose.position
        p.x, p.y, p.z = float(x[3]), float(x[4]), float(x[5])
        ps.pose.orientation.w = 1.0
        poses.append(ps)
    msg.poses = poses
    return msg
