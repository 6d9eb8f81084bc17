"""Scenario files: what a run does (duration, gait, model, terrain, command profile, posture, pushes, seed).

Pure core: no rclpy, no message packages, no wall clock.

Schema (a contract: files written exactly like this work; keys may be added)::

    name: stairs_1p6              # free text
    duration: 6.0                 # s of simulated time (> 0)
    gait: walk                    # stand | walk | hop | run
    model: 3                      # simplified dynamics model: 1 | 2 | 3
    estimator: kf                 # optional: kf (default) | ground_truth (state source of the MPC)
    description: ...              # optional free text
    terrain:                      # flat when omitted
      stairs:
        start_x: 1.0              # m, world frame; the robot starts at x = 0 facing +x
        steps:                    # consecutive boxes along +x; height above the floor
          - {length: 0.30, height: 0.020}
      # or instead of stairs:  random_stairs: {seed: 3, start_x: 1.0}   (the paper's 2.4 m distribution)
    commands:                     # the /cmd_vel profile, piecewise linear in t; a missing key is 0
      - {t: 0.0, vx: 0.0}
      - {t: 1.0, vx: 1.6, vy: 0.0, wz: 0.0}
    posture:                      # optional desired roll/pitch (deg), piecewise constant from t
      - {t: 0.5, pitch_deg: 10.0, roll_deg: 0.0}
    pushes:                       # optional external force on the body, world frame
      - {t: 3.0, force: [0.0, 30.0, 0.0], duration: 0.1}
    seed: 0

Profiles: ``command_at(t)`` interpolates linearly between the points (sorted by t; two points may share a
t to make a step), holds the first point's value before it and the last point's value after it; no
``commands`` means (0, 0, 0). ``posture_at(t)`` is the last posture point with ``t_i <= t``, and (0, 0)
before the first one.

Every error is a :class:`ScenarioError` naming the field, e.g.
``ScenarioError: gait: 'walkk' is not one of stand|walk|hop|run``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

from biped_gait.gait import GAITS
from biped_mpc.command import CommandConfig
from biped_mpc.dynamics import MODELS

ESTIMATORS: tuple[str, ...] = ("kf", "ground_truth")
TOP_KEYS: tuple[str, ...] = (
    "name", "description", "duration", "gait", "model", "estimator", "terrain", "commands", "posture",
    "pushes", "seed",
)
COMMAND_KEYS: tuple[str, ...] = ("t", "vx", "vy", "wz")
POSTURE_KEYS: tuple[str, ...] = ("t", "roll_deg", "pitch_deg")
POSTURE_LIMIT_DEG: float = math.degrees(CommandConfig().max_posture)  # deg: what mpc_node accepts
PUSH_KEYS: tuple[str, ...] = ("t", "force", "duration")
TERRAIN_KEYS: tuple[str, ...] = ("stairs", "random_stairs", "type")
RANDOM_STAIRS_KEYS: tuple[str, ...] = ("seed", "start_x", "width", "total_length")
MAX_DURATION: float = 3600.0  # s, sanity bound
MAX_PUSH_FORCE: float = 1000.0  # N, sanity bound per component


class ScenarioError(ValueError):
    """A scenario file or mapping is invalid; the message starts with the offending field."""


def _err(where: str, what: str) -> ScenarioError:
    return ScenarioError(f"{where}: {what}")


def _number(where: str, v: Any, low: float | None = None, high: float | None = None,
            low_open: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _err(where, f"{v!r} is not a number")
    x = float(v)
    if not math.isfinite(x):
        raise _err(where, f"{v!r} is not finite")
    if low is not None and (x <= low if low_open else x < low):
        raise _err(where, f"{v!r} must be {'>' if low_open else '>='} {low}")
    if high is not None and x > high:
        raise _err(where, f"{v!r} must be <= {high}")
    return x


def _mapping(where: str, v: Any, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> Mapping:
    if not isinstance(v, Mapping):
        raise _err(where, f"expected a mapping, got {type(v).__name__}")
    for k in v:
        if k not in allowed:
            raise _err(f"{where}.{k}" if where else str(k), f"unknown key; allowed keys: {'|'.join(allowed)}")
    for k in required:
        if k not in v:
            raise _err(f"{where}.{k}" if where else str(k), "is required")
    return v


def _list(where: str, v: Any) -> list:
    if v is None:
        return []
    if not isinstance(v, list):
        raise _err(where, f"expected a list, got {type(v).__name__}")
    return v


@dataclass(frozen=True)
class CommandPoint:
    """One knot of the /cmd_vel profile. t: s; vx, vy: m/s in the body yaw frame; wz: rad/s."""

    t: float
    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.t) and self.t >= 0.0):
            raise _err("commands.t", f"{self.t!r} must be a finite time >= 0 s")


@dataclass(frozen=True)
class PosturePoint:
    """Desired trunk roll/pitch from time t on. t: s; roll_deg, pitch_deg: deg."""

    t: float
    roll_deg: float = 0.0
    pitch_deg: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.t) and self.t >= 0.0):
            raise _err("posture.t", f"{self.t!r} must be a finite time >= 0 s")
        for k in ("roll_deg", "pitch_deg"):
            if abs(getattr(self, k)) > POSTURE_LIMIT_DEG:  # mpc_node's max_posture
                raise _err(f"posture.{k}",
                           f"{getattr(self, k)!r} must be within +-{POSTURE_LIMIT_DEG:.2f} deg")


@dataclass(frozen=True)
class Push:
    """External force on the trunk. t: s (start); force: N, world frame (3,); duration: s (> 0)."""

    t: float
    force: tuple[float, float, float]
    duration: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.t) and self.t >= 0.0):
            raise _err("pushes.t", f"{self.t!r} must be a finite time >= 0 s")
        if len(self.force) != 3:
            raise _err("pushes.force", f"{self.force!r} must be a list of 3 numbers [fx, fy, fz] (N)")
        if not (math.isfinite(self.duration) and self.duration > 0.0):
            raise _err("pushes.duration", f"{self.duration!r} must be > 0 s")

    def as_dict(self) -> dict[str, Any]:
        return {"t": self.t, "force": list(self.force), "duration": self.duration}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Times in s of simulated time; see the module docstring for the profiles.

    terrain: the resolved terrain mapping passed to the simulator ({} = flat; ``random_stairs`` is expanded
    into concrete ``stairs`` at load, so the simulator only ever sees boxes).
    """

    name: str
    duration: float
    gait: str
    model: int
    commands: tuple[CommandPoint, ...] = ()
    posture: tuple[PosturePoint, ...] = ()
    pushes: tuple[Push, ...] = ()
    terrain: Mapping[str, Any] = field(default_factory=dict)
    seed: int = 0
    estimator: str = "kf"
    description: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration) and 0.0 < self.duration <= MAX_DURATION):
            raise _err("duration", f"{self.duration!r} must be in (0, {MAX_DURATION}] s")
        if self.gait not in GAITS:
            raise _err("gait", f"{self.gait!r} is not one of {'|'.join(GAITS)}")
        if isinstance(self.model, bool) or self.model not in MODELS:
            raise _err("model", f"{self.model!r} is not one of {'|'.join(map(str, MODELS))}")
        if self.estimator not in ESTIMATORS:
            raise _err("estimator", f"{self.estimator!r} is not one of {'|'.join(ESTIMATORS)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise _err("seed", f"{self.seed!r} must be an integer >= 0")
        ts = [c.t for c in self.commands]
        if ts != sorted(ts):
            raise _err("commands", f"times {ts} must be non-decreasing")
        ts = [p.t for p in self.posture]
        if ts != sorted(ts):
            raise _err("posture", f"times {ts} must be non-decreasing")

    # -- profiles -------------------------------------------------------------------------------------
    def command_at(self, t: float) -> tuple[float, float, float]:
        """Commanded (vx m/s, vy m/s, wz rad/s) at sim time t: piecewise linear between the points."""
        pts = self.commands
        if not pts:
            return (0.0, 0.0, 0.0)
        if t <= pts[0].t:
            p = pts[0]
            return (p.vx, p.vy, p.wz)
        for a, b in itertools.pairwise(pts):
            if t < b.t:
                s = (t - a.t) / (b.t - a.t)  # b.t > a.t here: t >= a.t and t < b.t
                return (a.vx + s * (b.vx - a.vx), a.vy + s * (b.vy - a.vy), a.wz + s * (b.wz - a.wz))
        p = pts[-1]
        return (p.vx, p.vy, p.wz)

    def posture_at(self, t: float) -> tuple[float, float]:
        """Desired (roll rad, pitch rad) at sim time t: the last posture point with t_i <= t, else 0."""
        roll = pitch = 0.0
        for p in self.posture:
            if p.t <= t:
                roll, pitch = math.radians(p.roll_deg), math.radians(p.pitch_deg)
            else:
                break
        return (roll, pitch)

    def push_force_at(self, t: float) -> tuple[float, float, float]:
        """Total push force (N, world) active at t (a push acts on [t_i, t_i + duration))."""
        f = [0.0, 0.0, 0.0]
        for p in self.pushes:
            if p.t <= t < p.t + p.duration:
                f = [a + b for a, b in zip(f, p.force, strict=True)]
        return (f[0], f[1], f[2])

    @property
    def is_flat(self) -> bool:
        return not self.terrain or "stairs" not in self.terrain

    def to_dict(self) -> dict[str, Any]:
        """A mapping that :func:`scenario_from_dict` accepts and that gives back an equal Scenario."""
        return {
            "name": self.name,
            "description": self.description,
            "duration": self.duration,
            "gait": self.gait,
            "model": self.model,
            "estimator": self.estimator,
            "terrain": dict(self.terrain),
            "commands": [{"t": c.t, "vx": c.vx, "vy": c.vy, "wz": c.wz} for c in self.commands],
            "posture": [{"t": p.t, "roll_deg": p.roll_deg, "pitch_deg": p.pitch_deg} for p in self.posture],
            "pushes": [p.as_dict() for p in self.pushes],
            "seed": self.seed,
        }


def _terrain(raw: Any) -> dict[str, Any]:
    """Validate and resolve the terrain mapping (``{}`` = flat).

    Uses ``biped_sim.terrain`` (the simulator's own validation) when importable, else basic checks.
    """
    if raw is None or raw == {}:
        return {}
    m = _mapping("terrain", raw, TERRAIN_KEYS)
    if "stairs" in m and "random_stairs" in m:
        raise _err("terrain", "give either stairs or random_stairs, not both")
    if m.get("type", None) not in (None, "flat", "stairs"):
        raise _err("terrain.type", f"{m['type']!r} is not one of flat|stairs")
    sim_terrain: ModuleType | None
    try:
        from biped_sim import (
            terrain as sim_terrain,  # the simulator's own checks, when installed
        )
    except ImportError:
        sim_terrain = None
    if "random_stairs" in m:
        rs = _mapping("terrain.random_stairs", m["random_stairs"] or {}, RANDOM_STAIRS_KEYS, ("seed",))
        seed = rs["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise _err("terrain.random_stairs.seed", f"{seed!r} must be an integer >= 0")
        start_x = _number("terrain.random_stairs.start_x", rs.get("start_x", 1.0))
        width = _number("terrain.random_stairs.width", rs.get("width", 2.0), 0.0, low_open=True)
        total = _number("terrain.random_stairs.total_length", rs.get("total_length", 2.4), 0.0,
                        low_open=True)
        if sim_terrain is None:
            raise _err("terrain.random_stairs", "needs biped_sim.terrain (not importable)")
        tc = sim_terrain.random_stairs(seed, total_length=total, start_x=start_x, width=width)
        return tc.to_dict()
    if "stairs" not in m:
        return {}
    st = _mapping("terrain.stairs", m["stairs"], ("start_x", "width", "steps"), ("steps",))
    _number("terrain.stairs.start_x", st.get("start_x", 0.0))
    if "width" in st:
        _number("terrain.stairs.width", st["width"], 0.0, low_open=True)
    steps = _list("terrain.stairs.steps", st["steps"])
    if not steps:
        raise _err("terrain.stairs.steps", "must be a non-empty list of {length, height}")
    for i, s in enumerate(steps):
        w = f"terrain.stairs.steps[{i}]"
        s = _mapping(w, s, ("length", "height"), ("length", "height"))
        _number(f"{w}.length", s["length"], 0.0, 5.0, low_open=True)
        _number(f"{w}.height", s["height"], 0.0, 0.2)
    out = {"type": "stairs", "stairs": dict(st)}
    if sim_terrain is not None:
        try:
            out = sim_terrain.terrain_from_dict(out).to_dict()
        except ValueError as e:
            raise _err("terrain", str(e)) from None
    return out


def scenario_from_dict(d: Any, default_name: str = "scenario") -> Scenario:
    """Validate a mapping (a parsed YAML file) and build the :class:`Scenario`.

    Raises ScenarioError naming the bad field and the allowed values.
    """
    m = _mapping("", d, TOP_KEYS, ("duration", "gait", "model"))
    name = m.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise _err("name", f"{name!r} must be a non-empty string")
    gait = m["gait"]
    if gait not in GAITS:
        raise _err("gait", f"{gait!r} is not one of {'|'.join(GAITS)}")
    model = m["model"]
    if isinstance(model, bool) or model not in MODELS:
        raise _err("model", f"{model!r} is not one of {'|'.join(map(str, MODELS))}")
    estimator = m.get("estimator", "kf")
    if estimator not in ESTIMATORS:
        raise _err("estimator", f"{estimator!r} is not one of {'|'.join(ESTIMATORS)}")
    duration = _number("duration", m["duration"], 0.0, MAX_DURATION, low_open=True)

    commands = []
    for i, c in enumerate(_list("commands", m.get("commands"))):
        w = f"commands[{i}]"
        c = _mapping(w, c, COMMAND_KEYS, ("t",))
        commands.append(CommandPoint(
            t=_number(f"{w}.t", c["t"], 0.0),
            **{k: _number(f"{w}.{k}", c.get(k, 0.0), -10.0, 10.0) for k in ("vx", "vy", "wz")},
        ))
    ts = [c.t for c in commands]
    if ts != sorted(ts):
        raise _err("commands", f"times {ts} must be non-decreasing")

    posture = []
    for i, p in enumerate(_list("posture", m.get("posture"))):
        w = f"posture[{i}]"
        p = _mapping(w, p, POSTURE_KEYS, ("t",))
        posture.append(PosturePoint(
            t=_number(f"{w}.t", p["t"], 0.0),
            **{k: _number(f"{w}.{k}", p.get(k, 0.0), -POSTURE_LIMIT_DEG, POSTURE_LIMIT_DEG)
               for k in ("roll_deg", "pitch_deg")},
        ))
    ts = [p.t for p in posture]
    if ts != sorted(ts):
        raise _err("posture", f"times {ts} must be non-decreasing")

    pushes = []
    for i, p in enumerate(_list("pushes", m.get("pushes"))):
        w = f"pushes[{i}]"
        p = _mapping(w, p, PUSH_KEYS, PUSH_KEYS)
        f = p["force"]
        if not isinstance(f, list) or len(f) != 3:
            raise _err(f"{w}.force", f"{f!r} must be a list of 3 numbers [fx, fy, fz] (N)")
        force = tuple(_number(f"{w}.force[{j}]", x, -MAX_PUSH_FORCE, MAX_PUSH_FORCE) for j, x in enumerate(f))
        pushes.append(Push(t=_number(f"{w}.t", p["t"], 0.0), force=force,  # type: ignore[arg-type]
                           duration=_number(f"{w}.duration", p["duration"], 0.0, 10.0, low_open=True)))

    seed = m.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _err("seed", f"{seed!r} must be an integer >= 0")
    description = m.get("description", "")
    if not isinstance(description, str):
        raise _err("description", f"{description!r} must be a string")
    return Scenario(
        name=name, duration=duration, gait=gait, model=int(model), commands=tuple(commands),
        posture=tuple(posture), pushes=tuple(pushes), terrain=_terrain(m.get("terrain")), seed=seed,
        estimator=estimator, description=description,
    )


RANDOM_STAIRS_END_X = 3.4  # m: a random-stairs walk has crossed when its trunk ends beyond the last stair


def random_stairs_walk(seed: int, vx: float) -> Scenario:
    """Blind walking over random stairs within the paper's bounds (terrain seed `seed`, from x = 1.0 m),
    ramped to `vx` m/s over 0.5-2.0 s and held long enough to end well past the last stair: the run of
    the random-stairs pass rates
    (scenarios/sweeps/random_stairs_1p6.yaml for `biped sweep`). It has crossed when it did not fall and
    x > RANDOM_STAIRS_END_X."""
    return scenario_from_dict({
        "name": f"random_stairs_{seed}", "duration": round(2.0 + 4.0 / vx, 1), "gait": "walk", "model": 3,
        "terrain": {"random_stairs": {"seed": seed, "start_x": 1.0}},
        "commands": [{"t": 0.0, "vx": 0.0}, {"t": 0.5, "vx": 0.0}, {"t": 2.0, "vx": vx}], "seed": seed})


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file. Errors are ScenarioError prefixed with the file name."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ScenarioError(f"{path}: cannot read: {e.strerror}") from None
    try:
        d = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ScenarioError(f"{path}: not valid YAML: {e}") from None
    try:
        return scenario_from_dict(d, default_name=path.stem)
    except ScenarioError as e:
        raise ScenarioError(f"{path}: {e}") from None
