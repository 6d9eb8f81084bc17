"""The plain loop: its configuration comes from the nodes' YAML, its step-wise API is what run_scenario_loop
runs, and its trace prints on schedule. (Its agreement with the node graph: tests/test_loop_vs_graph.py.)"""

import dataclasses

import numpy as np
import pytest
from biped_bringup.config_files import node_config
from biped_bringup.loop_runner import (
    PlainLoop,
    controller_config,
    run_scenario_loop,
    trace_observer,
)
from biped_bringup.scenario import scenario_from_dict


def _walk(duration: float = 0.3, **extra):
    return scenario_from_dict({"name": "w", "duration": duration, "gait": "walk", "model": 2,
                               "commands": [{"t": 0.0}, {"t": 0.3, "vx": 0.3}], **extra})


def test_controller_config_is_the_yaml_with_the_scenario_and_the_overrides():
    mpc, low, est = node_config("mpc_node"), node_config("lowlevel_node"), node_config("estimator_node")
    cfg, cmd, sim = controller_config(_walk(seed=4), {"mpc_node": {"cycle_time": 0.32}})
    # the params files' configs, with the scenario's gait and model and the override's cycle time
    assert cfg.planner == dataclasses.replace(mpc.planner, gait="walk", cycle_time=0.32,
                                              mpc=dataclasses.replace(mpc.planner.mpc, model=2))
    assert cfg.lowlevel == low.lowlevel and cfg.estimator == est.estimator and cmd == mpc.command
    assert cfg.planner.gait == "walk" and cfg.planner.mpc.model == 2  # the scenario's, not the YAML's
    assert cfg.planner.cycle_time == 0.32  # the override's
    assert sim.seed == 4 and not cfg.use_ground_truth
    with pytest.raises(ValueError, match="no parameter"):
        controller_config(_walk(), {"mpc_node": {"heigth": 0.4}})


def test_shared_overrides_set_every_node_that_reads_the_key():
    """"shared" is config/shared.yaml for one run: the contact switches off for the sim (and the low level,
    which then refuses a late reach); a key no node of the loop reads, or a late reach without switches, is a
    ValueError."""
    assert controller_config(_walk())[2].foot_switches  # the default: the robot has switches
    off = {"shared": {"foot_switches": False}, "lowlevel_node": {"late_extend_speed": 0.0}}
    cfg, _, sim = controller_config(_walk(), off)
    assert not sim.foot_switches and cfg.lowlevel.late_extend_speed == 0.0
    with pytest.raises(ValueError, match="needs the feet's contact switches"):
        controller_config(_walk(), {"shared": {"foot_switches": False}})  # the low level's reach is on
    with pytest.raises(ValueError, match="needs the feet's contact switches"):  # the sim's own switches off
        controller_config(_walk(), {"sim_node": {"foot_switches": False}})
    with pytest.raises(ValueError, match="no node of the plain loop reads"):
        controller_config(_walk(), {"shared": {"no_such_key": 1}})


def test_step_wise_loop_is_what_run_scenario_loop_runs():
    """Stepping PlainLoop by hand with the scenario's profiles gives the run's torques bit for bit."""
    sc = _walk()
    seen = []
    run_scenario_loop(sc, observer=lambda k, sim, ctl: seen.append(ctl.torque.copy()))
    loop = PlainLoop(sc)
    mpc_ticks = []
    for k in range(len(seen)):
        assert loop.tick == k
        tau = loop.control(sc.command_at(loop.t), sc.posture_at(loop.t))
        np.testing.assert_array_equal(tau, seen[k])
        if loop.mpc_tick:
            mpc_ticks.append(k)
        assert not loop.advance()
    assert len(seen) == 300 and mpc_ticks == list(range(0, 300, 30))
    assert np.all(loop.command >= 0.0) and loop.command[0] > 0.0  # the filtered command follows the ramp


def test_trace_prints_every_n_ticks():
    lines = []
    run_scenario_loop(_walk(0.1), observer=trace_observer(30, out=lines.append))
    assert [int(ln.split()[0]) for ln in lines] == [0, 30, 60, 90]
    assert all("optimal" in ln and "|tau|" in ln for ln in lines), lines
    with pytest.raises(ValueError):
        trace_observer(0)
