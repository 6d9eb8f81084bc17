"""Terrain: a flat floor, or stairs made of consecutive boxes along +x.

Pure core: no rclpy. A terrain is described by a YAML mapping
(see ``src/biped_bringup/config/terrain_*.yaml``)::

    type: stairs            # 'flat' or 'stairs'
    stairs:
      start_x: 0.5          # m, x of the first step's front edge (world frame)
      width: 2.0            # m, extent in y, centred on y = 0 (default 2.0: y in [-1, 1])
      steps:                # consecutive boxes, each starting where the previous one ends
        - {length: 0.30, height: 0.040}   # m, m above the floor (z = 0)
        - ...

The floor plane continues at z = 0 after the last step. Each step is a box geom from z = 0 to z = height,
with the same contact parameters (friction, condim, solref, solimp, contype/conaffinity) as the floor.

The paper's terrain (Li & Nguyen, Sec. IV-C): 2.4 m of stairs, heights 0.020-0.075 m, at most 0.055 m between
consecutive stairs. ``random_stairs(seed)`` draws such a terrain; ``paper_stairs()`` is one fixed instance.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from biped_core.arrays import FloatArray

MAX_STEP_HEIGHT: float = 0.2  # m, validation bound on a step's height above the floor
MAX_STEP_LENGTH: float = 5.0  # m, validation bound on a step's length
# The paper's stairs (Sec. IV-C): heights and the largest rise between consecutive stairs.
PAPER_MIN_HEIGHT: float = 0.020  # m
PAPER_MAX_HEIGHT: float = 0.075  # m
PAPER_MAX_RISE: float = 0.055  # m, |h[i+1] - h[i]|, and also floor (0) -> first step (our choice)
PAPER_TOTAL_LENGTH: float = 2.4  # m
# Step lengths drawn by random_stairs: uniform in [0.20, 0.40] m (a stride of the paper's gait is ~0.1-0.3 m,
# so a foot lands on each step at least once); the last one is cut so that the lengths sum to total_length.
RANDOM_MIN_LENGTH: float = 0.20  # m
RANDOM_MAX_LENGTH: float = 0.40  # m


@dataclass(frozen=True)
class Step:
    """One box of the stairs.

    length: m along +x, in (0, MAX_STEP_LENGTH];
    height: m of its top above the floor, in [0, MAX_STEP_HEIGHT].
    """

    length: float
    height: float

    def __post_init__(self) -> None:
        _check_range("length", self.length, 0.0, MAX_STEP_LENGTH, low_open=True)
        _check_range("height", self.height, 0.0, MAX_STEP_HEIGHT)


@dataclass(frozen=True)
class TerrainConfig:
    """Flat floor (``steps`` empty) or stairs.

    start_x: m, world x of the first step's front edge; width: m, y extent centred on 0 (> 0);
    steps: the boxes, in +x order.
    """

    start_x: float = 0.5
    width: float = 2.0
    steps: tuple[Step, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        _check_range("stairs.start_x", self.start_x, -100.0, 100.0)
        _check_range("stairs.width", self.width, 0.0, 100.0, low_open=True)

    @property
    def is_flat(self) -> bool:
        return len(self.steps) == 0

    @property
    def end_x(self) -> float:
        """m, world x where the last step ends (the floor at 0 continues from here)."""
        return self.start_x + sum(s.length for s in self.steps)

    def boxes(self) -> list[tuple[FloatArray, FloatArray]]:
        """(centre (3,), half sizes (3,)) in m of each step's box, world frame."""
        out = []
        x = self.start_x
        for s in self.steps:
            centre = np.array([x + s.length / 2.0, 0.0, s.height / 2.0])
            half = np.array([s.length / 2.0, self.width / 2.0, s.height / 2.0])
            out.append((centre, half))
            x += s.length
        return out

    def height_at(self, x: float) -> float:
        """m, terrain height at world x (0 on the floor)."""
        edge = self.start_x
        for s in self.steps:
            if edge <= x < edge + s.length:
                return s.height
            edge += s.length
        return 0.0

    def to_dict(self) -> dict[str, Any]:
        if self.is_flat:
            return {"type": "flat"}
        return {
            "type": "stairs",
            "stairs": {
                "start_x": self.start_x,
                "width": self.width,
                "steps": [{"length": s.length, "height": s.height} for s in self.steps],
            },
        }


def _check_range(name: str, value: Any, low: float, high: float, low_open: bool = False) -> None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"terrain field {name!r}: expected a number, got {value!r}") from None
    bad = not np.isfinite(v) or v > high or (v <= low if low_open else v < low)
    if bad:
        lo = "(" if low_open else "["
        raise ValueError(
            f"terrain field {name!r} = {value!r} is out of the allowed range {lo}{low}, {high}] m"
        )


def _check_keys(where: str, d: Any, allowed: set[str]) -> None:
    if not isinstance(d, dict):
        raise ValueError(f"terrain field {where!r}: expected a mapping, got {type(d).__name__}")  # noqa: TRY004 (one error type for config)
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise ValueError(
            f"terrain field {where!r}: unknown key(s) {unknown}; allowed keys: {sorted(allowed)}"
        )


FLAT = TerrainConfig()


def terrain_from_dict(d: dict[str, Any] | None) -> TerrainConfig:
    """Validate a YAML mapping and build the terrain. ``None`` or ``{}`` or ``{type: flat}`` is flat.

    Raises ValueError naming the field and its allowed range (or the allowed keys).
    """
    if not d:
        return FLAT
    _check_keys("<top>", d, {"type", "stairs"})
    kind = d.get("type", "stairs" if "stairs" in d else "flat")
    if kind not in ("flat", "stairs"):
        raise ValueError(f"terrain field 'type' = {kind!r}: allowed values are 'flat', 'stairs'")
    if kind == "flat":
        if "stairs" in d:
            raise ValueError("terrain field 'stairs' is not allowed with type 'flat'")
        return FLAT
    st = d.get("stairs")
    if st is None:
        raise ValueError("terrain field 'stairs' is required with type 'stairs'")
    _check_keys("stairs", st, {"start_x", "width", "steps"})
    raw_steps = st.get("steps")
    if not isinstance(raw_steps, list) or not raw_steps:
        raise ValueError("terrain field 'stairs.steps': expected a non-empty list of {length, height}")
    steps = []
    for i, s in enumerate(raw_steps):
        where = f"stairs.steps[{i}]"
        _check_keys(where, s, {"length", "height"})
        for k in ("length", "height"):
            if k not in s:
                raise ValueError(f"terrain field '{where}.{k}' is required")
        _check_range(f"{where}.length", s["length"], 0.0, MAX_STEP_LENGTH, low_open=True)
        _check_range(f"{where}.height", s["height"], 0.0, MAX_STEP_HEIGHT)
        steps.append(Step(length=float(s["length"]), height=float(s["height"])))
    start_x = st.get("start_x", TerrainConfig.start_x)
    width = st.get("width", TerrainConfig.width)
    _check_range("stairs.start_x", start_x, -100.0, 100.0)
    _check_range("stairs.width", width, 0.0, 100.0, low_open=True)
    return TerrainConfig(start_x=float(start_x), width=float(width), steps=tuple(steps))


def load_terrain(path: str) -> TerrainConfig:
    """Read a terrain YAML file ('' means flat)."""
    if not path:
        return FLAT
    import yaml

    with open(path) as f:
        try:
            return terrain_from_dict(yaml.safe_load(f))
        except ValueError as e:
            raise ValueError(f"{path}: {e}") from None


def random_stairs(
    seed: int,
    total_length: float = PAPER_TOTAL_LENGTH,
    start_x: float = 0.5,
    width: float = 2.0,
    min_height: float = PAPER_MIN_HEIGHT,
    max_height: float = PAPER_MAX_HEIGHT,
    max_rise: float = PAPER_MAX_RISE,
    min_length: float = RANDOM_MIN_LENGTH,
    max_length: float = RANDOM_MAX_LENGTH,
) -> TerrainConfig:
    """Random stairs within the paper's bounds, reproducible from ``seed``.

    Heights h_i in [min_height, max_height] m with |h_i - h_{i-1}| <= max_rise, and h_0 - 0 <= max_rise
    (the first step rises from the floor at most max_rise, like any other; with the paper's bounds
    every height 0.020-0.055 m qualifies for the first step). Lengths uniform in [min_length, max_length] m;
    the lengths sum to ``total_length``: each draw leaves at least min_length for the rest, and the last step
    takes what is left (within [min_length, max_length] whenever max_length >= 2 min_length, as by default).
    """
    if not (0.0 <= min_height <= max_height <= MAX_STEP_HEIGHT):
        raise ValueError(f"random_stairs: need 0 <= min_height <= max_height <= {MAX_STEP_HEIGHT} m")
    if max_rise < 0 or min_height > max_rise:
        raise ValueError("random_stairs: the first step needs min_height <= max_rise")
    if not (0.0 < min_length <= max_length) or total_length < min_length:
        raise ValueError("random_stairs: need 0 < min_length <= max_length and total_length >= min_length")
    rng = np.random.default_rng(seed)
    lengths: list[float] = []
    rest = total_length
    while True:
        hi = min(max_length, rest - min_length)  # leave at least min_length for the steps after this one
        if rest <= max_length or hi < min_length:
            lengths.append(rest)
            break
        ln = float(rng.uniform(min_length, hi))
        lengths.append(ln)
        rest -= ln
    heights: list[float] = []
    prev = 0.0
    for _ in lengths:
        lo = max(min_height, prev - max_rise)
        hi = min(max_height, prev + max_rise)
        h = float(rng.uniform(lo, hi))
        heights.append(h)
        prev = h
    steps = tuple(Step(length=ln, height=h) for ln, h in zip(lengths, heights, strict=True))
    return TerrainConfig(start_x=start_x, width=width, steps=steps)


def paper_stairs(start_x: float = 0.5, width: float = 2.0) -> TerrainConfig:
    """A fixed instance of the paper's terrain: 2.4 m of 8 stairs, 0.30 m each, heights 0.020-0.075 m
    with at most 0.055 m between consecutive stairs (and 0.040 m from the floor to the first)."""
    heights = (0.040, 0.075, 0.020, 0.060, 0.030, 0.070, 0.045, 0.025)  # m
    return TerrainConfig(
        start_x=start_x, width=width, steps=tuple(Step(length=0.30, height=h) for h in heights)
    )


def add_terrain_to_spec(spec: Any, terrain: TerrainConfig, floor_geom: str = "floor") -> None:
    """Add one box geom per step (named ``terrain_step_<i>``) to ``spec.worldbody`` (a ``mujoco.MjSpec``),
    copying the floor geom's contact parameters."""
    import mujoco

    floor = spec.geom(floor_geom)
    if floor is None:
        raise ValueError(f"scene has no geom named {floor_geom!r} to copy contact parameters from")
    for i, (centre, half) in enumerate(terrain.boxes()):
        if half[2] <= 0.0:
            continue  # a zero-height step is the floor itself
        spec.worldbody.add_geom(
            name=f"terrain_step_{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=centre,
            size=half,
            friction=floor.friction,
            condim=floor.condim,
            solref=floor.solref,
            solimp=floor.solimp,
            solmix=floor.solmix,
            priority=floor.priority,
            margin=floor.margin,
            gap=floor.gap,
            contype=floor.contype,
            conaffinity=floor.conaffinity,
            rgba=[0.55, 0.5, 0.45, 1.0] if i % 2 == 0 else [0.45, 0.42, 0.38, 1.0],
        )
