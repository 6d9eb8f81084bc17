"""Scenario files: what a run does (duration, gait, model, terrain, command profile, posture, pushes, seed).

Pure core: no rclpy, no message packages, no wall clock. The schema is a set of pydantic dataclasses
(:class:`Scenario` and the types of its fields); :func:`scenario_json_schema` gives it as JSON Schema
(``biped validate --schema``).

Schema (a contract: files written exactly like this work; keys may be added)::

    name: stairs_1p6              # free text (default: the file name without .yaml)
    duration: 6.0                 # s of simulated time, in (0, 3600]
    gait: walk                    # stand | walk | hop | run
    model: 3                      # simplified dynamics model: 1 | 2 | 3
    estimator: kf                 # optional: kf (default) | ground_truth (state source of the MPC)
    description: ...              # optional free text
    terrain:                      # flat when omitted
      stairs:
        start_x: 1.0              # m, world frame (default 0.5); the robot starts at x = 0 facing +x
        width: 2.0                # m, optional, y extent centred on y = 0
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

Numbers are YAML numbers (an integer is taken as a float where a float is asked for; a bool or a string
is refused), integers are integers, every number is finite.

Profiles: ``command_at(t)`` interpolates linearly between the points (sorted by t; two points may share a
t to make a step), holds the first point's value before it and the last point's value after it; no
``commands`` means (0, 0, 0). ``posture_at(t)`` is the last posture point with ``t_i <= t``, and (0, 0)
before the first one.

Every error is a :class:`ScenarioError` naming the field, one line per bad field, e.g.
``ScenarioError: gait: 'walkk' is not one of stand|walk|hop|run``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any

from biped_gait.gait import GAITS
from biped_mpc.command import CommandConfig
from biped_mpc.dynamics import MODELS
from pydantic import (
    AfterValidator,
    BeforeValidator,
    ConfigDict,
    Field,
    GetCoreSchemaHandler,
    GetJsonSchemaHandler,
    PlainValidator,
    Strict,
    TypeAdapter,
    ValidationError,
    model_validator,
)
from pydantic.dataclasses import dataclass
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import CoreSchema, ErrorDetails, PydanticCustomError, core_schema

from biped_sim import terrain as sim_terrain

ESTIMATORS: tuple[str, ...] = ("kf", "ground_truth")
TERRAIN_TYPES: tuple[str, ...] = ("flat", "stairs")
POSTURE_LIMIT_DEG: float = math.degrees(CommandConfig().max_posture)  # deg: what mpc_node accepts
MAX_DURATION: float = 3600.0  # s, sanity bound
MAX_SPEED: float = 10.0  # m/s or rad/s, sanity bound on a command knot
MAX_PUSH_FORCE: float = 1000.0  # N, sanity bound per component
MAX_PUSH_DURATION: float = 10.0  # s
MAX_START_X: float = 100.0  # m, |start_x| and width of the stairs (biped_sim.terrain's bounds)


class ScenarioError(ValueError):
    """A scenario file or mapping is invalid; each line of the message starts with the offending field."""


# -- field types ------------------------------------------------------------------------------------------
Number = Annotated[float, Strict(), Field(allow_inf_nan=False)]  # a finite YAML int or float, not a bool
Time = Annotated[Number, Field(ge=0.0)]  # s
Speed = Annotated[Number, Field(ge=-MAX_SPEED, le=MAX_SPEED)]  # m/s or rad/s
Angle = Annotated[Number, Field(ge=-POSTURE_LIMIT_DEG, le=POSTURE_LIMIT_DEG)]  # deg
ForceN = Annotated[Number, Field(ge=-MAX_PUSH_FORCE, le=MAX_PUSH_FORCE)]  # N
Length = Annotated[Number, Field(gt=0.0, le=MAX_START_X)]  # m
Seed = Annotated[int, Strict(), Field(ge=0)]


@dataclasses.dataclass(frozen=True)
class OneOf:
    """``Annotated`` metadata: the value must equal one of `values` and have its type (no bool for an int,
    no 3.0 for 3). JSON schema: ``enum``."""

    values: tuple[Any, ...]

    def check(self, v: Any) -> Any:
        if not any(type(v) is type(x) and v == x for x in self.values):
            raise PydanticCustomError("not_one_of", "{value} is not one of {allowed}", {
                "value": repr(v), "allowed": "|".join(str(x) for x in self.values if x is not None)})
        return v

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler) -> CoreSchema:
        return core_schema.no_info_plain_validator_function(self.check)

    def __get_pydantic_json_schema__(self, schema: CoreSchema,
                                     handler: GetJsonSchemaHandler) -> JsonSchemaValue:
        return {"enum": list(self.values)}


def _none_is_empty(v: Any) -> Any:
    """A key written with no value (``commands:``) means an empty list."""
    return () if v is None else v


def _list_or_null(item: type) -> BeforeValidator:
    """``Annotated`` metadata of a list field that may be written empty (null): () then."""
    return BeforeValidator(_none_is_empty, json_schema_input_type=list[item] | None)  # type: ignore[valid-type]


def _times_non_decreasing(points: tuple[Any, ...]) -> tuple[Any, ...]:
    ts = [p.t for p in points]
    if ts != sorted(ts):
        raise PydanticCustomError("unsorted", "times {ts} must be non-decreasing", {"ts": str(ts)})
    return points


def _three_numbers(v: Any) -> Any:
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise PydanticCustomError("force", "{value} must be a list of 3 numbers [fx, fy, fz] (N)",
                                  {"value": repr(v)})
    return v


_CONFIG = ConfigDict(extra="forbid", frozen=True)


@dataclass(config=_CONFIG)
class _Schema:
    """Base of the schema's records: an unknown key is refused with the allowed ones listed."""

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any) -> Any:
        if isinstance(data, Mapping):
            allowed = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
            for k in data:
                if k not in allowed:
                    raise PydanticCustomError("unknown_key", "unknown key; allowed keys: {allowed}",
                                              {"key": str(k), "allowed": "|".join(allowed)})
        return data


# -- records ----------------------------------------------------------------------------------------------
@dataclass(config=_CONFIG)
class CommandPoint(_Schema):
    """One knot of the /cmd_vel profile. t: s; vx, vy: m/s in the body yaw frame; wz: rad/s."""

    t: Time
    vx: Speed = 0.0
    vy: Speed = 0.0
    wz: Speed = 0.0


@dataclass(config=_CONFIG)
class PosturePoint(_Schema):
    """Desired trunk roll/pitch from time t on. t: s; roll_deg, pitch_deg: deg, within mpc_node's
    max_posture."""

    t: Time
    roll_deg: Angle = 0.0
    pitch_deg: Angle = 0.0


@dataclass(config=_CONFIG)
class Push(_Schema):
    """External force on the trunk. t: s (start); force: N, world frame (3,); duration: s (> 0)."""

    t: Time
    force: Annotated[tuple[ForceN, ForceN, ForceN], BeforeValidator(_three_numbers)]
    duration: Annotated[Number, Field(gt=0.0, le=MAX_PUSH_DURATION)]

    def as_dict(self) -> dict[str, Any]:
        return {"t": self.t, "force": list(self.force), "duration": self.duration}


@dataclass(config=_CONFIG)
class StairStep(_Schema):
    """One box of the stairs. length: m along +x; height: m of its top above the floor."""

    length: Annotated[Number, Field(gt=0.0, le=sim_terrain.MAX_STEP_LENGTH)]
    height: Annotated[Number, Field(ge=0.0, le=sim_terrain.MAX_STEP_HEIGHT)]


@dataclass(config=_CONFIG)
class Stairs(_Schema):
    """Consecutive boxes along +x from start_x (m, world); width: m, y extent centred on y = 0."""

    steps: Annotated[tuple[StairStep, ...], Field(min_length=1)]
    start_x: Annotated[Number, Field(ge=-MAX_START_X, le=MAX_START_X)] = sim_terrain.TerrainConfig.start_x
    width: Length = sim_terrain.TerrainConfig.width


@dataclass(config=_CONFIG)
class RandomStairs(_Schema):
    """Stairs drawn by ``biped_sim.terrain.random_stairs`` within the paper's bounds (Sec. IV-C).

    seed: of the draw; start_x: m, world; width: m; total_length: m of stairs."""

    seed: Seed
    start_x: Annotated[Number, Field(ge=-MAX_START_X, le=MAX_START_X)] = 1.0
    width: Length = sim_terrain.TerrainConfig.width
    total_length: Length = sim_terrain.PAPER_TOTAL_LENGTH


@dataclass(config=_CONFIG)
class TerrainSpec(_Schema):
    """The terrain as a file writes it: flat (nothing given), ``stairs`` or ``random_stairs``."""

    stairs: Stairs | None = None
    random_stairs: Annotated[RandomStairs | None, BeforeValidator(lambda v: {} if v is None else v)] = None
    type: Annotated[str | None, OneOf((*TERRAIN_TYPES, None))] = None

    @model_validator(mode="after")
    def _consistent(self) -> TerrainSpec:
        if self.stairs is not None and self.random_stairs is not None:
            raise PydanticCustomError("terrain", "give either stairs or random_stairs, not both")
        if self.type == "flat" and (self.stairs is not None or self.random_stairs is not None):
            raise PydanticCustomError("terrain", "type flat with stairs given")
        return self

    def resolve(self) -> dict[str, Any]:
        """The concrete terrain mapping the simulator reads ({} = flat, else ``{type: stairs, stairs}``);
        ``random_stairs`` drawn here, so the simulator only ever sees boxes."""
        if self.random_stairs is not None:
            rs = self.random_stairs
            tc = sim_terrain.random_stairs(rs.seed, total_length=rs.total_length, start_x=rs.start_x,
                                           width=rs.width)
        elif self.stairs is not None:
            st = self.stairs
            tc = sim_terrain.TerrainConfig(start_x=st.start_x, width=st.width, steps=tuple(
                sim_terrain.Step(length=s.length, height=s.height) for s in st.steps))
        else:
            return {}
        return tc.to_dict()


_TERRAIN: TypeAdapter[TerrainSpec] = TypeAdapter(TerrainSpec)


def _resolve_terrain(v: Any) -> dict[str, Any]:
    if v is None or v == {}:
        return {}
    spec = _TERRAIN.validate_python(v)  # errors carry the loc below `terrain`
    try:
        return spec.resolve()
    except ValueError as e:  # random_stairs' own bounds (e.g. total_length < one step)
        raise PydanticCustomError("terrain", "{reason}", {"reason": str(e)}) from None


@dataclass(config=_CONFIG)
class Scenario(_Schema):
    """A validated scenario. Times in s of simulated time; see the module docstring for the profiles.

    terrain: the resolved terrain mapping passed to the simulator ({} = flat; ``random_stairs`` is expanded
    into concrete ``stairs`` at load, so the simulator only ever sees boxes). ``dataclasses.replace``
    validates again.
    """

    name: Annotated[str, Strict(), Field(min_length=1)]
    duration: Annotated[Number, Field(gt=0.0, le=MAX_DURATION)]
    gait: Annotated[str, OneOf(GAITS)]
    model: Annotated[int, OneOf(MODELS)]
    commands: Annotated[tuple[CommandPoint, ...], AfterValidator(_times_non_decreasing),
                        _list_or_null(CommandPoint)] = ()
    posture: Annotated[tuple[PosturePoint, ...], AfterValidator(_times_non_decreasing),
                       _list_or_null(PosturePoint)] = ()
    pushes: Annotated[tuple[Push, ...], _list_or_null(Push)] = ()
    terrain: Annotated[dict[str, Any],
                       PlainValidator(_resolve_terrain, json_schema_input_type=TerrainSpec | None)] = (
        Field(default_factory=dict))
    seed: Seed = 0
    estimator: Annotated[str, OneOf(ESTIMATORS)] = "kf"
    description: Annotated[str, Strict()] = ""

    # -- profiles -------------------------------------------------------------------------------------
    def command_at(self, t: float) -> tuple[float, float, float]:
        """Commanded (vx m/s, vy m/s, wz rad/s) at sim time t: piecewise linear between the points."""
        pts: tuple[CommandPoint, ...] = self.commands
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


_SCENARIO: TypeAdapter[Scenario] = TypeAdapter(Scenario)

# error type -> message after "field: " ({input} is the offending value's repr, the rest pydantic's ctx)
_MESSAGES: dict[str, str] = {
    "missing": "is required",
    "float_type": "{input} is not a number",
    "int_type": "{input} is not an integer",
    "string_type": "{input} is not a string",
    "string_too_short": "{input} must be a non-empty string",
    "finite_number": "{input} is not finite",
    "greater_than": "{input} must be > {gt}",
    "greater_than_equal": "{input} must be >= {ge}",
    "less_than": "{input} must be < {lt}",
    "less_than_equal": "{input} must be <= {le}",
    "too_short": "must be a non-empty list",
    "tuple_type": "expected a list, got {type}",
    "list_type": "expected a list, got {type}",
    "dataclass_type": "expected a mapping, got {type}",
    "dict_type": "expected a mapping, got {type}",
}


def _where(loc: tuple[int | str, ...]) -> str:
    """('commands', 1, 'vx') -> 'commands[1].vx'; () -> 'scenario'; a key that is no identifier: ['a b']."""
    out = ""
    for part in loc:
        if isinstance(part, int) or not part.isidentifier():
            out += f"[{part!r}]"
        else:
            out += f".{part}" if out else part
    return out or "scenario"


def error_lines(e: ValidationError) -> list[str]:
    """One 'field: what is wrong' line per error pydantic found, in the schema's field order."""
    lines = []
    for err in e.errors():
        loc = tuple(err["loc"])
        ctx = dict(err.get("ctx") or {})
        if err["type"] == "unknown_key":
            loc = (*loc, ctx["key"])
        lines.append(f"{_where(loc)}: {_message(err, ctx)}")
    return lines


def _message(err: ErrorDetails, ctx: dict[str, Any]) -> str:
    template = _MESSAGES.get(err["type"])
    if template is None:  # our own PydanticCustomError messages, or a pydantic message we do not rephrase
        return err["msg"]
    kind = "null" if err["input"] is None else type(err["input"]).__name__
    # bounds as 20.0535, not 20.05352282957881
    bounds = {k: f"{v:.6g}" if isinstance(v, float) else v for k, v in ctx.items()}
    return template.format(input=repr(err["input"]), type=kind, **bounds)


def scenario_from_dict(d: Any, default_name: str = "scenario") -> Scenario:
    """Validate a mapping (a parsed YAML file) and build the :class:`Scenario`.

    Raises ScenarioError naming each bad field and what it allows, one line per field.
    """
    if isinstance(d, Mapping) and "name" not in d:
        d = {"name": default_name, **d}
    try:
        return _SCENARIO.validate_python(d)
    except ValidationError as e:
        raise ScenarioError("\n".join(error_lines(e))) from None


def scenario_json_schema() -> dict[str, Any]:
    """The scenario file's JSON Schema (draft 2020-12), as pydantic generates it from :class:`Scenario`."""
    schema: dict[str, Any] = _SCENARIO.json_schema()
    schema["required"] = [k for k in schema.get("required", []) if k != "name"]  # the file name by default
    return schema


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
    """Read and validate a scenario YAML file. Errors are ScenarioError, each line prefixed with the file."""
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
        raise ScenarioError("\n".join(f"{path}: {line}" for line in str(e).splitlines())) from None


__all__ = [
    "ESTIMATORS", "POSTURE_LIMIT_DEG", "RANDOM_STAIRS_END_X", "CommandPoint", "PosturePoint", "Push",
    "RandomStairs", "Scenario", "ScenarioError", "StairStep", "Stairs", "TerrainSpec", "error_lines",
    "load_scenario", "random_stairs_walk", "scenario_from_dict", "scenario_json_schema",
]
