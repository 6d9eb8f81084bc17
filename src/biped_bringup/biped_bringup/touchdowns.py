"""How each foot lands on stairs, from the simulator's ground truth (evaluation only, like metrics.py).

A plain-loop observer (`run_scenario_loop(..., observer=TouchdownLog(terrain))`): 15 ms after each scheduled
touch-down of a foot over the stairs it records one `Touchdown`:
- where the sole rests: `flat` (toe and heel over the same stair), `straddle-up` (toe over a higher stair
  than the heel: the foot came down across a riser going up), `straddle-down` (toe over a lower one);
- when it touched: `early` (more than EARLY_S before the schedule: it met a stair higher than the blind
  target, or stubbed the riser on the way), `late` (more than LATE_S after: the stair is lower), else on time;
- `tilted`: the sole pitched more than TILT_DEG from level (the foot rests on an edge, or rolled).
It also records each `Scuff`: a swing foot touching the terrain in the middle of its swing (phase
SCUFF_PHASE, after it lifted): a toe stubbed on a riser, or a trunk pitched so far that the swing cannot
clear.
The controller is blind: these labels use the terrain, which only the simulator knows.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

EARLY_S = 0.020  # s before the scheduled touch-down
LATE_S = 0.008  # s after it
TILT_DEG = 8.0  # deg of sole pitch
TOUCH_N = 5.0  # N of normal contact force: the foot touches
LIFTED_N = 1.0  # N: below this in swing the foot has left the ground
SAMPLE_AFTER_S = 0.015  # s after the scheduled touch-down: when the landing is classified
SCUFF_PHASE = (0.1, 0.85)  # swing phases between which a contact is a scuff
LEGS = ("left", "right")


class Terrain(Protocol):
    """What the log reads of the terrain (biped_sim.terrain.TerrainConfig): the stairs' x extent (m) and
    the ground height (m) at a world x (m)."""

    @property
    def start_x(self) -> float: ...

    @property
    def end_x(self) -> float: ...

    def height_at(self, x: float) -> float: ...


@dataclass(frozen=True)
class Touchdown:
    t: float  # s, when it was classified
    leg: str
    kind: str  # e.g. "straddle-up+early+tilted"


@dataclass(frozen=True)
class Scuff:
    t: float  # s, when the swing foot touched
    leg: str
    phase: float  # swing phase then


def classify(toe_ground: float, heel_ground: float, contact_lag: float | None, pitch_deg: float) -> str:
    """Label of one landing. toe_ground/heel_ground: m, stair height under the toe and the heel; contact_lag:
    s from the scheduled touch-down to the first contact (None: no contact yet); pitch_deg: sole pitch."""
    if abs(toe_ground - heel_ground) <= 1e-6:
        kind = "flat"
    else:
        kind = "straddle-up" if toe_ground > heel_ground else "straddle-down"
    if contact_lag is None or contact_lag > LATE_S:
        kind += "+late"
    elif contact_lag < -EARLY_S:
        kind += "+early"
    if abs(pitch_deg) > TILT_DEG:
        kind += "+tilted"
    return kind


@dataclass
class TouchdownLog:
    """Observer of run_scenario_loop: records every landing over the stairs (from start_x - 0.2 m to the
    end + 0.2 m)."""

    terrain: Terrain  # biped_sim.terrain.TerrainConfig
    dt: float = 0.001  # s, physics tick
    touchdowns: list[Touchdown] = field(default_factory=list)
    scuffs: list[Scuff] = field(default_factory=list)
    _scuffing: np.ndarray = field(default_factory=lambda: np.zeros(2, bool))
    _was_swing: np.ndarray = field(default_factory=lambda: np.zeros(2, bool))
    _lifted: np.ndarray = field(default_factory=lambda: np.zeros(2, bool))
    _scheduled: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    _contact: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))

    def __call__(self, tick: int, sim, ctl) -> None:
        plan = ctl.plan
        if plan is None:
            return
        t = tick * self.dt
        swing = plan.in_swing(t)
        fz = sim.foot_contact_forces()[:, 2]
        for i, leg in enumerate(LEGS):
            if swing[i] and not self._was_swing[i]:  # a new swing: its scheduled end
                self._scheduled[i] = plan.swing_start[i] + plan.swing_duration[i]
                self._lifted[i], self._contact[i] = False, np.nan
            if swing[i] and fz[i] < LIFTED_N:
                self._lifted[i] = True
            if self._lifted[i] and np.isnan(self._contact[i]) and fz[i] > TOUCH_N:
                self._contact[i] = t
            phase = float(plan.swing_phase(t)[i])
            mid_swing = SCUFF_PHASE[0] < phase < SCUFF_PHASE[1]
            scuff = bool(swing[i] and self._lifted[i] and mid_swing and fz[i] > TOUCH_N)
            if scuff and not self._scuffing[i]:
                self.scuffs.append(Scuff(t, leg, phase))
            self._scuffing[i] = scuff
            due = self._scheduled[i] + SAMPLE_AFTER_S
            if not np.isnan(due) and abs(t - due) < self.dt / 2:
                self._record(t, i, leg, sim)
        self._was_swing = swing.copy()

    def _record(self, t: float, i: int, leg: str, sim) -> None:
        toe, heel = sim.site_pos(f"{leg}_toe"), sim.site_pos(f"{leg}_heel")
        if not self.terrain.start_x - 0.2 < toe[0] < self.terrain.end_x + 0.2:
            return
        lag = None if np.isnan(self._contact[i]) else float(self._contact[i] - self._scheduled[i])
        pitch = float(np.degrees(np.arctan2(toe[2] - heel[2], np.hypot(*(toe[:2] - heel[:2])))))
        kind = classify(self.terrain.height_at(float(toe[0])), self.terrain.height_at(float(heel[0])), lag,
                        pitch)
        self.touchdowns.append(Touchdown(t, leg, kind))

    def before(self, t: float, window: float = 0.6) -> list[Touchdown]:
        """The landings in the `window` s before time t (e.g. a fall)."""
        return [td for td in self.touchdowns if 0.0 <= t - td.t < window]

    def scuffs_before(self, t: float, window: float = 0.1) -> list[Scuff]:
        """The scuffs in the `window` s before time t."""
        return [sc for sc in self.scuffs if 0.0 <= t - sc.t < window]
