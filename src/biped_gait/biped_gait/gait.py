"""Timing-based gait scheduler (Li & Nguyen, Section III-D: "the gait sequence is purely based on timing").

Each gait is a cycle of length T (s) in which every leg has one stance interval, given as an offset and a
duration in fractions of the cycle. Time is always passed in (sim seconds); nothing here reads a clock.

Gaits (cycle 0.30 s as in the paper):
- stand: both legs in stance all the time;
- walk:  left stance [0, 0.5), right stance [0.5, 1.0): alternating single support;
- hop:   both legs in stance [0, 0.75), flight in the last quarter (Section IV-D);
- run:   left stance [0, 0.35), right stance [0.5, 0.85): single stance separated by flight phases.

A gait change requested at time t takes effect at the next cycle boundary of the running gait, so a leg is
never cut in the middle of a swing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from biped_core.arrays import BoolArray, FloatArray

LEG_COUNT = 2


@dataclass(frozen=True)
class GaitPattern:
    """One periodic contact pattern."""

    name: str
    cycle_time: float  # s
    stance_offset: tuple[float, float]  # fraction of the cycle at which each leg's stance begins
    stance_fraction: tuple[float, float]  # fraction of the cycle each leg is in stance (1.0 = always)

    def __post_init__(self) -> None:
        if self.cycle_time <= 0:
            raise ValueError(f"cycle_time must be > 0 s, got {self.cycle_time}")
        for f in self.stance_fraction:
            if not 0.0 < f <= 1.0:
                raise ValueError(f"stance_fraction must be in (0, 1], got {self.stance_fraction}")
        for o in self.stance_offset:
            if not 0.0 <= o < 1.0:
                raise ValueError(f"stance_offset must be in [0, 1), got {self.stance_offset}")

    @property
    def stance_time(self) -> FloatArray:
        """(2,) s, stance duration of each leg."""
        return np.array(self.stance_fraction) * self.cycle_time

    def in_stance(self, phase: float, leg: int) -> bool:
        """Whether `leg` is scheduled in stance at cycle phase in [0, 1)."""
        if self.stance_fraction[leg] >= 1.0:
            return True
        rel = (phase - self.stance_offset[leg]) % 1.0
        return rel < self.stance_fraction[leg] - 1e-9


def make_pattern(name: str, cycle_time: float = 0.30) -> GaitPattern:
    """The named gait pattern; raises ValueError naming the allowed gaits."""
    table = {
        "stand": ((0.0, 0.0), (1.0, 1.0)),
        "walk": ((0.0, 0.5), (0.5, 0.5)),
        "hop": ((0.0, 0.0), (0.75, 0.75)),
        "run": ((0.0, 0.5), (0.35, 0.35)),
    }
    if name not in table:
        raise ValueError(f"gait: {name!r} is not one of {'|'.join(table)}")
    offset, fraction = table[name]
    return GaitPattern(name, cycle_time, offset, fraction)


GAITS = ("stand", "walk", "hop", "run")


@dataclass
class SwingInfo:
    """Timing of a leg's current (or next) swing."""

    in_swing: bool
    start: float  # s, sim time the swing began (or begins)
    duration: float  # s
    phase: float  # [0, 1] progress of the current swing (0 if in stance)


@dataclass
class GaitScheduler:
    """Contact schedule over time, with gait changes applied at cycle boundaries."""

    pattern: GaitPattern
    start_time: float = 0.0  # s, phase 0 of the running pattern
    _pending: tuple[GaitPattern, float] | None = field(default=None, repr=False)

    def request(self, name: str, t: float) -> None:
        """Ask for gait `name`; it starts at the first cycle boundary at or after t (s)."""
        new = make_pattern(name, self.pattern.cycle_time)
        if new == self.pattern and self._pending is None:
            return
        cycles = math.ceil((t - self.start_time) / self.pattern.cycle_time - 1e-9)
        self._pending = (new, self.start_time + max(cycles, 0) * self.pattern.cycle_time)

    @property
    def pending_gait(self) -> str | None:
        """Name of the gait requested to start at the next cycle boundary, if any."""
        return self._pending[0].name if self._pending is not None else None

    def _advance(self, t: float) -> None:
        if self._pending is not None and t >= self._pending[1] - 1e-9:
            self.pattern, self.start_time = self._pending
            self._pending = None

    def _pattern_at(self, t: float) -> tuple[GaitPattern, float]:
        if self._pending is not None and t >= self._pending[1] - 1e-9:
            return self._pending
        return self.pattern, self.start_time

    def phase(self, t: float) -> float:
        """Phase in [0, 1) of the gait cycle at time t."""
        self._advance(t)
        return ((t - self.start_time) / self.pattern.cycle_time) % 1.0

    def contact(self, t: float) -> BoolArray:
        """(2,) bool, scheduled stance of [left, right] at time t (s). Does not change state."""
        pattern, start = self._pattern_at(t)
        ph = ((t - start) / pattern.cycle_time + 1e-9) % 1.0
        return np.array([pattern.in_stance(ph, leg) for leg in range(LEG_COUNT)])

    def horizon_contacts(self, t: float, dt: float, steps: int) -> BoolArray:
        """(steps, 2) bool contact table of the MPC horizon, sampled at t + i dt (i = 0 .. steps-1)."""
        return np.array([self.contact(t + i * dt) for i in range(steps)])

    def stance_fractions(self, t: float, dt: float, steps: int) -> FloatArray:
        """(steps, 2) share in [0, 1] of each MPC step [t + i dt, t + (i + 1) dt) (s) that each leg spends in
        its scheduled stance, for legs in stance at the step's start (0 for the others: a touch-down within a
        step is planned from the next step on, as in `horizon_contacts`). A lift-off within a step gives its
        stance share, (lift-off - t_i) / dt; a leg always in stance 1. Does not change state."""
        out = np.zeros((steps, LEG_COUNT))
        for i in range(steps):
            ti = t + i * dt
            pattern, start = self._pattern_at(ti)
            ph = ((ti - start) / pattern.cycle_time + 1e-9) % 1.0
            for leg in range(LEG_COUNT):
                if not pattern.in_stance(ph, leg):
                    continue
                if pattern.stance_fraction[leg] >= 1.0:
                    out[i, leg] = 1.0
                    continue
                rel = (ph - pattern.stance_offset[leg]) % 1.0
                left = (pattern.stance_fraction[leg] - rel) * pattern.cycle_time + 1e-9  # s of stance left
                out[i, leg] = min(max(left / dt, 0.0), 1.0)
        return out

    def swing_info(self, t: float, leg: int) -> SwingInfo:
        """Timing of the swing of `leg` containing t, or of the next swing if the leg is in stance."""
        self._advance(t)
        pattern, start = self.pattern, self.start_time
        swing_duration = (1.0 - pattern.stance_fraction[leg]) * pattern.cycle_time
        if swing_duration <= 1e-12:
            return SwingInfo(False, math.inf, 0.0, 0.0)
        cycle = pattern.cycle_time
        swing_offset = (pattern.stance_offset[leg] + pattern.stance_fraction[leg]) % 1.0
        k = math.floor((t - start) / cycle - swing_offset + 1e-9)
        swing_start = start + (k + swing_offset) * cycle
        if t < swing_start + swing_duration - 1e-9:
            phase = (t - swing_start) / swing_duration
            return SwingInfo(True, swing_start, swing_duration, min(max(phase, 0.0), 1.0))
        return SwingInfo(False, swing_start + cycle, swing_duration, 0.0)

    def time_to_touchdown(self, t: float, leg: int) -> float:
        """s until the leg's next touch-down (0 if in stance)."""
        info = self.swing_info(t, leg)
        return info.start + info.duration - t if info.in_swing else 0.0
