"""The plain loop: the simulator core and the controller core in one process, no DDS.

The same cores as the node graph, configured from the same params files (`config/shared.yaml` and
`config/<node>.yaml`, read by biped_bringup.config_files in `controller_config`), with the graph's
lockstep timing (`BipedController`), so a run here
is the graph's run without the processes (tests/test_loop_vs_graph.py shows the two agree bit for bit, on a
fixed and on a changing command: the graph's commands are stamped). The raw command goes through the MPC
node's command filter at every MPC tick, as mpc_node applies the stamped samples of that tick; nothing is
recorded as a bag. It is ~5-10x faster than the graph: `biped loop`, the sweeps, the regression tests of the
paper's results and the MPC benchmark's recording (biped_bringup.qp_recording) run it.

    loop = PlainLoop(load_scenario("walk_0p5.yaml"))      # step-wise
    while loop.t < 2.0:
        loop.control((0.5, 0.0, 0.0), (0.0, 0.0))          # answer the current tick (torques (10,))
        loop.advance()                                     # step the simulator; True once fallen

    metrics = run_scenario_loop(load_scenario("stairs_1p6.yaml"))   # a scenario's profile -> metrics.json

`overrides` changes node parameters for one run ({"mpc_node": {"attitude_int_limit": 0.1}}), as a params file
would in the graph; `observer(tick, sim, controller)` is called every tick after the controller answered and
before the simulator steps (diagnostics that read the simulator's ground truth, e.g.
`biped sweep --touchdowns`, or `trace_observer`; it must not change either object).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from biped_core.config import param_specs
from biped_core.ticks import seconds_to_tick, tick_to_seconds
from biped_mpc.command import CommandConfig, CommandFilter
from biped_mpc.controller import BipedController, ControllerConfig
from biped_mpc.state import quat_to_rot, rot_to_rpy
from biped_sim.simulator import (
    GroundTruth,
    SimConfig,
    SimState,
    Simulator,
    pushes_from_list,
)
from biped_sim.terrain import terrain_from_dict

from biped_bringup.metrics import RunSeries, compute_metrics
from biped_bringup.scenario import Scenario


def parse_overrides(items: list[str]) -> dict[str, dict[str, Any]]:
    """["mpc_node.attitude_int_limit=0.1", ...] -> {"mpc_node": {"attitude_int_limit": 0.1}} (values parsed as
    YAML: numbers, booleans, lists); ValueError on an item that is not NODE.PARAM=VALUE."""
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, sep, value = item.partition("=")
        node, dot, param = key.partition(".")
        if not sep or not dot or not node or not param:
            raise ValueError(f"--set {item!r}: expected NODE.PARAM=VALUE, e.g. mpc_node.height=0.48")
        parsed = yaml.safe_load(value)
        if isinstance(parsed, str):  # YAML 1.1 reads 1e-3 as a string
            try:
                parsed = float(parsed)
            except ValueError:
                pass
        out.setdefault(node, {})[param] = parsed
    return out


LOOP_NODES = ("mpc_node", "lowlevel_node", "estimator_node", "sim_node")  # whose parameters the loop takes


def controller_config(scenario: Scenario, overrides: Mapping[str, Mapping[str, Any]] | None = None,
                      config_dir: Path | None = None) -> tuple[ControllerConfig, CommandConfig, SimConfig]:
    """The plain loop's configuration, the one place it is built: the params files as the nodes read them,
    with `overrides` ({node: {param: value}}; node "shared": every node that declares the parameter, as
    config/shared.yaml) on top, and the scenario's model, gait, estimator, seed,
    terrain and pushes (as `biped run` gives them to the graph). ValueError on an unknown node or parameter,
    or on a sim_node parameter the loop does not take."""
    from biped_sim.node_config import PLAIN_LOOP_PARAMS

    from biped_bringup.config_files import node_config, node_config_classes

    per_node: dict[str, dict[str, Any]] = {node: dict(values) for node, values in (overrides or {}).items()}
    unknown = set(per_node) - {*LOOP_NODES, "shared"}
    if unknown:
        raise ValueError(f"overrides: no node named {sorted(unknown)} (mpc_node, lowlevel_node, "
                         "estimator_node, sim_node, or shared: every node that reads the parameter)")
    for key, value in per_node.pop("shared", {}).items():  # as a key of config/shared.yaml
        readers = [node for node in LOOP_NODES
                   if key in {s.name for s in param_specs(node_config_classes()[node])}]
        if not readers:
            raise ValueError(f"overrides: shared.{key}: no node of the plain loop reads {key!r}")
        for node in readers:
            per_node.setdefault(node, {})[key] = value

    def config(node: str, **fixed: Any) -> Any:
        """The node's config from its params files, `overrides` and the scenario's values `fixed`."""
        extra = dict(per_node.get(node, {}))
        missing = set(extra) - {s.name for s in param_specs(node_config_classes()[node])}
        if missing:
            raise ValueError(f"overrides: {node} has no parameter {sorted(missing)}")
        ignored = set(extra) - set(PLAIN_LOOP_PARAMS) if node == "sim_node" else set()
        if ignored:  # the scenario sets them (terrain, pushes, seed, duration), or the loop has none (sync)
            raise ValueError(f"overrides: the plain loop does not use sim_node's {sorted(ignored)}; it takes "
                             f"{sorted(PLAIN_LOOP_PARAMS)}")
        return node_config(node, {**extra, **fixed}, config_dir)

    mpc = config("mpc_node", model=scenario.model, gait=scenario.gait)
    cfg = ControllerConfig(planner=mpc.planner, lowlevel=config("lowlevel_node").lowlevel,
                           estimator=config("estimator_node").estimator,
                           use_ground_truth=scenario.estimator == "ground_truth")
    cmd_cfg = mpc.command
    terrain = terrain_from_dict(dict(scenario.terrain) or None)
    # sim_node's IMU noise, fall thresholds and foot switches, the scenario's seed, terrain and pushes (as
    # biped run)
    sim_cfg = config("sim_node", seed=scenario.seed).sim_config(
        terrain, pushes_from_list([p.as_dict() for p in scenario.pushes]))
    check_foot_switches(cfg.lowlevel.late_extend_speed, sim_cfg.foot_switches)
    return cfg, cmd_cfg, sim_cfg


def check_foot_switches(late_extend_speed: float, foot_switches: bool) -> None:
    """ValueError when the low level's late reach is on but the simulated robot has no contact switches (it
    would silently do nothing; LowLevelNodeConfig refuses it without its own foot_switches)."""
    if late_extend_speed > 0 and not foot_switches:  # lowlevel_node's own is true, sim_node's false
        raise ValueError("lowlevel_node.late_extend_speed > 0 needs the feet's contact switches: sim_node's "
                         "foot_switches is false (set it in config/shared.yaml, or --set "
                         "shared.foot_switches=true)")


class PlainLoop:
    """The simulator and the controller (with the MPC node's command filter) stepped together, one 1 ms
    physics tick at a time: `control` answers the current tick's sensor data, `advance` steps the physics.

    `scenario` gives the model, gait, estimator, terrain, pushes and seed (not the command profile: the caller
    passes each tick's command); `overrides` and `config_dir` as in `controller_config`.
    """

    def __init__(self, scenario: Scenario, overrides: Mapping[str, Mapping[str, Any]] | None = None,
                 config_dir: Path | None = None) -> None:
        cfg, cmd_cfg, sim_cfg = controller_config(scenario, overrides, config_dir)
        self.sim = Simulator(sim_cfg)
        self.controller = BipedController(cfg)
        self.command_filter = CommandFilter(cmd_cfg)
        self.tick = 0
        self.command = np.zeros(3)  # the filtered command the planner follows: vx, vy m/s, wz rad/s
        # the sensor data and the ground truth of the tick answered last (reading the sensors draws the IMU
        # noise: once per tick, in control)
        self.state: SimState | None = None
        self.truth: GroundTruth | None = None

    @property
    def t(self) -> float:
        """s of sim time of the current tick."""
        return tick_to_seconds(self.tick)

    @property
    def mpc_tick(self) -> bool:
        """Whether the current tick is one on which the planner solves (every mpc_dt)."""
        return self.tick % self.controller.n_period == 0

    def request_gait(self, name: str) -> None:
        """Change the gait at the next cycle boundary, as /gait_cmd does."""
        self.controller.planner.request_gait(name, self.t)

    def control(self, command: tuple[float, float, float] | np.ndarray,
                posture: tuple[float, float] | np.ndarray) -> np.ndarray:
        """(10,) N m, the controller's answer to the current tick. command (3,): raw vx, vy (m/s, yaw
        frame), wz (rad/s), taken by the command filter on MPC ticks only (as mpc_node applies the samples
        stamped up to its tick); posture (2,) roll, pitch rad."""
        k, t = self.tick, self.t
        st = self.state = self.sim.state()
        gt = self.truth = self.sim.ground_truth()
        if self.mpc_tick:
            self.command_filter.receive(t, *command)
            self.command = self.command_filter.update(t)
        truth = None
        if self.controller.cfg.use_ground_truth:  # angular velocity to world
            truth = (gt.pos, gt.quat, gt.linvel, quat_to_rot(gt.quat) @ gt.angvel)
        return self.controller.step(k, st.q, st.dq, st.quat, st.gyro, st.accel, self.command, posture, truth,
                                    st.foot_switch)

    def advance(self, torque: np.ndarray | None = None) -> bool:
        """Step the simulator with the torques of the last `control` (or `torque` (10,) N m: e.g. an older
        answer, scripts/command_delay.py), on to the next tick; True once the robot has fallen (the
        simulator's fall thresholds)."""
        self.sim.step(self.controller.torque if torque is None else torque)
        self.tick += 1
        return self.sim.fallen


def trace_observer(every: int, out: Callable[[str], None] = print) -> Callable[[int, Any, Any], None]:
    """An observer for `run_scenario_loop` that prints one line every `every` ticks: tick, ground-truth
    position (m) and velocity (m/s), the estimated velocity, the estimated roll/pitch/yaw (deg), the MPC's
    status and solve time (ms), and the largest joint torque (N m)."""
    if every < 1:
        raise ValueError(f"trace every {every} ticks: must be >= 1")

    def observe(tick: int, sim: Simulator, ctl: BipedController) -> None:
        if tick % every:
            return
        gt, e, r = sim.ground_truth(), ctl.estimate, ctl.planner.last_result
        assert e is not None and r is not None  # observers run after control(); tick 0 plans
        rpy = np.degrees(rot_to_rpy(e.rotation))
        out(f"{tick:6d} p {_vec(gt.pos, 3)} v {_vec(gt.linvel, 2)} est_v {_vec(e.linear_velocity, 2)} "
            f"rpy {_vec(rpy, 1)} {r.status} {r.solve_time_ms:.2f} ms |tau| {np.abs(ctl.torque).max():.1f}")

    return observe


def _vec(a: np.ndarray, decimals: int) -> str:
    return "[" + " ".join(f"{x:+.{decimals}f}" for x in a) + "]"


def run_scenario_loop(scenario: Scenario, config_dir: Path | None = None,
                      overrides: Mapping[str, Mapping[str, Any]] | None = None,
                      observer: Callable[[int, Any, Any], None] | None = None) -> dict[str, Any]:
    """Simulate `scenario` (its command and posture profiles) in the plain loop until its duration or a
    fall; returns metrics.json's dict."""
    loop = PlainLoop(scenario, overrides, config_dir)
    sim, ctl = loop.sim, loop.controller
    n = seconds_to_tick(scenario.duration)
    t_arr = np.zeros(n)
    pos, quat, vel, omega = (np.zeros((n, 3)), np.zeros((n, 4)), np.zeros((n, 3)), np.zeros((n, 3)))
    cmd_arr, est_vel = np.zeros((n, 3)), np.zeros((n, 3))
    tau_arr, qd_arr = np.zeros((n, 10)), np.zeros((n, 10))
    contact = np.zeros((n, 2), bool)
    solve_ms, success = [], []
    wall0 = time.perf_counter()
    fall_t = None
    k_end = n
    for k in range(n):
        t = loop.t
        cmd = scenario.command_at(t)
        tau = loop.control(cmd, scenario.posture_at(t))
        st, gt = loop.state, loop.truth
        assert st is not None and gt is not None and ctl.estimate is not None  # set by loop.control
        if loop.mpc_tick and ctl.planner.last_result is not None:
            solve_ms.append(ctl.planner.last_result.solve_time_ms)
            success.append(ctl.planner.last_result.success)
        t_arr[k], pos[k], quat[k], vel[k], omega[k] = t, gt.pos, gt.quat, gt.linvel, gt.angvel
        cmd_arr[k], tau_arr[k], qd_arr[k] = cmd, tau, st.dq
        est_vel[k] = ctl.estimate.linear_velocity
        # as /ground_truth/foot_contact's in_contact; the switches read at this tick are that very test
        contact[k] = st.foot_switch if st.foot_switch is not None else sim.foot_switches()
        if observer is not None:
            observer(k, sim, ctl)
        if loop.advance():
            fall_t = sim.t
            k_end = k + 1
            break
    sl = slice(0, k_end)
    series = RunSeries(t=t_arr[sl], pos=pos[sl], quat_wxyz=quat[sl], vel_world=vel[sl], cmd=cmd_arr[sl],
                       omega_body=omega[sl], tau_t=t_arr[sl], tau=tau_arr[sl], qd_t=t_arr[sl],
                       qd=qd_arr[sl],
                       contact_t=t_arr[sl], contact=contact[sl], est_t=t_arr[sl], est_vel=est_vel[sl],
                       mpc_solve_ms=np.array(solve_ms), mpc_success=np.array(success, bool),
                       fall_event_t=fall_t)
    m = compute_metrics(series)
    wall = time.perf_counter() - wall0
    m.update(scenario=scenario.name, model=scenario.model, gait=scenario.gait, sync="plain_loop",
             estimator=scenario.estimator, contact_source="ground_truth_contact_forces",
             wall_time_s=wall, real_time_factor=m["sim_time_s"] / wall)
    return m
