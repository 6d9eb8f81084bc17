"""Config dataclasses whose fields are node parameters: each default, unit and description written once.

A config field is declared with `param(default, unit, description)`; a nested config (e.g. the swing curve
inside the planner's config) with `nested(Cls)`. From those declarations:
- `param_specs(Cls)` lists every parameter (flattened: nested configs contribute their own parameters, under
  their own names), which the node shells declare as ROS parameters (biped_ros.params.declare_config) and
  docs/PARAMETERS.md lists (`biped params`);
- `config_from_params(Cls, values)` builds the config from a `ros__parameters` dict (a params file, a
  node's declared values, `--set` overrides): missing names take the default, unknown names are an error
  (ConfigError naming them), lists become tuples, ints become floats where the field is a float.

So the plain loop, the benchmarks and the nodes read the same parameters the same way. A field without
`param` metadata is not a parameter (e.g. physical constants read from the MJCF, solver internals); it keeps
its dataclass default. A parameter shared by several configs (the swing curve, the MPC period) is one nested
config or one field factory, so its default exists once; the values a deployment changes are in the params
files (config/shared.yaml for what several nodes read, config/<node>.yaml for one node).

ROS-free: no rclpy, no messages (tests/test_core_imports.py).
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

ConfigT = TypeVar("ConfigT", bound="DataclassInstance")
"""A config dataclass (the class of a config_from_params result)."""

PARAM_KEY = "param"
NESTED_KEY = "nested"


class ConfigError(ValueError):
    """A parameter set that does not fit its config: an unknown name, or a value of the wrong kind."""


@dataclass(frozen=True)
class ParamInfo:
    """What a parameter is: its name (None: the field's), unit ('' for none), a one-line description and,
    for an enumeration, the allowed values."""

    name: str | None
    unit: str
    description: str
    choices: tuple[Any, ...] = ()


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter: its ROS name, the dataclass field holding it, its default, unit, description."""

    name: str
    field: str
    default: Any
    unit: str
    description: str
    choices: tuple[Any, ...] = ()

    @property
    def ros_description(self) -> str:
        """The description a ROS parameter carries: 'text [unit]' ('text' without a unit)."""
        text = self.description + (f" (one of {', '.join(map(str, self.choices))})" if self.choices else "")
        return f"{text} [{self.unit}]" if self.unit else text


def param(default: Any, unit: str, description: str, choices: tuple[Any, ...] = (),
          name: str | None = None) -> Any:
    """A dataclass field that is a node parameter.

    default: an immutable value (tuple for arrays); unit: e.g. 'm', 'N m s/rad', '' if none;
    choices: the allowed values, if it is an enumeration; name: the parameter's name when it is not the
    field's (e.g. MpcConfig.dt is `mpc_dt`: several nodes read it)."""
    return dataclasses.field(default=default,
                             metadata={PARAM_KEY: ParamInfo(name, unit, description, tuple(choices))})


def nested(cls: type) -> Any:
    """A dataclass field holding a config whose parameters belong to the same node (flattened)."""
    return dataclasses.field(default_factory=cls, metadata={NESTED_KEY: True})


def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def param_specs(cls: type) -> list[ParamSpec]:
    """Every parameter of config class `cls`, nested configs flattened, in declaration order.

    ConfigError if two fields (at any depth) declare the same parameter name with different defaults;
    the same nested config reached twice (e.g. the swing curve) is listed once."""
    out: dict[str, ParamSpec] = {}
    for f in dataclasses.fields(cls):
        if f.metadata.get(NESTED_KEY):
            specs = param_specs(_field_types(cls)[f.name])
        elif PARAM_KEY in f.metadata:
            info: ParamInfo = f.metadata[PARAM_KEY]
            specs = [ParamSpec(info.name or f.name, f.name, f.default, info.unit, info.description,
                               info.choices)]
        else:
            continue
        for s in specs:
            if s.name in out and out[s.name] != s:
                raise ConfigError(f"{cls.__name__}: parameter {s.name!r} is declared twice, differently")
            out.setdefault(s.name, s)
    return list(out.values())


def _convert(value: Any, hint: Any, name: str) -> Any:
    """A params-file value as the field's type: tuple for tuple fields, float for float fields."""
    origin = typing.get_origin(hint)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"parameter {name!r}: expected a list, got {value!r}")
        args = typing.get_args(hint)
        item = args[0] if args else Any
        return tuple(_convert(v, item, name) for v in value)
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if hint is float and not isinstance(value, float):
        raise ConfigError(f"parameter {name!r}: expected a number, got {value!r}")
    if hint is int and (isinstance(value, bool) or not isinstance(value, int)):
        raise ConfigError(f"parameter {name!r}: expected an integer, got {value!r}")
    if hint is bool and not isinstance(value, bool):
        raise ConfigError(f"parameter {name!r}: expected true or false, got {value!r}")
    if hint is str and not isinstance(value, str):
        raise ConfigError(f"parameter {name!r}: expected a string, got {value!r}")
    return value


def _build(cls: type[ConfigT], values: Mapping[str, Any]) -> ConfigT:
    hints = _field_types(cls)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.metadata.get(NESTED_KEY):
            kwargs[f.name] = _build(hints[f.name], values)
        elif PARAM_KEY in f.metadata:
            info: ParamInfo = f.metadata[PARAM_KEY]
            name = info.name or f.name
            if name not in values:
                continue
            value = _convert(values[name], hints[f.name], name)
            if info.choices and value not in info.choices:
                raise ConfigError(f"parameter {name!r}: {value!r} is not one of "
                                  f"{'|'.join(map(str, info.choices))}")
            kwargs[f.name] = value
    return cls(**kwargs)


def config_from_params(cls: type[ConfigT], values: Mapping[str, Any],
                       ignore: frozenset[str] = frozenset()) -> ConfigT:
    """Config `cls` from a ros__parameters dict; missing names take their defaults.

    ConfigError naming every key of `values` that is no parameter of `cls` (keys in `ignore` excepted:
    e.g. the shared block's keys a node does not read); the config's own checks (__post_init__) run as
    usual and raise ValueError."""
    known = {s.name for s in param_specs(cls)}
    unknown = sorted(set(values) - known - set(ignore))
    if unknown:
        raise ConfigError(f"{cls.__name__}: unknown parameter(s) {unknown}; known: {sorted(known)}")
    return _build(cls, values)


def config_to_params(cfg: Any) -> dict[str, Any]:
    """The parameter values of a config instance (nested configs flattened; tuples as lists)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if f.metadata.get(NESTED_KEY):
            out.update(config_to_params(v))
        elif PARAM_KEY in f.metadata:
            out[f.metadata[PARAM_KEY].name or f.name] = list(v) if isinstance(v, tuple) else v
    return out


# Parameters several nodes read: one field factory each, so the default is written once; a deployment sets
# them in the `/**` block of config/shared.yaml, which every node loads.
def mpc_dt_param() -> Any:
    """The MPC period (s): mpc_node plans every mpc_dt, the estimator and the low level wait on its ticks."""
    return param(0.03, "s", "MPC step and update period, an integer multiple of the 1 ms physics step",
                 name="mpc_dt")


def foot_switches_param() -> Any:
    """Whether the robot has a contact switch under each foot (a sensor the controller may read)."""
    return param(True, "", "the feet's contact switches: sim_node publishes /foot_switches (normal force "
                 "above 1 N), estimator_node passes them on in /state_estimate, lowlevel_node's late reach "
                 "(late_extend_speed) reads them there", name="foot_switches")


def sync_param() -> Any:
    """Lockstep (deterministic: each node waits for its inputs of a tick) or realtime (wall-clock paced)."""
    return param("lockstep", "", "lockstep: every tick waits for its inputs; realtime: paced to the wall "
                 "clock", choices=("lockstep", "realtime"), name="sync")
