"""`biped run` and `biped report`: run a scenario on the real node graph, and measure / draw a bag.

No rclpy here (the ROS client that publishes the commands lives in the shell, ``cli.py``); the launcher starts
the nodes as separate processes.

``run``: writes ``DIR/scenario.yaml`` (resolved), ``DIR/terrain.yaml``, starts recorder_node (first, so it
is subscribed before the sim steps), then estimator_node, mpc_node, lowlevel_node and sim_node from the
install space with ``--params-file src/biped_bringup/config/<node>.yaml`` (the installed share copy when
present) plus the scenario's overrides; the client publishes the command profile and the posture as samples
stamped with the sim time from which each applies, every CMD_STEP_MS of sim time and CMD_LEAD_MS ahead of
/clock, on /cmd_vel_stamped and /posture_cmd_stamped (in lockstep the MPC node waits for the samples of each
MPC tick, so a run does not depend on when a message arrives); the run ends when the sim reports ``done`` (its
``duration`` parameter) or a fall, then the recorder closes the bag and :func:`report` computes
``DIR/metrics.json`` and ``DIR/plots/*.png`` from the bag, the same code ``biped report`` runs.

What the report reads from the bag (topics of docs/DESIGN.md): /ground_truth/odom (pose, world linear
velocity, body angular velocity), /joint_command (commanded torques), /joint_states (joint velocities and
positions), /state_estimate, /mpc/diagnostics, /foot_wrenches, /gait_state, /sim/events, /cmd_vel,
/posture_cmd (when a user published them), and the metadata custom_data the runner stores
(``biped.scenario``: the scenario YAML, ``biped.sync``; ``recorder.wall_time_s``). The commanded velocity at
each ground-truth sample is the scenario's profile when the bag carries the scenario, else the last /cmd_vel
received (sample and hold).
Foot contact: the simulator's contact forces (/ground_truth/foot_contact: MuJoCo's normal force on the foot
above 1 N); in a bag without that topic, the sole site height from forward kinematics (MuJoCo model of
biped_sim, ground-truth pose and measured joint angles) within ``CONTACT_HEIGHT_M`` of the terrain; if
biped_sim is not importable either, the estimator's assumed contact (/state_estimate foot_contact);
metrics.json says which (``contact_source``).
"""

from __future__ import annotations

import json
import math
import signal
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import yaml

from biped_bringup.bagio import bag_info, read_bag
from biped_bringup.metrics import RunSeries, compute_metrics
from biped_bringup.scenario import Scenario, load_scenario, scenario_from_dict

CONTACT_HEIGHT_M = 0.015  # m, a sole site this close to the terrain counts as in contact
CMD_STEP_MS = 10  # ms of sim time between the client's stamped samples (a divisor of the 30 ms MPC period)
CMD_LEAD_MS = 1000  # ms: the client publishes the profile this far ahead of /clock ...
# ms: ... and this much of it at its start, before it has matched /clock (the sim may step before the client's
# /clock subscription is discovered: a 300 ms start window once ran out at tick 330)
CMD_START_MS = 2000
ROOT = Path(__file__).resolve().parents[1]  # src/biped_bringup in the source tree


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


def bag_data(bag: dict[str, list[tuple[float, Any]]], scenario: Scenario | None) -> BagData:
    """Extract the arrays of a run from ``bagio.read_bag`` output."""
    odom = bag.get("/ground_truth/odom", [])
    if len(odom) < 2:
        raise ValueError("bag has fewer than 2 /ground_truth/odom messages: nothing to measure")
    t = np.array([_stamp(m.header) for _, m in odom])
    pos = np.array([_v3(m.pose.pose.position) for _, m in odom])
    o = [m.pose.pose.orientation for _, m in odom]
    quat = np.array([[q.w, q.x, q.y, q.z] for q in o])
    vel = np.array([_v3(m.twist.twist.linear) for _, m in odom])
    omega = np.array([_v3(m.twist.twist.angular) for _, m in odom])
    from biped_bringup.metrics import rotation_matrices

    yaw_rate = np.einsum("nij,nj->ni", rotation_matrices(quat), omega)[:, 2]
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
    js = bag.get("/joint_states", [])
    if js:
        d.joint_names = list(js[0][1].name)
        d.js_t = np.array([_stamp(m.header) for _, m in js])
        d.q = np.array([np.asarray(m.position, float) for _, m in js])
        d.qd = np.array([np.asarray(m.velocity, float) for _, m in js])
    jc = bag.get("/joint_command", [])
    if jc:
        d.tau_t = np.array([_stamp(m.header) for _, m in jc])
        d.tau = np.array([np.asarray(m.effort, float) for _, m in jc])
    elif js and len(js[0][1].effort):
        d.tau_t, d.tau = d.js_t, np.array([np.asarray(m.effort, float) for _, m in js])
    st = bag.get("/state_estimate", [])
    if st:
        d.est_t = np.array([_stamp(m.header) for _, m in st])
        d.est_pos = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in st])
        d.est_vel = np.array([_v3(m.linear_velocity) for _, m in st])
        d.est_contact = np.array([np.asarray(m.foot_contact, bool) for _, m in st])
    dg = bag.get("/mpc/diagnostics", [])
    d.mpc_solve_ms = np.array([m.solve_time_ms for _, m in dg], float)
    d.mpc_success = np.array([m.success for _, m in dg], bool)
    fw = bag.get("/foot_wrenches", [])
    if fw:
        d.wrench_t = np.array([_stamp(m.header) for _, m in fw])
        d.forces = np.array([[_v3(f.force) for f in m.feet] for _, m in fw])
        d.moments = np.array([[_v3(f.moment) for f in m.feet] for _, m in fw])
    gs = bag.get("/gait_state", [])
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
    fc = bag.get("/ground_truth/foot_contact", [])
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


HEADER_KEYS = ("scenario", "model", "gait", "sync", "estimator")


def report(bag_dir: str | Path, out_dir: str | Path, plots: bool = True) -> dict[str, Any]:
    """Compute ``out_dir/metrics.json`` and ``out_dir/plots/*.png`` from a bag alone; returns the metrics."""
    bag_dir, out_dir = Path(bag_dir), Path(out_dir)
    info = bag_info(bag_dir)
    cd = info.custom_data
    scenario = None
    if "biped.scenario" in cd:
        scenario = scenario_from_dict(yaml.safe_load(cd["biped.scenario"]))
    raw = read_bag(bag_dir)
    d = bag_data(raw, scenario)
    m = compute_metrics(d.series())
    st = raw.get("/state_estimate", [])
    est_source = st[0][1].source if st else None
    header = {
        "scenario": scenario.name if scenario else cd.get("biped.scenario_name", bag_dir.name),
        "model": scenario.model if scenario else None,
        "gait": scenario.gait if scenario else None,
        "sync": cd.get("biped.sync"),
        "estimator": est_source or (scenario.estimator if scenario else None),
    }
    wall = float(cd["recorder.wall_time_s"]) if "recorder.wall_time_s" in cd else None
    sim_span = float(d.t[-1] - d.t[0])
    extra = {
        "wall_time_s": wall,
        "real_time_factor": (sim_span / wall) if wall else None,
        "contact_source": d.contact_source,
        "events": [e.get("event") for e in d.events],
        "bag": str(bag_dir),
    }
    out = {**header, **m, **extra}
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(out, indent=2) + "\n")
    if plots:
        from biped_bringup.plots import write_plots

        write_plots(d, out_dir / "plots", title=str(header["scenario"]))
    return out


def summary_table(m: dict[str, Any]) -> str:
    """A two-column text table of the main metrics."""
    rows = [
        ("scenario", m.get("scenario")), ("model / gait", f"{m.get('model')} / {m.get('gait')}"),
        ("sync / estimator", f"{m.get('sync')} / {m.get('estimator')}"),
        ("sim time [s]", m.get("sim_time_s")), ("wall time [s]", m.get("wall_time_s")),
        ("real-time factor", m.get("real_time_factor")),
        ("fell (t [s])", f"{m.get('fell')} ({m.get('fall_time_s')})"),
        ("vx error rms / max [m/s]", (m.get("vx_error_rms_mps"), m.get("vx_error_max_mps"))),
        ("vy error rms / max [m/s]", (m.get("vy_error_rms_mps"), m.get("vy_error_max_mps"))),
        ("yaw rate error rms [rad/s]", m.get("yaw_rate_error_rms_radps")),
        ("distance x [m]", m.get("distance_x_m")),
        ("height mean / min [m]", (m.get("height_mean_m"), m.get("height_min_m"))),
        ("roll / pitch max [deg]", (m.get("roll_max_abs_deg"), m.get("pitch_max_abs_deg"))),
        ("roll / pitch mean, 2nd half [deg]", (m.get("roll_mean_deg"), m.get("pitch_mean_deg"))),
        ("max torque [N m] (violations)",
         f"{_f(m.get('max_abs_torque_nm'))} ({m.get('torque_limit_violations')})"),
        ("max joint speed [rad/s] (viol.)",
         f"{_f(m.get('max_abs_joint_speed_radps'))} ({m.get('joint_speed_limit_violations')})"),
        ("MPC solve p50/p99/max [ms]",
         tuple((m.get("mpc_solve_ms") or {}).get(k) for k in ("p50", "p99", "max"))),
        ("MPC updates / failures", f"{m.get('mpc_updates')} / {m.get('mpc_failures')}"),
        ("estimator vel rms err [m/s]", m.get("estimator_velocity_rms_error_mps")),
        ("flight time fraction", m.get("flight_time_fraction")),
    ]
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{w}}  {_f(v)}" for k, v in rows)


def _f(v: Any) -> str:
    if isinstance(v, tuple):
        return " / ".join(_f(x) for x in v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


# -- run -----------------------------------------------------------------------------------------------------
class RunClient(Protocol):
    """The ROS side of a run (implemented in cli.py): publishes the scenario's commands following /clock."""

    def start(self, scenario: Scenario) -> None: ...
    def poll(self) -> None: ...
    def sim_time(self) -> float: ...
    def fell(self) -> bool: ...
    def done(self) -> bool: ...
    def node_names(self) -> list[str]: ...
    def publisher_count(self, topic: str) -> int: ...
    def close(self) -> None: ...


def config_file(node: str) -> str | None:
    """The params file of a node: the installed share copy, else the source tree's, else None."""
    import os

    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        p = Path(prefix) / "share" / "biped_bringup" / "config" / f"{node}.yaml"
        if prefix and p.is_file():
            return str(p)
    p = ROOT / "config" / f"{node}.yaml"
    return str(p) if p.is_file() else None


def build_specs(scenario: Scenario, out: Path, sync: str, video: bool) -> tuple[list[Any], list[Any]]:
    """(recorder specs, graph specs) for the launcher."""
    from biped_bringup.launcher import NodeSpec

    mpc_file = config_file("mpc_node")
    mpc_dt = yaml.safe_load(Path(mpc_file).read_text())["/mpc_node"]["ros__parameters"].get("mpc_dt", 0.03) \
        if mpc_file else 0.03
    if round(mpc_dt * 1000) % CMD_STEP_MS:  # every MPC tick must have its own stamped sample
        raise ValueError(f"mpc_dt {mpc_dt} s is not a multiple of the command step {CMD_STEP_MS} ms")
    terrain_file = ""
    if scenario.terrain:
        terrain_file = str((out / "terrain.yaml").resolve())
        Path(terrain_file).write_text(yaml.safe_dump(dict(scenario.terrain), sort_keys=False))
    custom = {"biped.scenario": yaml.safe_dump(scenario.to_dict(), sort_keys=False), "biped.sync": sync,
              "biped.scenario_name": scenario.name}
    rec = NodeSpec("biped_bringup", "recorder_node", params_file=config_file("recorder_node"),
                   overrides={"bag_path": str((out / "bag").resolve()), "custom_data": json.dumps(custom)})
    sim_over = {"sync": sync, "terrain_file": terrain_file, "seed": scenario.seed,
                "min_state_subscribers": 2,  # the estimator and the recorder: the bag starts at tick 0
                "pushes": json.dumps([p.as_dict() for p in scenario.pushes]) if scenario.pushes else "",
                "duration": scenario.duration}
    if video:
        sim_over["render_video"] = str((out / "video.mp4").resolve())
    graph = [  # the sim first: in lockstep it holds at tick 0 until the controller answers
        NodeSpec("biped_sim", "sim_node", params_file=config_file("sim_node"), overrides=sim_over,
                 on_exit="stop"),
        NodeSpec("biped_mpc", "estimator_node", params_file=config_file("estimator_node"),
                 overrides={"sync": sync, "use_ground_truth": scenario.estimator == "ground_truth"}),
        NodeSpec("biped_mpc", "mpc_node", params_file=config_file("mpc_node"),
                 overrides={"model": scenario.model, "gait": scenario.gait,
                            "scripted_commands": sync == "lockstep"}),
        NodeSpec("biped_mpc", "lowlevel_node", params_file=config_file("lowlevel_node"),
                 overrides={"sync": sync}),
    ]
    return [rec], graph


class _Interrupted(Exception):
    """SIGINT/SIGTERM arrived while a run was starting or running (raised by :class:`_SignalGuard`)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


class _SignalGuard:
    """SIGINT/SIGTERM handling of a whole run, so that no node process outlives ``biped run``.

    Without it a SIGTERM during start-up (e.g. while waiting for the sim's topics) ended the Python process
    at once: no ``finally`` ran, and the recorder and sim, each in its own session, were left as orphans.
    Inside ``with guard:`` (main thread only) the first signal raises :class:`_Interrupted` in the main
    thread, except inside ``guard.critical()`` blocks (``Launcher.start``: a child forked but not yet in its
    launcher's list could not be stopped), where it is raised at the end of the block, and after
    ``guard.stopping()`` (the final stop of every node), where it is only noted. ``Launcher.wait`` installs
    its own handlers meanwhile (and reports the signal as exit code 128+signal).
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self._critical = 0
        self._stopping = False
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _SignalGuard:
        import threading

        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old.clear()

    def _handler(self, signum: int, _frame: Any) -> None:
        first = self.signum is None
        if first:
            self.signum = signum
        if first and self._critical == 0 and not self._stopping:
            raise _Interrupted(signum)

    @contextmanager
    def critical(self) -> Iterator[None]:
        self._critical += 1
        try:
            yield
        finally:
            self._critical -= 1
        if self._critical == 0 and self.signum is not None and not self._stopping:
            raise _Interrupted(self.signum)

    def stopping(self) -> None:
        self._stopping = True


def run(scenario_path: str | Path, out_dir: str | Path, client: RunClient, sync: str = "lockstep",
        video: bool = False, echo: Callable[[str], None] = print, plots: bool = True) -> int:
    """Run one scenario (module docstring). Returns 0 when the run completed (a fall is a result), 1 when
    a node failed, 128+signal when interrupted (SIGINT/SIGTERM in any phase: every node started so far is
    stopped before returning, see :class:`_SignalGuard`)."""
    from biped_bringup.launcher import Launcher

    if sync not in ("lockstep", "realtime"):
        raise ValueError(f"sync: {sync!r} is not one of lockstep|realtime")
    scenario = load_scenario(scenario_path)
    out = Path(out_dir)
    if (out / "bag").exists():
        raise FileExistsError(f"{out / 'bag'} exists: choose a new --out directory")
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.yaml").write_text(yaml.safe_dump(scenario.to_dict(), sort_keys=False))
    rec_specs, graph_specs = build_specs(scenario, out, sync, video)
    logs = out / "logs"
    quiet = lambda s: (logs / "launcher.log").open("a").write(s + "\n")  # noqa: E731
    logs.mkdir(exist_ok=True)
    code = 1
    wall0 = time.monotonic()
    recorder = sim = ctrl = None
    guard = _SignalGuard()
    with guard:
        try:
            with guard.critical():
                recorder = Launcher(rec_specs, out_dir=logs, echo=quiet)
                recorder.start()
            client.start(scenario)
            deadline = time.monotonic() + 20.0
            while "recorder_node" not in client.node_names() and time.monotonic() < deadline:
                client.poll()
                time.sleep(0.1)
            time.sleep(0.5)
            # the controller first (idle: no state yet), then the sim once this client sees every
            # controller publisher (and so, very likely, the recorder too); the sim holds at tick 0 until
            # both the estimator and the recorder match /joint_states (min_state_subscribers = 2), so the
            # bag starts at tick 0 on every topic
            with guard.critical():
                sim = Launcher(graph_specs[:1], out_dir=logs, echo=quiet)
                ctrl = Launcher(graph_specs[1:], out_dir=logs, echo=quiet)
                ctrl.start()
            deadline = time.monotonic() + 30.0
            ctrl_topics = ("/state_estimate", "/foot_wrenches", "/gait_state", "/mpc/diagnostics",
                           "/joint_command")
            while (min(client.publisher_count(t) for t in ctrl_topics) < 1 and time.monotonic() < deadline
                   and all(r.proc.poll() is None for r in ctrl.running)):
                time.sleep(0.1)
            time.sleep(1.0)
            with guard.critical():
                sim.start()
            last = [0.0]
            sim_start = [None]

            def until() -> bool:
                client.poll()
                now = time.monotonic()
                if now - last[0] >= 1.0:
                    last[0] = now
                    ts = client.sim_time()
                    if sim_start[0] is None and ts > 0:
                        sim_start[0] = (now, ts)
                    s0 = sim_start[0]
                    rtf = (ts - s0[1]) / (now - s0[0]) if s0 and now > s0[0] else 0.0
                    echo(f"  sim t = {ts:6.2f} / {scenario.duration:.2f} s   real-time factor {rtf:5.2f}"
                         f"   wall {now - wall0:6.1f} s")
                dead = [r for r in ctrl.running if r.proc.poll() is not None]
                if dead:
                    failed.append(dead[0].spec.name)
                return client.fell() or client.done() or bool(dead)

            failed: list[str] = []
            code = sim.wait(until=until)
            if code > 128:
                echo(f"run: {signal.Signals(code - 128).name}, stopping all nodes")
            ctrl.stop()
            if client.fell():
                echo(f"  fall at sim t = {client.sim_time():.2f} s")
            if code <= 128 and (failed or sim.failed):
                code = 1
                echo(f"run: node {(failed or [sim.failed])[0]} failed; logs in {logs}")
        except _Interrupted as e:
            echo(f"run: {signal.Signals(e.signum).name}, stopping all nodes")
            code = 128 + e.signum
        finally:
            guard.stopping()  # from here a signal is only noted: the stop must not be abandoned half-way
            for launcher in (ctrl, sim):
                if launcher is not None:
                    launcher.stop()
            if recorder is not None:
                time.sleep(0.5)  # the last messages reach the recorder
                recorder.stop()
            client.close()
    if code == 0 and guard.signum is not None:
        code = 128 + guard.signum
    if code not in (0,):
        return code
    m = report(out / "bag", out, plots=plots)
    echo(summary_table(m))
    video_note = f", {out / 'video.mp4'}" if video else ""
    echo(f"wrote {out / 'metrics.json'}, {out / 'bag'}, {out / 'plots'}{video_note}")
    return 0
