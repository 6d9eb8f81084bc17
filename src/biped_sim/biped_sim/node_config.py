"""sim_node's parameters: one config dataclass (each default, unit and description written once).

The node declares exactly these (biped_ros.params.declare_config); the plain loop reads the subset that
describes the simulated robot (IMU noise, fall thresholds, hold_last_valid: `PLAIN_LOOP_PARAMS`) from the
same params files, and takes the terrain, pushes and seed from its scenario instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from biped_core.config import foot_switches_param, param, sync_param
from biped_core.ticks import PHYSICS_DT

from biped_sim.pacing import MAX_CATCH_UP_LIMIT
from biped_sim.render import DEFAULT_SIZE, check_size
from biped_sim.simulator import (
    DEFAULT_FALL_HEIGHT,
    DEFAULT_FALL_TILT_DEG,
    ImuNoise,
    Push,
    SimConfig,
)
from biped_sim.terrain import FLAT, TerrainConfig


def terrain_file_param() -> Any:
    """The terrain the sim runs (and the live view, foxglove_node, draws): one definition for both."""
    return param("", "", "terrain YAML path ('' = flat floor), e.g. "
                 "src/biped_bringup/config/terrain_paper_stairs.yaml", name="terrain_file")


@dataclass(frozen=True)
class SimNodeConfig:
    """sim_node: the simulator (SimConfig, given the terrain and pushes it loads) and the node's timing."""

    sync: str = sync_param()
    lockstep_timeout: float = param(1.0, "s wall", "wait this long for a tick's /joint_command, then step "
                                    "with the last valid one (counted); 0 = never")
    terrain_file: str = terrain_file_param()
    imu_noise_orientation: float = param(0.0, "rad", "std of a random small rotation of the IMU orientation")
    imu_noise_gyro: float = param(0.0, "rad/s", "std of the gyro noise (body frame)")
    imu_noise_accel: float = param(0.0, "m/s^2", "std of the accelerometer noise (body frame)")
    seed: int = param(0, "", "seed of the IMU noise generator")
    pushes: str = param("", "", "'' or a YAML/JSON list of {t: s, force: [N, N, N] world frame, "
                        "duration: s}, or the path of a YAML file holding one")
    fall_height: float = param(DEFAULT_FALL_HEIGHT, "m", "trunk CoM height below which the robot has fallen "
                               "(standing: 0.5 m)")
    fall_tilt_deg: float = param(DEFAULT_FALL_TILT_DEG, "deg", "trunk tilt from vertical beyond which the "
                                 "robot has fallen")
    hold_last_valid: bool = param(True, "", "a refused command applies the last valid one (false: zero "
                                  "torque)")
    foot_switches: bool = foot_switches_param()
    stale_damping: float = param(1.0, "N m s/rad", "joint damping -d dq the sim applies while commands have "
                                 "stopped: from the 2nd consecutive lockstep timeout, or in realtime after "
                                 "command_timeout (a dead or stopped low level)")
    command_timeout: float = param(0.03, "s wall", "realtime: no valid /joint_command for this long -> "
                                   "stale_damping (one MPC period)")
    render_video: str = param("", "", "MP4 path of a headless rendering ('' = off; wall per frame in "
                              "software EGL: ~35 ms at 320x240, ~120 ms at 640x480)")
    render_fps: float = param(30.0, "1/s", "frames per second of sim time in the video")
    render_width: int = param(DEFAULT_SIZE[0], "px", "video width (even, 16-1920)")
    render_height: int = param(DEFAULT_SIZE[1], "px", "video height (even, 16-1080)")
    duration: float = param(0.0, "s", "sim time, then a 'done' event on /sim/events and exit 0 (0 = forever)")
    diagnostics_period: float = param(0.1, "s", "sim time between /diagnostics messages")
    tf_period: float = param(0.005, "s", "sim time between /tf messages (odom -> base_link and every joint; "
                             "0 = no /tf); /tf_static and /robot_description are published once, latched")
    min_state_subscribers: int = param(1, "", "hold at tick 0 until this many subscribers match "
                                       "/joint_states (biped run: 2, the estimator and the recorder)")
    wait_for_nodes: str = param("", "", "comma-separated node names: hold at tick 0 until each has a "
                                "subscription matched on /joint_states too (biped run: estimator_node,"
                                "recorder_node, so another subscriber cannot stand in for the recorder "
                                "and the bag starts at tick 0)")
    real_time_factor: float = param(1.0, "", "realtime: sim seconds stepped per wall second (1: real time; "
                                    "below 1 a slowed-down realtime for a machine too slow for 1; "
                                    "command_timeout is then divided by it)")
    max_catch_up_ticks: int = param(1, "", "realtime: most ticks stepped in one timer callback when the "
                                    "sim runs late (1: never faster than its pace, the lag given up and "
                                    "counted as slipped_ticks; more: catch up in bursts of steps)")

    def __post_init__(self) -> None:
        if not (0.0 <= self.lockstep_timeout <= 3600.0):
            raise ValueError(f"parameter 'lockstep_timeout' = {self.lockstep_timeout}: allowed [0, 3600] s")
        if not (0.0 <= self.stale_damping <= 100.0 and 0.0 < self.command_timeout <= 10.0):
            raise ValueError(f"parameters 'stale_damping' = {self.stale_damping} (allowed [0, 100] "
                             f"N m s/rad), 'command_timeout' = {self.command_timeout} (allowed (0, 10] s)")
        if not (0.01 <= self.real_time_factor <= 1.0):
            raise ValueError(f"parameter 'real_time_factor' = {self.real_time_factor}: allowed [0.01, 1]")
        if not (1 <= self.max_catch_up_ticks <= MAX_CATCH_UP_LIMIT):
            raise ValueError(f"parameter 'max_catch_up_ticks' = {self.max_catch_up_ticks}: allowed "
                             f"[1, {MAX_CATCH_UP_LIMIT}]")
        if not (0.0 <= self.duration <= 1e6):
            raise ValueError(f"parameter 'duration' = {self.duration}: allowed [0, 1e6] s")
        if not (PHYSICS_DT <= self.diagnostics_period <= 10.0):
            raise ValueError(f"parameter 'diagnostics_period' = {self.diagnostics_period}: "
                             "allowed [1e-3, 10] s")
        if not (self.tf_period == 0.0 or PHYSICS_DT <= self.tf_period <= 10.0):
            raise ValueError(f"parameter 'tf_period' = {self.tf_period}: allowed 0 or [1e-3, 10] s")
        if abs(self.tf_period / PHYSICS_DT - round(self.tf_period / PHYSICS_DT)) > 1e-9:
            raise ValueError(f"parameter 'tf_period' = {self.tf_period}: not a whole number of 1 ms ticks")
        if not (math.isfinite(self.render_fps) and 0.0 < self.render_fps <= 1000.0):
            raise ValueError(f"parameter 'render_fps' = {self.render_fps}: allowed (0, 1000]")
        check_size(self.render_width, self.render_height)  # "render size WxH: ..."
        self.sim_config()  # the simulator's own checks (IMU noise, fall thresholds, seed)

    def sim_config(self, terrain: TerrainConfig = FLAT, pushes: tuple[Push, ...] = ()) -> SimConfig:
        """The simulator's configuration, with the terrain and pushes parsed by the caller."""
        return SimConfig(terrain=terrain, seed=self.seed,
                         imu_noise=ImuNoise(self.imu_noise_orientation, self.imu_noise_gyro,
                                            self.imu_noise_accel),
                         fall_height=self.fall_height, fall_tilt_deg=self.fall_tilt_deg, pushes=pushes,
                         hold_last_valid=self.hold_last_valid, foot_switches=self.foot_switches)


# what the plain loop's simulator takes from sim_node's parameters (the scenario gives terrain, pushes, seed)
PLAIN_LOOP_PARAMS: tuple[str, ...] = ("imu_noise_orientation", "imu_noise_gyro", "imu_noise_accel",
                                      "fall_height", "fall_tilt_deg", "hold_last_valid", "foot_switches")
