"""Early touch-down of a blind swing: a descending foot stopped above its curve has met the ground.

The controller knows nothing of the terrain: its swing curve (biped_gait.swing) descends onto the height of
the last stance, so on a higher stair the foot meets the stair's top before the curve ends and is held there
while the curve runs on below it. From the leg's kinematics alone the planner sees such a foot as

    s >= min_phase,  z - z_d >= height,  dz/dt >= -max_speed,  dz_d/dt <= -max_speed      (z m, dz/dt m/s)

(z, dz/dt the foot point's height and vertical speed, z_d, dz_d/dt the curve's, s the swing phase): a foot
above its descending curve that no longer descends. The planner then ends that swing at once and plans the
foot in stance (an event-based touch-down; the paper's schedule is purely timed), until the schedule's own
stance takes over.
"""

from __future__ import annotations

from dataclasses import dataclass

from biped_core.config import param


@dataclass(frozen=True)
class EarlyTouchdownConfig:
    """The early touch-down switch (mpc_node)."""

    height: float = param(0.0, "m", "a descending swing foot this far above its curve that has stopped "
                          "descending has touched down: the MPC plans it in stance from then on (0: off)",
                          name="early_touchdown_height")
    max_speed: float = param(0.1, "m/s", "the foot's descent speed below which it has stopped (and the "
                             "curve's above which it still descends)", name="early_touchdown_speed")
    min_phase: float = param(0.5, "", "earliest swing phase at which a touch-down counts (the rise and the "
                             "apex are not a touch-down)", name="early_touchdown_phase")

    def __post_init__(self) -> None:
        if self.height < 0 or self.max_speed < 0 or not 0.0 <= self.min_phase <= 1.0:
            raise ValueError("early_touchdown_height and early_touchdown_speed must be >= 0, "
                             "early_touchdown_phase in [0, 1]")

    @property
    def enabled(self) -> bool:
        return self.height > 0


def touched_early(phase: float, z: float, vz: float, z_d: float, vz_d: float,
                  cfg: EarlyTouchdownConfig) -> bool:
    """Whether a swing foot at `phase` in [0, 1], height z (m) and vertical speed vz (m/s, world), on a curve
    at z_d, vz_d, has touched down early (False when the switch is off)."""
    return (cfg.enabled and phase >= cfg.min_phase and z - z_d >= cfg.height and vz >= -cfg.max_speed
            and vz_d <= -cfg.max_speed)
