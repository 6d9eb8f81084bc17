"""The parameters of the controller nodes: one config dataclass per node, holding the core's config.

Every parameter's default, unit and description is written once, on its dataclass field
(biped_core.config.param); the nodes declare exactly these as ROS parameters (biped_ros.params), the plain
loop and the benchmarks build the same configs from the same params files (biped_bringup.config_files), and
docs/PARAMETERS.md lists them (`biped params`). The node-level fields (sync, waits) are the shells' own.
"""

from __future__ import annotations

from dataclasses import dataclass

from biped_core.config import foot_switches_param, mpc_dt_param, nested, param, sync_param
from biped_core.ticks import period_ticks

from biped_mpc.command import CommandConfig
from biped_mpc.estimator import EstimatorConfig
from biped_mpc.lowlevel import LowLevelConfig
from biped_mpc.planner import PlannerConfig


@dataclass(frozen=True)
class EstimatorNodeConfig:
    """estimator_node: the filter, plus its lockstep wait for the contact timing of /gait_state."""

    estimator: EstimatorConfig = nested(EstimatorConfig)
    sync: str = sync_param()
    mpc_dt: float = mpc_dt_param()
    gait_wait_timeout: float = param(0.5, "s wall", "longest lockstep wait for an MPC tick's /gait_state")
    use_ground_truth: bool = param(False, "", "DEBUG ONLY: publish the simulator's ground truth as the "
                                   "estimate (its source field then says ground_truth)")
    foot_switches: bool = foot_switches_param()  # join /foot_switches by tick, pass them on in the estimate

    def __post_init__(self) -> None:
        period_ticks(self.mpc_dt)
        if not self.gait_wait_timeout > 0:
            raise ValueError(f"gait_wait_timeout must be > 0 s, got {self.gait_wait_timeout}")


@dataclass(frozen=True)
class LowLevelNodeConfig:
    """lowlevel_node: the controller, plus its lockstep wait for the plan and its realtime watchdog."""

    lowlevel: LowLevelConfig = nested(LowLevelConfig)
    sync: str = sync_param()
    mpc_dt: float = mpc_dt_param()
    plan_wait_timeout: float = param(0.5, "s wall", "longest lockstep wait for the plan of an MPC tick")
    state_timeout: float = param(0.05, "s wall", "realtime: state silence that trips the safe mode")
    foot_switches: bool = foot_switches_param()  # read here only to refuse a late reach without them

    def __post_init__(self) -> None:
        period_ticks(self.mpc_dt)
        if not (self.plan_wait_timeout > 0 and self.state_timeout > 0):
            raise ValueError("plan_wait_timeout and state_timeout must be > 0 s")
        if self.lowlevel.late_extend_speed > 0 and not self.foot_switches:  # it would silently do nothing
            raise ValueError("late_extend_speed > 0 needs the feet's contact switches: set foot_switches: "
                             "true in config/shared.yaml (one plain-loop run: "
                             "--set shared.foot_switches=true)")


@dataclass(frozen=True)
class MpcNodeConfig:
    """mpc_node: the planner (gait, reference, placement, MPC) and the command conditioning, plus the
    lockstep wait for scripted (stamped) commands."""

    planner: PlannerConfig = nested(PlannerConfig)
    command: CommandConfig = nested(CommandConfig)
    sync: str = sync_param()  # realtime: plan the newest state of each period (a stream may drop k % 30 == 0)
    scripted_commands: bool = param(False, "", "lockstep: wait at each MPC tick for the /cmd_vel_stamped and "
                                    "/posture_cmd_stamped samples covering it (biped run sets it)")
    # below lowlevel_node's plan_wait_timeout, so the plan still comes first; 10x at tick 0 (discovery)
    scripted_wait_timeout: float = param(0.2, "s wall", "longest such wait; counted in /diagnostics")
    delay_compensation: bool = param(True, "", "realtime: plan at t + d from the estimate predicted over d, "
                                     "the measured delay until a plan takes effect (biped_mpc/delay.py)")
    max_delay_compensation: float = param(0.01, "s", "largest d compensated")

    def __post_init__(self) -> None:
        period_ticks(self.planner.mpc.dt)
        if not self.scripted_wait_timeout > 0:
            raise ValueError(f"scripted_wait_timeout must be > 0 s, got {self.scripted_wait_timeout}")
        if not 0.0 <= self.max_delay_compensation <= self.planner.mpc.dt:
            raise ValueError("max_delay_compensation must be in [0, mpc_dt] s, got "
                             f"{self.max_delay_compensation}")


# the controller nodes, in the order a controller_container (biped_mpc.container) creates and spins them
CONTROLLER_NODES = ("estimator_node", "mpc_node", "lowlevel_node")

NODE_CONFIGS: dict[str, type] = {"estimator_node": EstimatorNodeConfig, "lowlevel_node": LowLevelNodeConfig,
                                 "mpc_node": MpcNodeConfig}
