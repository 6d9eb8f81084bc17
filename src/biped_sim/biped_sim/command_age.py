"""How old the torque command the simulator applies is: the sim's measure of a graph keeping up.

At every step from tick k the simulator applies the last valid /joint_command; that command answered the
state of some tick j <= k (its `tick` field), so its age is k - j ticks (1 ms each). In lockstep every step
applies the command answering the state just published: age 0, unless a lockstep timeout stepped on with
an older one. In realtime the age is the graph's latency, state published -> command applied, in ticks.
Core module: no ROS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from biped_core.arrays import IntArray

MAX_TRACKED_AGE = 1000  # ticks: older ages are counted in the last bin (and `max` says how old)


@dataclass(frozen=True)
class CommandAgeSummary:
    """steps: how many steps applied a command; p50, p99, max: ticks; within_2: share of those steps whose
    command is at most 2 ticks old (issue 12's realtime criterion: at least 0.99)."""

    steps: int
    p50: int
    p99: int
    max: int
    within_2: float


class CommandAgeHistogram:
    """Counts of the applied command's age per step, in ticks (module docstring)."""

    def __init__(self) -> None:
        self.counts: IntArray = np.zeros(MAX_TRACKED_AGE + 1, dtype=np.intp)
        self.max_age = 0

    def add(self, age: int) -> None:
        """One step applied a command `age` ticks old (negative ages are clamped to 0)."""
        a = max(int(age), 0)
        self.counts[min(a, MAX_TRACKED_AGE)] += 1
        self.max_age = max(self.max_age, a)

    def percentile(self, q: float) -> int:
        """The smallest age (ticks) with at least q percent of the steps at or below it (0 with no step)."""
        n = int(self.counts.sum())
        if n == 0:
            return 0
        cum = np.cumsum(self.counts)
        return int(np.searchsorted(cum, q / 100.0 * n, side="left"))

    def summary(self) -> CommandAgeSummary:
        n = int(self.counts.sum())
        within = float(self.counts[:3].sum() / n) if n else 1.0
        return CommandAgeSummary(n, self.percentile(50), self.percentile(99),
                                 self.max_age if n else 0, round(within, 6))
