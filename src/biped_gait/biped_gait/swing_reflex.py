"""Stumble reflex of a blind swing: a foot held back by an obstacle (its toe against a riser) climbs it.

The controller knows nothing of the terrain, but a swing foot that meets a riser stops moving forward while
its curve (biped_gait.swing) runs on, so its lag behind the curve along the direction of travel grows far
beyond the tracking lag of a free swing. The reflex raises the curve by

    lift = min(gain * max(lag - lag_threshold, 0), lift_max)      (m; lag m, along p1 - p0 in x, y)

latched at its largest value over the rise of the swing (phases before the descent begins), so the foot keeps
climbing once blocked, and faded out over the descent, w(s) = 1 - b((s - s_d) / (1 - s_d)) with b the cubic
smoothstep and s_d the phase where the descent begins, so the touch-down target is unchanged.
Not in the paper (whose swing is open loop); the lift is the stumble reflex of blind legged robots (a swing
leg that hits an obstacle is lifted over it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from biped_core.arrays import FloatArray
from biped_core.config import param


@dataclass(frozen=True)
class SwingReflexConfig:
    """The stumble reflex (lowlevel_node)."""

    gain: float = param(1.0, "m/m", "extra swing height per m of the swing foot's lag beyond "
                        "reflex_lag_threshold along its direction of travel (0: no reflex)",
                        name="reflex_lift_gain")
    lag_threshold: float = param(0.04, "m", "lag behind the swing curve, along its direction of travel, "
                                 "that a free swing does not reach (a blocked foot)",
                                 name="reflex_lag_threshold")
    lift_max: float = param(0.06, "m", "largest extra swing height of the reflex", name="reflex_lift_max")

    def __post_init__(self) -> None:
        if min(self.gain, self.lag_threshold, self.lift_max) < 0:
            raise ValueError("reflex_lift_gain, reflex_lag_threshold and reflex_lift_max must be >= 0")


Point = FloatArray | Sequence[float]  # (3,) m, an array or Python floats


def travel_lag(p0: Point, p1: Point, desired: Point, actual: Point) -> float:
    """m, how far the foot `actual` (3,) trails the curve's point `desired` (3,) along the swing's horizontal
    direction p0 -> p1 ((3,) m, world, arrays or lists of floats; 0 when the swing does not move
    horizontally)."""
    dx, dy = float(p1[0]) - float(p0[0]), float(p1[1]) - float(p0[1])  # Python floats: numpy's operations
    n = math.hypot(dx, dy)
    if n < 1e-6:
        return 0.0
    return (float(desired[0]) - float(actual[0])) * dx / n + (float(desired[1]) - float(actual[1])) * dy / n


def reflex_lift(latched: float, lag: float, phase: float, descent_phase: float,
                cfg: SwingReflexConfig) -> tuple[float, float]:
    """(new latched lift m, lift to add to the curve's z now m) at swing `phase` in [0, 1] for the lag (m,
    `travel_lag`); `latched` is the value returned at the previous tick of this swing (0 at lift-off) and
    `descent_phase` the phase at which the curve starts to descend."""
    if cfg.gain <= 0:
        return 0.0, 0.0
    if phase < descent_phase:
        latched = max(latched, min(cfg.gain * max(lag - cfg.lag_threshold, 0.0), cfg.lift_max))
        return latched, latched
    s = min((phase - descent_phase) / max(1.0 - descent_phase, 1e-9), 1.0)
    return latched, latched * (1.0 - (3 * s**2 - 2 * s**3))

