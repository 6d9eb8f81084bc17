"""Bag -> arrays: the data of one run extracted from ``bagio.read_bag`` output (:class:`BagData`). No rclpy.

What is read (topics of docs/DESIGN.md): /ground_truth/odom (pose in odom; linear and angular velocity in
base_link, the trunk frame, as nav_msgs/Odometry defines the twist: the linear one is rotated back to the
world here), /joint_command (commanded torques), /joint_states (joint velocities and positions),
/state_estimate, /mpc/diagnostics, /foot_wrenches, /gait_state, /sim/events, /cmd_vel, /posture_cmd (when a
user published them). The commanded velocity at each ground-truth sample is the scenario's profile when the
bag carries the scenario (``report`` reads it from the metadata), else the last /cmd_vel received (sample
and hold).

Foot contact, first available of:
1. the simulator's contact forces (/ground_truth/foot_contact: MuJoCo's normal force on the foot above 1 N;
   every bag ``biped run`` records has it);
2. the sole site height from forward kinematics (MuJoCo model of biped_sim, ground-truth pose and measured
   joint angles) within ``CONTACT_HEIGHT_M`` of the terrain: a bag recorded without that topic (the
   recorder's ``topics`` parameter lists fewer, or a bag from before sim_node published it);
3. the estimator's assumed contact (/state_estimate foot_contact), if biped_sim is not importable or the bag
   has no /joint_states.
``BagData.contact_source`` says which.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from biped_bringup.metrics import RunSeries, rotation_matrices
from biped_bringup.scenario import Scenario

CONTACT_HEIGHT_M = 0.015  # m, a sole site this close to the terrain counts as in contact


def _stamp(h: Any) -> float:
    return h.stamp.sec + 1e-9 * h.stamp.nanosec


@dataclass
class BagData:
    """Arrays extracted from a bag (shapes as in metrics.RunSeries; posture (N,2) rad [roll, pitch])."""

    t: np.ndarray
    pos: np.ndarray
    quat_wxyz: np.ndarray
    vel_world: np.ndarray
    omega_body: np.ndarray
    yaw_rate: np.ndarray
    cmd: np.ndarray
    posture: np.ndarray
    joint_names: list[str] = field(default_factory=list)
    js_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    qd: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    tau_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tau: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    est_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    est_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    est_vel: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    est_contact: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), bool))
    mpc_solve_ms: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mpc_success: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    wrench_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3)))
    moments: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3)))
    gait_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gait_contact: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), bool))
    contact_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    contact: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), bool))
    contact_source: str = "none"
    fall_event_t: float | None = None
    events: list[dict[str, Any]] = field(default_factory=list)

    def series(self) -> RunSeries:
        return RunSeries(t=self.t, pos=self.pos, quat_wxyz=self.quat_wxyz, vel_world=self.vel_world,
                         cmd=self.cmd, omega_body=self.omega_body, tau_t=self.tau_t, tau=self.tau,
                         qd_t=self.js_t, qd=self.qd, contact_t=self.contact_t, contact=self.contact,
                         est_t=self.est_t, est_vel=self.est_vel, mpc_solve_ms=self.mpc_solve_ms,
                         mpc_success=self.mpc_success, fall_event_t=self.fall_event_t)


def _v3(v: Any) -> list[float]:
    return [v.x, v.y, v.z]


def _hold(t_src: np.ndarray, v_src: np.ndarray, t: np.ndarray, default: np.ndarray) -> np.ndarray:
    """Sample-and-hold of v_src (K,k) at times t (the last value with t_src <= t; default before)."""
    if len(t_src) == 0:
        return np.tile(default, (len(t), 1))
    i = np.searchsorted(t_src, t, side="right") - 1
    out = v_src[np.clip(i, 0, None)].copy()
    out[i < 0] = default
    return out


def fk_contact(d: BagData, terrain: dict[str, Any]) -> tuple[np.ndarray, np.ndarray] | None:
    """(t (K,), contact (K,2)) from forward kinematics at the /joint_states samples, or None if biped_sim
    (MuJoCo) is not importable. A foot is in contact when its sole site is within CONTACT_HEIGHT_M of the
    terrain height under it."""
    try:
        import mujoco

        from biped_sim import robot_model
        from biped_sim import terrain as sim_terrain
    except ImportError:
        return None
    if len(d.js_t) == 0 or len(d.t) < 2:
        return None
    tc = sim_terrain.terrain_from_dict(terrain or None)
    model = robot_model.load_model(tc)
    data = mujoco.MjData(model)
    rm = robot_model.RobotModel(model)
    cols = [d.joint_names.index(n) if n in d.joint_names else -1 for n in rm.joint_names]
    if min(cols) < 0:
        return None
    # ground truth at the joint-state times (same ticks in a lockstep run; nearest sample otherwise)
    k = np.clip(np.searchsorted(d.t, d.js_t), 0, len(d.t) - 1)
    sites = [rm.site_ids["left_foot"], rm.site_ids["right_foot"]]
    contact = np.zeros((len(d.js_t), 2), bool)
    for i in range(len(d.js_t)):
        data.qpos[rm.root_pos] = d.pos[k[i]]
        data.qpos[rm.root_quat] = d.quat_wxyz[k[i]]
        data.qpos[rm.qpos_idx] = d.q[i, cols]
        mujoco.mj_kinematics(model, data)
        for f, s in enumerate(sites):
            x, _, z = data.site_xpos[s]
            contact[i, f] = z - tc.height_at(float(x)) < CONTACT_HEIGHT_M
    return d.js_t.copy(), contact


def _same_shape(msgs: list[tuple[float, Any]], *fields: str) -> list[tuple[float, Any]]:
    """The messages whose `fields` all have the most common length (a stranger's 9- or 1000-element
    /joint_states in the bag is skipped, not a crash)."""
    lengths = [tuple(len(getattr(m, f)) for f in fields) for _, m in msgs]
    if not lengths:
        return msgs
    common = Counter(n for n in lengths if len(set(n)) == 1).most_common(1)
    return [x for x, n in zip(msgs, lengths, strict=True) if common and n == common[0][0]]


def _by_stamp(msgs: list[tuple[float, Any]]) -> list[tuple[float, Any]]:
    """Header-stamped messages in the order of their stamps, one per stamp: the first received (stable
    sort). A bag is in log-time order (the sim time of reception): the same order for one publisher, but a
    stranger's message with an old stamp sits where it arrived. One per stamp: the sim re-publishes the
    state of tick 0 until its subscribers have matched (a wall-time matter: 1-7 copies) and the controller
    answers each copy, so without this the means over a run would depend on how long discovery took."""
    out: list[tuple[float, Any]] = []
    last: tuple[int, int] | None = None
    for x in sorted(msgs, key=lambda x: _stamp(x[1].header)):
        st = x[1].header.stamp
        key = (int(st.sec), int(st.nanosec))
        if key != last:
            out.append(x)
            last = key
    return out


def bag_data(bag: dict[str, list[tuple[float, Any]]], scenario: Scenario | None) -> BagData:
    """Extract the arrays of a run from ``bagio.read_bag`` output (stamped series in stamp order)."""
    odom = _by_stamp(bag.get("/ground_truth/odom", []))
    if len(odom) < 2:
        raise ValueError("bag has fewer than 2 /ground_truth/odom messages: nothing to measure")
    t = np.array([_stamp(m.header) for _, m in odom])
    pos = np.array([_v3(m.pose.pose.position) for _, m in odom])
    o = [m.pose.pose.orientation for _, m in odom]
    quat = np.array([[q.w, q.x, q.y, q.z] for q in o])
    rot = rotation_matrices(quat)  # (N, 3, 3) base_link -> odom
    vel = np.einsum("nij,nj->ni", rot, np.array([_v3(m.twist.twist.linear) for _, m in odom]))
    omega = np.array([_v3(m.twist.twist.angular) for _, m in odom])
    yaw_rate = np.einsum("nij,nj->ni", rot, omega)[:, 2]
    if scenario is not None:
        cmd = np.array([scenario.command_at(x) for x in t])
        posture = np.array([scenario.posture_at(x) for x in t])
    else:
        cv = bag.get("/cmd_vel", [])
        cv_v = np.array([[m.linear.x, m.linear.y, m.angular.z] for _, m in cv]).reshape(-1, 3)
        cmd = _hold(np.array([x for x, _ in cv]), cv_v, t, np.zeros(3))
        pc = bag.get("/posture_cmd", [])
        posture = _hold(np.array([x for x, _ in pc]), np.array([[m.x, m.y] for _, m in pc]).reshape(-1, 2), t,
                        np.zeros(2))
    d = BagData(t=t, pos=pos, quat_wxyz=quat, vel_world=vel, omega_body=omega, yaw_rate=yaw_rate, cmd=cmd,
                posture=posture)
    js = _same_shape(_by_stamp(bag.get("/joint_states", [])), "name", "position", "velocity")
    if js:
        d.joint_names = list(js[0][1].name)
        d.js_t = np.array([_stamp(m.header) for _, m in js])
        d.q = np.array([np.asarray(m.position, float) for _, m in js])
        d.qd = np.array([np.asarray(m.velocity, float) for _, m in js])
    jc = _same_shape(_by_stamp(bag.get("/joint_command", [])), "effort")
    if jc:
        d.tau_t = np.array([_stamp(m.header) for _, m in jc])
        d.tau = np.array([np.asarray(m.effort, float) for _, m in jc])
    elif js and len(js[0][1].effort):
        d.tau_t, d.tau = d.js_t, np.array([np.asarray(m.effort, float) for _, m in js])
    st = _by_stamp(bag.get("/state_estimate", []))
    if st:
        d.est_t = np.array([_stamp(m.header) for _, m in st])
        d.est_pos = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in st])
        d.est_vel = np.array([_v3(m.linear_velocity) for _, m in st])
        d.est_contact = np.array([np.asarray(m.foot_contact, bool) for _, m in st])
    dg = bag.get("/mpc/diagnostics", [])
    d.mpc_solve_ms = np.array([m.solve_time_ms for _, m in dg], float)
    d.mpc_success = np.array([m.success for _, m in dg], bool)
    fw = _by_stamp(bag.get("/foot_wrenches", []))
    if fw:
        d.wrench_t = np.array([_stamp(m.header) for _, m in fw])
        d.forces = np.array([[_v3(f.force) for f in m.feet] for _, m in fw])
        d.moments = np.array([[_v3(f.moment) for f in m.feet] for _, m in fw])
    gs = _by_stamp(bag.get("/gait_state", []))
    if gs:
        d.gait_t = np.array([_stamp(m.header) for _, m in gs])
        d.gait_contact = np.array([np.asarray(m.contact, bool) for _, m in gs])
    for _, m in bag.get("/sim/events", []):
        try:
            ev = json.loads(m.data)
        except (ValueError, TypeError):
            continue
        d.events.append(ev)
        if ev.get("event") == "fall" and d.fall_event_t is None:
            d.fall_event_t = float(ev.get("t", math.nan))
    fc = _by_stamp(bag.get("/ground_truth/foot_contact", []))
    fk = None if fc else fk_contact(d, dict(scenario.terrain) if scenario is not None else {})
    if fc:  # the simulator's contact forces (MuJoCo), the ground truth of contact
        d.contact_t = np.array([_stamp(m.header) for _, m in fc])
        d.contact = np.array([np.asarray(m.in_contact, bool) for _, m in fc])
        d.contact_source = "ground_truth_contact_forces"
    elif fk is not None:
        d.contact_t, d.contact = fk
        d.contact_source = "ground_truth_kinematics"
    elif len(d.est_t):
        d.contact_t, d.contact = d.est_t, d.est_contact
        d.contact_source = "estimator"
    return d
