"""Run a scenario in a plain Python loop: the simulator core and the controller core, no DDS.

The same cores as the node graph, configured from the same `config/<node>.yaml` files through
`biped_mpc.params`, with the graph's lockstep timing (`BipedController`), so a run here is the graph's run
without the processes (tests/test_loop_vs_graph.py shows the two agree bit for bit, on a fixed and on a
changing command: the graph's commands are stamped). Here the command profile goes through the MPC node's
command filter at every MPC tick, as mpc_node applies the stamped samples of that tick; nothing is recorded
as a bag. It is ~5-10x faster than the graph: use it for sweeps and for the regression tests of the paper's
results.

    from biped_bringup.loop_runner import run_scenario_loop
    metrics = run_scenario_loop(load_scenario("stairs_1p6.yaml"))

`overrides` changes node parameters for one run ({"mpc_node": {"attitude_int_limit": 0.1}}), as a params file
would in the graph; `observer(tick, sim, controller)` is called every tick after the controller answered and
before the simulator steps (diagnostics that read the simulator's ground truth, e.g.
`scripts/random_stairs_sweep.py --touchdowns`; it must not change either object).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from biped_core.config import param_specs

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


def run_scenario_loop(scenario: Scenario, config_dir: Path | None = None,
                      overrides: Mapping[str, Mapping[str, Any]] | None = None,
                      observer: Callable[[int, Any, Any], None] | None = None) -> dict[str, Any]:
    """Simulate `scenario` with the controller in a plain loop; returns metrics.json's dict."""
    from biped_mpc.command import CommandFilter
    from biped_mpc.controller import BipedController, ControllerConfig
    from biped_mpc.state import quat_to_rot
    from biped_sim.node_config import PLAIN_LOOP_PARAMS
    from biped_sim.simulator import CONTACT_FORCE_N, Simulator, pushes_from_list
    from biped_sim.terrain import terrain_from_dict

    from biped_bringup.config_files import node_config, node_config_classes

    overrides = dict(overrides or {})
    unknown = set(overrides) - {"mpc_node", "lowlevel_node", "estimator_node", "sim_node"}
    if unknown:
        raise ValueError(f"overrides: no node named {sorted(unknown)} (mpc_node, lowlevel_node, "
                         "estimator_node, sim_node)")

    def config(node: str, **fixed: Any) -> Any:
        """The node's config from its params files, `overrides` and the scenario's values `fixed`."""
        extra = dict(overrides.get(node, {}))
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
    cmd_filter = CommandFilter(mpc.command)
    terrain = terrain_from_dict(dict(scenario.terrain) or None)
    # sim_node's IMU noise and fall thresholds, the scenario's seed, terrain and pushes (as biped run)
    sim = Simulator(config("sim_node", seed=scenario.seed).sim_config(
        terrain, pushes_from_list([p.as_dict() for p in scenario.pushes])))
    ctl = BipedController(cfg)
    n = int(round(scenario.duration * 1000))
    t_arr = np.zeros(n)
    pos, quat, vel, omega = (np.zeros((n, 3)), np.zeros((n, 4)), np.zeros((n, 3)), np.zeros((n, 3)))
    cmd_arr, est_vel = np.zeros((n, 3)), np.zeros((n, 3))
    tau_arr, qd_arr = np.zeros((n, 10)), np.zeros((n, 10))
    contact = np.zeros((n, 2), bool)
    solve_ms, success = [], []
    cmd = np.zeros(3)
    wall0 = time.perf_counter()
    fall_t = None
    k_end = n
    for k in range(n):
        t = k * 1e-3
        st, gt = sim.state(), sim.ground_truth()
        if k % ctl.n_period == 0:
            cmd_filter.receive(t, *scenario.command_at(t))
            cmd = cmd_filter.update(t)
        roll, pitch = scenario.posture_at(t)
        truth = (gt.pos, gt.quat, gt.linvel, quat_to_rot(gt.quat) @ gt.angvel)  # angular velocity to world
        tau = ctl.step(k, st.q, st.dq, st.quat, st.gyro, st.accel, cmd, (roll, pitch), truth)
        if k % ctl.n_period == 0 and ctl.planner.last_result is not None:
            solve_ms.append(ctl.planner.last_result.solve_time_ms)
            success.append(ctl.planner.last_result.success)
        t_arr[k], pos[k], quat[k], vel[k], omega[k] = t, gt.pos, gt.quat, gt.linvel, gt.angvel
        cmd_arr[k], tau_arr[k], qd_arr[k] = scenario.command_at(t), tau, st.dq
        est_vel[k] = ctl.estimate.linear_velocity
        contact[k] = sim.foot_contact_forces()[:, 2] > CONTACT_FORCE_N  # as /ground_truth/foot_contact
        if observer is not None:
            observer(k, sim, ctl)
        sim.step(tau)
        if sim.fallen and fall_t is None:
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
