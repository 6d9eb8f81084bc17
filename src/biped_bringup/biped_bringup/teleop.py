"""Keyboard teleoperation core (`biped teleop`): key presses -> the velocity and gait commands to publish.

Pure core: no rclpy, no terminal, no clock. The shell (teleop_node.py) reads keys from the terminal and
publishes what :meth:`Teleop.press` returns on /cmd_vel (geometry_msgs/Twist: linear.x = vx, linear.y = vy
m/s, angular.z = wz rad/s) and /gait_cmd (std_msgs/String), like teleop_twist_keyboard.

Keys (one step per press; every command clamped to the limits mpc_node enforces, CommandConfig's max_vx,
max_vy, max_wz from the params files)::

    w / s   vx + / - step  (forward / back)       a / d   vy + / - step  (left / right)
    q / e   wz + / - step  (turn left / right)    space or k   stop (vx = vy = wz = 0)
    1 2 3 4 gait stand | walk | hop | run          Ctrl-C   quit

mpc_node ramps a command with its acceleration limit and drops it to zero after cmd_timeout s of sim time
without /cmd_vel, so the shell repeats the current command (`TeleopConfig.repeat_period`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from biped_core.config import param
from biped_gait.gait import GAITS
from biped_mpc.command import CommandConfig

QUIT = "\x03"  # Ctrl-C (the terminal is in raw mode: no SIGINT)
STOP_KEYS: tuple[str, ...] = (" ", "k")
AXIS_KEYS: dict[str, tuple[int, int]] = {  # key -> (axis 0 vx | 1 vy | 2 wz, sign)
    "w": (0, 1), "s": (0, -1), "a": (1, 1), "d": (1, -1), "q": (2, 1), "e": (2, -1),
}
GAIT_KEYS: dict[str, str] = {str(i + 1): g for i, g in enumerate(GAITS)}  # '1' -> 'stand', ...
AXES: tuple[str, ...] = ("vx", "vy", "wz")
UNITS: tuple[str, ...] = ("m/s", "m/s", "rad/s")


@dataclass(frozen=True)
class TeleopConfig:
    """Step sizes of one key press and the repeat period of the shell."""

    step_vx: float = param(0.1, "m/s", "vx change of one w/s press")
    step_vy: float = param(0.05, "m/s", "vy change of one a/d press")
    step_wz: float = param(0.1, "rad/s", "wz change of one q/e press")
    repeat_period: float = param(0.1, "s wall", "publish the current /cmd_vel this often (mpc_node's "
                                 "cmd_timeout drops a silent command)")

    def __post_init__(self) -> None:
        vals = (self.step_vx, self.step_vy, self.step_wz, self.repeat_period)
        if not all(math.isfinite(v) and v > 0.0 for v in vals):
            raise ValueError(f"teleop steps and repeat_period must be finite and > 0, got {vals}")


@dataclass(frozen=True)
class Action:
    """What one key press asks the shell to do: publish `twist` (vx m/s, vy m/s, wz rad/s) when not None,
    publish `gait` on /gait_cmd when not None, quit when `quit`; `note`: one line for the user."""

    twist: tuple[float, float, float] | None = None
    gait: str | None = None
    quit: bool = False
    note: str = ""


@dataclass
class Teleop:
    """The command state: (vx, vy, wz) within ±limits, changed by key presses."""

    limits: CommandConfig = field(default_factory=CommandConfig)
    config: TeleopConfig = field(default_factory=TeleopConfig)
    command: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    @property
    def bounds(self) -> tuple[float, float, float]:
        """(max_vx m/s, max_vy m/s, max_wz rad/s): what mpc_node clamps /cmd_vel to."""
        return (self.limits.max_vx, self.limits.max_vy, self.limits.max_wz)

    @property
    def steps(self) -> tuple[float, float, float]:
        return (self.config.step_vx, self.config.step_vy, self.config.step_wz)

    def twist(self) -> tuple[float, float, float]:
        return (self.command[0], self.command[1], self.command[2])

    def press(self, key: str) -> Action:
        """Apply one key (a single character as read from a raw terminal; letters case-insensitive)."""
        if key == QUIT:
            return Action(quit=True, note="quit")
        k = key.lower()
        if k in STOP_KEYS:
            self.command = [0.0, 0.0, 0.0]
            return Action(twist=self.twist(), note="stop")
        if k in GAIT_KEYS:
            return Action(gait=GAIT_KEYS[k], note=f"gait {GAIT_KEYS[k]}")
        if k in AXIS_KEYS:
            axis, sign = AXIS_KEYS[k]
            lim = self.bounds[axis]
            # round to the step's grid so repeated presses give 0.3, not 0.30000000000000004
            v = round(self.command[axis] + sign * self.steps[axis], 9)
            clamped = min(max(v, -lim), lim)
            self.command[axis] = clamped
            note = self.status() + (f"  ({AXES[axis]} at its limit {lim:g})" if clamped != v else "")
            return Action(twist=self.twist(), note=note)
        return Action(note=f"key {key!r} does nothing (see the keys above)")

    def status(self) -> str:
        """'vx +0.30 m/s  vy +0.00 m/s  wz -0.10 rad/s'."""
        return "  ".join(f"{a} {v:+.2f} {u}" for a, v, u in zip(AXES, self.command, UNITS, strict=True))


def help_text(t: Teleop) -> str:
    """The key table with the step sizes and the limits mpc_node enforces (shown when teleop starts)."""
    (mx, my, mz), (sx, sy, sz) = t.bounds, t.steps
    gaits = "  ".join(f"{k} {g}" for k, g in GAIT_KEYS.items())
    return "\n".join([
        "biped teleop: keys drive /cmd_vel (geometry_msgs/Twist) and /gait_cmd (std_msgs/String)",
        f"  w/s  vx +/- {sx:g} m/s     (mpc_node limit +-{mx:g} m/s)",
        f"  a/d  vy +/- {sy:g} m/s    (mpc_node limit +-{my:g} m/s)",
        f"  q/e  wz +/- {sz:g} rad/s   (mpc_node limit +-{mz:g} rad/s)",
        "  space or k  stop",
        f"  gaits: {gaits}",
        "  Ctrl-C  quit",
    ])
