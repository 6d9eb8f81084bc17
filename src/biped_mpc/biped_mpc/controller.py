"""The whole controller as one plain-Python object: estimator -> MPC planner (every MPC period) -> low level.

It follows exactly the data flow and timing of the node graph in lockstep, so a plain loop with the simulator
and the DDS graph produce the same trajectory:
- at tick k the estimator takes the sensor data of tick k and the contact timing of the latest plan made
  before tick k (the plan of tick 30 floor((k-1)/30)); at k = 0 both feet are assumed in stance;
- on ticks with k % mpc_period == 0 the planner solves on the estimate of tick k;
- the low level answers tick k with the estimate of tick k and the plan of tick
  mpc_period floor(k/mpc_period).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from biped_core.arrays import BoolArray, FloatArray
from biped_core.ticks import period_ticks, tick_to_seconds

from biped_mpc.estimator import EstimatorConfig, StateEstimator
from biped_mpc.kinematics import BipedKinematics
from biped_mpc.lowlevel import LowLevelConfig, LowLevelController
from biped_mpc.planner import LocomotionPlanner, PlannerConfig
from biped_mpc.state import BodyEstimate, Plan


@dataclass(frozen=True)
class ControllerConfig:
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    lowlevel: LowLevelConfig = field(default_factory=LowLevelConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    physics_dt: float = 0.001  # s
    use_ground_truth: bool = False  # debugging only: feed the controllers the simulator's true state

    @property
    def mpc_period_ticks(self) -> int:
        return mpc_period_ticks(self.planner.mpc.dt, self.physics_dt)


def mpc_period_ticks(mpc_dt: float, physics_dt: float) -> int:
    """Number of physics ticks per MPC period (biped_core.ticks.period_ticks); ValueError for a period that
    is not an integer multiple of the physics step."""
    return period_ticks(mpc_dt, physics_dt)


def estimator_contact(plan: Plan | None, t: float, settle: float = 0.02) -> FloatArray:
    """(2,) trust in [0, 1] that each foot is a fixed anchor at time t, from the latest plan's timing.

    0 in swing; in stance it ramps from 0 to 1 over the first `settle` s after touch-down and back to 0 over
    the last `settle`/2 s before lift-off (the foot lands late or rolls at the edges of stance), as the MIT
    Cheetah 3 estimator does with its phase-based trust. Both feet are trusted before any plan exists.
    """
    if plan is None:
        return np.ones(2)
    trust = [1.0, 1.0]
    # Python floats (the same doubles as numpy's scalars, without their per-element overhead)
    starts, durations, cycle = plan.swing_start.tolist(), plan.swing_duration.tolist(), plan.cycle_time
    for i in range(2):
        dur = durations[i]
        if dur <= 0:
            continue
        start = starts[i]
        if start - 1e-9 <= t < start + dur - 1e-9:
            trust[i] = 0.0
            continue
        end = start + dur if t >= start + dur - 1e-9 else start - cycle + dur
        since = t - end
        until = start - t if t < start else start + cycle - t
        # min(max()) is np.clip's operations on a scalar (NaN and -0.0 included)
        trust[i] = min(max(since / settle, 0.0), 1.0) * min(max(until / (settle / 2), 0.0), 1.0)
    return np.array(trust)


GroundTruthPose = tuple[FloatArray, FloatArray, FloatArray, FloatArray]
"""The simulator's trunk state, used instead of the estimate when use_ground_truth: position (3,) m,
quaternion (4,) w, x, y, z, linear velocity (3,) m/s and angular velocity (3,) rad/s, both world frame."""


class BipedController:
    """Estimator + planner + low level with the node graph's timing."""

    def __init__(self, cfg: ControllerConfig, kinematics: BipedKinematics | None = None) -> None:
        self.cfg = cfg
        self.kin = kinematics or BipedKinematics()
        self.estimator = StateEstimator(cfg.estimator, self.kin)
        self.planner = LocomotionPlanner(cfg.planner, self.kin)
        self.lowlevel = LowLevelController(cfg.lowlevel, self.kin)
        self.plan: Plan | None = None
        self.estimate: BodyEstimate | None = None
        self.torque = np.zeros(10)  # N m, the answer of the latest step()
        self.n_period = cfg.mpc_period_ticks

    def estimate_state(self, tick: int, q: FloatArray, dq: FloatArray, imu_quat: FloatArray, gyro: FloatArray,
                       accel: FloatArray, ground_truth: GroundTruthPose | None = None,
                       foot_switch: BoolArray | None = None) -> BodyEstimate:
        """The estimate of tick `tick`; foot_switch (2,) bool, the feet's contact switches of that tick
        (None: none), passed on in the estimate as estimator_node passes /foot_switches on."""
        contact = estimator_contact(self.plan, tick_to_seconds(tick))
        est = self.estimator.update(tick, q, dq, imu_quat, gyro, accel, contact)
        if self.cfg.use_ground_truth and ground_truth is not None:
            pos, quat, lin_vel, ang_vel_world = ground_truth
            est = BodyEstimate(tick, pos, quat, lin_vel, ang_vel_world, est.q, est.dq, contact,
                               "ground_truth")
        est.foot_switch = foot_switch
        self.estimate = est
        return est

    def step(self, tick: int, q: FloatArray, dq: FloatArray, imu_quat: FloatArray, gyro: FloatArray,
             accel: FloatArray, cmd: npt.ArrayLike, posture: npt.ArrayLike,
             ground_truth: GroundTruthPose | None = None, foot_switch: BoolArray | None = None) -> FloatArray:
        """(10,) torques answering the sensor data of tick `tick` (foot_switch: as estimate_state)."""
        est = self.estimate_state(tick, q, dq, imu_quat, gyro, accel, ground_truth, foot_switch)
        if tick % self.n_period == 0:
            self.plan = self.planner.update(tick_to_seconds(tick), est, np.asarray(cmd, float),
                                            np.asarray(posture, float))
        self.torque = self.lowlevel.step(est, self.plan)
        return self.torque
