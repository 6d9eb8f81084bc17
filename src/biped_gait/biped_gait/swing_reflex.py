"""Stumble reflex of a blind swing: a foot held back by an obstacle (its toe against a riser) climbs it.

The controller knows nothing of the terrain, but a swing foot that meets a riser stops moving forward while
its curve (biped_gait.swing) runs on, so its lag behind the curve along the direction of travel grows far
beyond the tracking lag of a free swing. The reflex raises the curve by

    lift = min(gain * max(lag - lag_threshold, 0), lift_max)      (m; lag m, along p1 - p0 in x, y)

latched at its largest value over the rise of the swing (phases before the descent begins), so the foot keeps
climbing once blocked, and faded out over the descent, w(s) = 1 - b((s - s_d) / (1 - s_d)) with b the cubic
smoothstep and s_d the phase where the descent begins, so the touch-down target is unchanged.
Early touch-down (`touched_down`): a foot that meets a stair higher than its blind target while descending
stops above its curve. Once its height above the curve exceeds `touch_threshold` while it no longer descends
(vertical speed above -`touch_speed`), the low level holds it where it touched, pressed down by
`touch_preload` m of the swing PD's stiffness, instead of dragging it on toward a target inside the stair.
Not in the paper (whose swing is open loop); the lift is the stumble reflex of blind legged robots (a swing
leg that hits an obstacle is lifted over it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from biped_core.arrays import FloatArray
from biped_core.config import param


@dataclass(frozen=True)
class SwingReflexConfig:
    """The stumble reflex (lowlevel_node)."""

    gain: float = param(0.0, "m/m", "extra swing height per m of the swing foot's lag beyond "
                        "reflex_lag_threshold along its direction of travel (0: no reflex)",
                        name="reflex_lift_gain")
    lag_threshold: float = param(0.06, "m", "lag behind the swing curve, along its direction of travel, "
                                 "that a free swing does not reach (a blocked foot)",
                                 name="reflex_lag_threshold")
    lift_max: float = param(0.06, "m", "largest extra swing height of the reflex", name="reflex_lift_max")
    touch_threshold: float = param(0.0, "m", "a descending swing foot this far above its curve that no "
                                   "longer descends has touched down early: hold it there (0: never)",
                                   name="touchdown_hold_threshold")
    touch_speed: float = param(0.1, "m/s", "the foot no longer descends: vertical speed above minus this",
                               name="touchdown_hold_speed")
    touch_preload: float = param(0.01, "m", "a held foot's set point below where it touched (times the "
                                 "swing PD's stiffness: the force pressing it down)",
                                 name="touchdown_hold_preload")

    def __post_init__(self) -> None:
        if min(self.gain, self.lag_threshold, self.lift_max, self.touch_threshold, self.touch_speed,
               self.touch_preload) < 0:
            raise ValueError("reflex_* and touchdown_hold_* parameters must be >= 0")


def travel_lag(p0: FloatArray, p1: FloatArray, desired: FloatArray, actual: FloatArray) -> float:
    """m, how far the foot `actual` (3,) trails the curve's point `desired` (3,) along the swing's horizontal
    direction p0 -> p1 ((3,) m, world; 0 when the swing does not move horizontally)."""
    d = p1[:2] - p0[:2]
    n = float(np.hypot(d[0], d[1]))
    if n < 1e-6:
        return 0.0
    return float((desired[0] - actual[0]) * d[0] / n + (desired[1] - actual[1]) * d[1] / n)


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


def touched_down(phase: float, descent_phase: float, height_above: float, vertical_speed: float,
                 cfg: SwingReflexConfig) -> bool:
    """Whether a swing foot at `phase` (descending from `descent_phase` on) has touched down early: it is
    `height_above` m above its curve (foot z minus desired z) by more than touch_threshold and its vertical
    speed (m/s) is above -touch_speed. Always False with touch_threshold 0."""
    return bool(cfg.touch_threshold > 0 and phase >= descent_phase and height_above > cfg.touch_threshold
                and vertical_speed > -cfg.touch_speed)
