"""How many ticks the realtime simulator steps now: its wall-clock pacing (sim_node, --sync realtime).

The sim's clock starts at wall time t0 (the first valid command) and should be at tick
    target = floor((now - t0) r / dt)       (r the real-time factor, dt = 1 ms)
at wall time `now`. A timer callback that finds the sim behind steps it up to `max_catch_up` ticks at once
("late" ticks: stepped in a burst, each with the newest command there is); a lag beyond that is given up
("slipped": t0 moves on by those ticks, so the sim is never again asked to make them up). With
max_catch_up 1 the sim never steps faster than its pace: on a machine too slow for the graph it runs slower
than real time, and the real-time factor it reports says how much (the graph degrades instead of stepping
a backlog with commands computed for older states). Core module: no ROS.
"""

from __future__ import annotations

from biped_core.ticks import PHYSICS_DT

MAX_CATCH_UP_LIMIT = 50  # the largest max_catch_up accepted (sim_node's max_catch_up_ticks)


class RealtimePacer:
    """Wall-clock pacing of the realtime sim (module docstring). rtf: sim s per wall s, (0, 1];
    max_catch_up: ticks, [1, MAX_CATCH_UP_LIMIT]. Counters: late_ticks (stepped in a burst beyond the first
    of a callback), slipped_ticks (given up)."""

    def __init__(self, rtf: float, max_catch_up: int) -> None:
        if not 0.0 < rtf <= 1.0:
            raise ValueError(f"real-time factor {rtf}: allowed (0, 1]")
        if not 1 <= max_catch_up <= MAX_CATCH_UP_LIMIT:
            raise ValueError(f"max_catch_up {max_catch_up}: allowed [1, {MAX_CATCH_UP_LIMIT}] ticks")
        self.rtf, self.max_catch_up = rtf, max_catch_up
        self.t0: float | None = None  # s wall (time.monotonic) at which the sim clock started
        self.late_ticks = 0
        self.slipped_ticks = 0

    @property
    def started(self) -> bool:
        return self.t0 is not None

    def start(self, now: float) -> None:
        """The sim clock starts at wall time `now` s (tick 0)."""
        self.t0 = now

    def due(self, now: float, tick: int) -> int:
        """Ticks to step now (>= 0), the sim being at `tick` at wall time `now` s; 0 before start()."""
        if self.t0 is None:
            return 0
        behind = int((now - self.t0) * self.rtf / PHYSICS_DT) - tick
        if behind > self.max_catch_up:
            slip = behind - self.max_catch_up
            self.slipped_ticks += slip
            self.t0 += slip * PHYSICS_DT / self.rtf
            behind = self.max_catch_up
        if behind > 1:
            self.late_ticks += behind - 1
        return max(behind, 0)
