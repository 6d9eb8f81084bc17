"""Velocity-command conditioning for /cmd_vel: limits, acceleration limit, refusal of non-finite input and a
silence timeout. Time is passed in (sim seconds)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from biped_core.arrays import FloatArray
from biped_core.config import param


@dataclass(frozen=True)
class CommandConfig:
    """mpc_node's conditioning of /cmd_vel and /posture_cmd."""

    # the fastest gait's speed: running reaches 2.5 m/s; walking falls past ~2.0 (README Results)
    max_vx: float = param(2.5, "m/s", "/cmd_vel forward speed clamp")
    max_vy: float = param(0.5, "m/s", "/cmd_vel lateral speed clamp")
    max_wz: float = param(1.5, "rad/s", "/cmd_vel yaw rate clamp")
    max_accel: tuple[float, float, float] = param((1.5, 1.0, 3.0), "m/s^2, m/s^2, rad/s^2",
                                                  "acceleration limit of the command, vx vy wz")
    timeout: float = param(1.0, "s", "sim time without /cmd_vel after which the command ramps to zero",
                           name="cmd_timeout")
    max_posture: float = param(0.35, "rad", "largest |roll| and |pitch| a posture command may ask for")

    def __post_init__(self) -> None:
        if min(self.max_vx, self.max_vy, self.max_wz, self.timeout, *self.max_accel) <= 0:
            raise ValueError("command limits, accelerations and timeout must all be > 0")
        if not 0.0 < self.max_posture <= 0.5:
            raise ValueError(f"max_posture must be in (0, 0.5] rad, got {self.max_posture}")


class CommandFilter:
    """Turns raw (vx, vy, wz) messages into the command the planner follows."""

    def __init__(self, cfg: CommandConfig) -> None:
        self.cfg = cfg
        self.target = np.zeros(3)
        self.current = np.zeros(3)
        self.last_msg_time: float | None = None
        self.refused = 0
        self._last_t: float | None = None

    def receive(self, t: float, vx: float, vy: float, wz: float) -> bool:
        """Take a new command at time t; returns False (and keeps the last good one) if non-finite."""
        raw = np.array([vx, vy, wz], dtype=float)
        if not np.all(np.isfinite(raw)):
            self.refused += 1
            return False
        lim = np.array([self.cfg.max_vx, self.cfg.max_vy, self.cfg.max_wz])
        self.target = np.clip(raw, -lim, lim)
        self.last_msg_time = t
        return True

    def update(self, t: float) -> FloatArray:
        """(3,) command at time t after the timeout and acceleration limit."""
        dt = 0.0 if self._last_t is None else max(t - self._last_t, 0.0)
        self._last_t = t
        target = self.target
        if self.last_msg_time is not None and t - self.last_msg_time > self.cfg.timeout:
            target = np.zeros(3)
        step = np.array(self.cfg.max_accel) * dt
        self.current = self.current + np.clip(target - self.current, -step, step)
        return self.current.copy()

    def set_immediately(self, cmd: FloatArray) -> None:
        """Bypass the ramp (plain-loop scripted runs that already follow a smooth profile)."""
        self.current = np.asarray(cmd, float).copy()
        self.target = self.current.copy()


class StampedCommands:
    """Commands stamped with the sim time from which each applies (/cmd_vel_stamped, /posture_cmd_stamped),
    for scripted runs that must not depend on when a message arrives: the MPC applies, at its tick t, every
    sample stamped <= t in stamp order, and in lockstep waits until a sample stamped >= t has arrived
    (`covers`).
    Samples are tuples of floats; a non-finite stamp or value, or a stamp more than `max_lead` s ahead of the
    time `now` it arrives at, is refused (counted), never stored: a far-future stamp would otherwise make
    `covers` true for every tick until then (turning the lockstep wait off) and lets the buffer grow without
    bound. `biped run` publishes at most 2 s ahead (runner.CMD_START_MS)."""

    def __init__(self, max_lead: float = 10.0) -> None:
        if not max_lead > 0:
            raise ValueError(f"max_lead must be > 0 s, got {max_lead}")
        self.max_lead = max_lead  # s
        self._samples: list[tuple[float, tuple[float, ...]]] = []
        self.latest_stamp = -math.inf  # s, newest stamp received
        self.refused = 0

    def add(self, stamp: float, values: tuple[float, ...], now: float = 0.0) -> bool:
        """Store the sample stamped `stamp` (s) received at sim time `now` (s); False if refused."""
        finite = math.isfinite(stamp) and all(math.isfinite(v) for v in values)
        if not finite or stamp > now + self.max_lead:
            self.refused += 1
            return False
        self._samples.append((stamp, tuple(values)))
        if stamp < self.latest_stamp:  # out of order (reliable DDS keeps order; be safe anyway)
            self._samples.sort(key=lambda s: s[0])
        self.latest_stamp = max(self.latest_stamp, stamp)
        return True

    def covers(self, t: float) -> bool:
        """A sample stamped at or after t (s) has arrived, so every sample <= t is here."""
        return self.latest_stamp >= t - 1e-9

    def pop_due(self, t: float) -> list[tuple[float, tuple[float, ...]]]:
        """The samples stamped <= t (s), oldest first, removed from the buffer."""
        n = 0
        while n < len(self._samples) and self._samples[n][0] <= t + 1e-9:
            n += 1
        due, self._samples = self._samples[:n], self._samples[n:]
        return due
