"""sim_node's parameters: what of them the simulator (and so the plain loop) uses."""

from __future__ import annotations

import dataclasses

import pytest
from biped_core.config import ConfigError, config_from_params, param_specs
from biped_sim.node_config import PLAIN_LOOP_PARAMS, SimNodeConfig
from biped_sim.simulator import SimConfig

CHANGED = {"sync": "realtime", "lockstep_timeout": 2.0, "terrain_file": "x.yaml",
           "imu_noise_orientation": 0.01, "imu_noise_gyro": 0.02, "imu_noise_accel": 0.03, "seed": 3,
           "pushes": "[]", "fall_height": 0.3, "fall_tilt_deg": 45.0, "hold_last_valid": False,
           "render_video": "v.mp4", "render_fps": 25.0, "duration": 4.0, "diagnostics_period": 0.2,
           "tf_period": 0.01, "min_state_subscribers": 2, "render_width": 320, "render_height": 240,
           "stale_damping": 2.0, "command_timeout": 0.05, "real_time_factor": 0.5,
           "wait_for_nodes": "recorder_node", "foot_switches": False, "max_catch_up_ticks": 3}


def test_the_simulator_uses_exactly_the_plain_loop_params_and_the_seed() -> None:
    assert set(CHANGED) == {s.name for s in param_specs(SimNodeConfig)}
    base = SimNodeConfig().sim_config()
    assert base == SimConfig()
    for name, value in CHANGED.items():
        changed = dataclasses.replace(SimNodeConfig(), **{name: value}).sim_config() != base
        assert changed == (name in PLAIN_LOOP_PARAMS or name == "seed"), name


@pytest.mark.parametrize(("name", "value", "match"), [
    ("sync", "fast", "not one of lockstep|realtime"),
    ("lockstep_timeout", -1.0, "lockstep_timeout"),
    ("tf_period", 0.0025, "whole number of 1 ms ticks"),
    ("tf_period", -0.001, "tf_period"),
    ("diagnostics_period", 0.0, "diagnostics_period"),
    ("fall_height", 2.0, "fall_height"),
    ("imu_noise_gyro", -0.1, "imu noise"),
    ("render_fps", 0.0, "render_fps"),
    ("render_width", 641, "render size 641x480"),
    ("render_height", 4000, "render size 640x4000"),
    ("stale_damping", -1.0, "stale_damping"),
    ("real_time_factor", 0.0, "real_time_factor"),
    ("real_time_factor", 2.0, "real_time_factor"),
    ("command_timeout", 0.0, "command_timeout"),
    ("max_catch_up_ticks", 0, "max_catch_up_ticks"),
    ("max_catch_up_ticks", 51, "max_catch_up_ticks"),
])
def test_bad_values_are_refused_by_name(name, value, match) -> None:
    with pytest.raises((ConfigError, ValueError), match=match):
        config_from_params(SimNodeConfig, {name: value})

