"""biped_bringup.touchdowns: the landing labels, and the plain loop's parameter overrides it is used with."""

import numpy as np
import pytest
from biped_bringup.loop_runner import parse_overrides, run_scenario_loop
from biped_bringup.scenario import scenario_from_dict
from biped_bringup.touchdowns import EARLY_S, LATE_S, TILT_DEG, Touchdown, TouchdownLog, classify


def test_flat_on_time_level_landing():
    assert classify(0.04, 0.04, 0.0, 0.0) == "flat"


def test_toe_over_the_higher_stair_is_straddle_up():
    assert classify(0.06, 0.02, 0.0, 0.0) == "straddle-up"
    assert classify(0.02, 0.06, 0.0, 0.0) == "straddle-down"


def test_timing_labels_use_the_stated_thresholds():
    assert classify(0.0, 0.0, -EARLY_S - 1e-3, 0.0) == "flat+early"
    assert classify(0.0, 0.0, -EARLY_S + 1e-3, 0.0) == "flat"
    assert classify(0.0, 0.0, LATE_S + 1e-3, 0.0) == "flat+late"
    assert classify(0.0, 0.0, None, 0.0) == "flat+late"  # no contact yet when classified


def test_tilt_label_either_sign():
    assert classify(0.06, 0.02, -0.03, TILT_DEG + 1) == "straddle-up+early+tilted"
    assert classify(0.0, 0.0, 0.0, -TILT_DEG - 1) == "flat+tilted"


def test_before_selects_the_window():
    log = TouchdownLog(terrain=None)
    log.touchdowns = [Touchdown(1.0, "left", "flat"), Touchdown(1.5, "right", "flat+late")]
    assert [td.t for td in log.before(1.7)] == [1.5]
    assert [td.t for td in log.before(1.7, window=1.0)] == [1.0, 1.5]


def _short_walk():
    return scenario_from_dict({"name": "w", "duration": 0.05, "gait": "walk", "model": 3,
                               "commands": [{"t": 0.0}]})


def test_overrides_reject_unknown_nodes_and_parameters():
    with pytest.raises(ValueError, match="no node named"):
        run_scenario_loop(_short_walk(), overrides={"recorder_node": {"bag_path": "x"}})
    with pytest.raises(ValueError, match="has no parameter"):
        run_scenario_loop(_short_walk(), overrides={"sim_node": {"imu_noise": 0.1}})
    with pytest.raises(ValueError, match="does not use sim_node's"):  # the scenario's seed applies
        run_scenario_loop(_short_walk(), overrides={"sim_node": {"seed": 3}})
    with pytest.raises(ValueError, match="has no parameter"):
        run_scenario_loop(_short_walk(), overrides={"mpc_node": {"attitude_int_limt": 0.1}})


def test_overrides_change_the_run_and_observer_sees_every_tick():
    ticks = []
    m = run_scenario_loop(_short_walk(), overrides={"mpc_node": {"height": 0.45}},
                          observer=lambda k, sim, ctl: ticks.append((k, ctl.planner.cfg.height)))
    assert [k for k, _ in ticks] == list(range(50))
    assert all(h == 0.45 for _, h in ticks)
    assert m["sim_time_s"] == pytest.approx(0.05, abs=2e-3)


def test_parse_overrides():
    assert parse_overrides(["mpc_node.attitude_int_limit=0.1", "mpc_node.leg_momentum=false",
                            "lowlevel_node.kp_swing=[1, 2, 3]"]) == {
        "mpc_node": {"attitude_int_limit": 0.1, "leg_momentum": False},
        "lowlevel_node": {"kp_swing": [1, 2, 3]}}
    for bad in ("mpc_node.height", "height=0.5", ".height=0.5", "mpc_node.=1"):
        with pytest.raises(ValueError, match="NODE.PARAM=VALUE"):
            parse_overrides([bad])


def test_sim_node_parameters_reach_the_plain_loops_simulator():
    """sim_node.yaml's IMU noise and fall thresholds apply in the plain loop as in the graph's sim_node."""
    seen = []
    run_scenario_loop(_short_walk(), overrides={"sim_node": {"imu_noise_gyro": 0.02, "fall_height": 0.3}},
                      observer=lambda k, sim, ctl: seen.append(sim.config))
    assert seen[0].imu_noise.gyro == 0.02 and seen[0].fall_height == 0.3
    run_scenario_loop(_short_walk(), observer=lambda k, sim, ctl: seen.append(sim.config))
    assert seen[-1].imu_noise.gyro == 0.0 and seen[-1].fall_height == 0.25  # config/sim_node.yaml


class _FakePlan:
    """The left foot swings over [0, 0.15) s; the right one stands."""

    swing_start, swing_duration = np.array([0.0, 1.0]), np.array([0.15, 0.15])

    def in_swing(self, t):
        return np.array([t < 0.15, False])

    def swing_phase(self, t):
        return np.array([min(t / 0.15, 1.0), 0.0])


class _FakeSim:
    def __init__(self):
        self.fz = 0.0

    def foot_contact_forces(self):
        return np.array([[0.0, 0.0, self.fz], [0.0, 0.0, 100.0]])

    def site_pos(self, name):
        return np.array([10.0, 0.0, 0.0])  # off the stairs: no landing is classified


def test_scuffs_are_mid_swing_contacts_after_lift_off():
    from types import SimpleNamespace

    log = TouchdownLog(terrain=SimpleNamespace(start_x=0.0, end_x=1.0))
    sim, ctl = _FakeSim(), SimpleNamespace(plan=_FakePlan())
    for tick in range(150):
        t = tick * 1e-3
        # still on the ground at lift-off (not a scuff), airborne, a 5 ms contact at 60 ms, and the landing
        sim.fz = 50.0 if t < 0.005 or 0.060 <= t < 0.065 or t >= 0.140 else 0.0
        log(tick, sim, ctl)
    assert [(sc.leg, round(sc.t, 3)) for sc in log.scuffs] == [("left", 0.06)]
    assert log.scuffs[0].phase == pytest.approx(0.4)
    assert log.scuffs_before(0.1) == log.scuffs and log.scuffs_before(0.2) == []
