"""biped_core.config: parameters declared once on config dataclasses."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
from biped_core.config import (
    ConfigError,
    config_from_params,
    config_to_params,
    mpc_dt_param,
    nested,
    param,
    param_specs,
)


@dataclass(frozen=True)
class Inner:
    gain: float = param(2.0, "1/s", "a gain")
    dt: float = mpc_dt_param()


@dataclass(frozen=True)
class Outer:
    inner: Inner = nested(Inner)
    weights: tuple[float, ...] = param((1.0, 2.0), "", "weights")
    mode: str = param("a", "", "a mode", choices=("a", "b"))
    count: int = param(3, "", "a count")
    flag: bool = param(True, "", "a flag")
    physical: float = 11.84  # not a parameter

    def __post_init__(self) -> None:
        if self.count < 0:
            raise ValueError("count must be >= 0")


def test_specs_flatten_nested_configs_with_their_names_units_and_descriptions() -> None:
    specs = {s.name: s for s in param_specs(Outer)}
    assert list(specs) == ["gain", "mpc_dt", "weights", "mode", "count", "flag"]
    assert specs["mpc_dt"].field == "dt" and specs["mpc_dt"].default == 0.03 and specs["mpc_dt"].unit == "s"
    assert specs["gain"].ros_description == "a gain [1/s]"
    assert specs["mode"].ros_description == "a mode (one of a, b)"


def test_values_convert_to_the_field_types() -> None:
    cfg = config_from_params(Outer, {"gain": 3, "mpc_dt": 0.06, "weights": [1, 5], "mode": "b"})
    assert cfg.inner == Inner(gain=3.0, dt=0.06) and isinstance(cfg.inner.gain, float)
    assert cfg.weights == (1.0, 5.0) and cfg.mode == "b" and cfg.physical == 11.84
    assert config_from_params(Outer, {}) == Outer()


@pytest.mark.parametrize(("values", "match"), [
    ({"gian": 1.0}, r"unknown parameter\(s\) \['gian'\]"),
    ({"mode": "c"}, "'c' is not one of a|b"),
    ({"count": 2.5}, "expected an integer"),
    ({"count": True}, "expected an integer"),
    ({"flag": 1}, "expected true or false"),
    ({"gain": "fast"}, "expected a number"),
    ({"weights": 1.0}, "expected a list"),
    ({"physical": 12.0}, "unknown parameter"),
])
def test_bad_values_are_refused_by_name(values, match) -> None:
    with pytest.raises(ConfigError, match=match):
        config_from_params(Outer, values)


def test_the_config_checks_still_run() -> None:
    with pytest.raises(ValueError, match="count must be >= 0"):
        config_from_params(Outer, {"count": -1})


def test_ignored_keys_are_allowed() -> None:
    assert config_from_params(Outer, {"other": 1}, ignore=frozenset({"other"})) == Outer()


def test_round_trip() -> None:
    cfg = Outer(inner=Inner(gain=5.0), weights=(3.0,), count=7)
    assert config_from_params(Outer, config_to_params(cfg)) == cfg
    assert config_to_params(cfg)["weights"] == [3.0]


def test_one_name_declared_twice_differently_is_refused() -> None:
    @dataclass(frozen=True)
    class Clash:
        inner: Inner = nested(Inner)
        other_gain: float = param(1.0, "1/s", "another gain", name="gain")

    with pytest.raises(ConfigError, match="'gain' is declared twice"):
        param_specs(Clash)
