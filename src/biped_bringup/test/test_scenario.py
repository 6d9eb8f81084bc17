"""Scenario schema: the issue-4 example loads, profiles are right, every bad field is refused by name."""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
import re
from pathlib import Path

import pytest
import yaml
from biped_bringup.scenario import ScenarioError, load_scenario, scenario_from_dict, scenario_json_schema
from hypothesis import given, settings
from hypothesis import strategies as st

ISSUE_EXAMPLE = """
name: stairs_1p6              # free text
duration: 6.0                 # s of simulated time
gait: walk                    # stand | walk | hop | run
model: 3                      # simplified dynamics model: 1 | 2 | 3
terrain:                      # flat when omitted
  stairs:
    start_x: 1.0
    steps:
      - {length: 0.30, height: 0.020}
      - {length: 0.25, height: 0.075}
commands:
  - {t: 0.0, vx: 0.0}
  - {t: 1.0, vx: 1.6, vy: 0.0, wz: 0.0}
posture:
  - {t: 0.5, pitch_deg: 10.0, roll_deg: 0.0}
pushes:
  - {t: 3.0, force: [0.0, 30.0, 0.0], duration: 0.1}
seed: 0
"""

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"


def base() -> dict:
    return yaml.safe_load(ISSUE_EXAMPLE)


def test_issue_example_loads(tmp_path: Path) -> None:
    p = tmp_path / "s.yaml"
    p.write_text(ISSUE_EXAMPLE)
    s = load_scenario(p)
    assert (s.name, s.duration, s.gait, s.model) == ("stairs_1p6", 6.0, "walk", 3)
    assert (s.seed, s.estimator) == (0, "kf")
    assert s.terrain["stairs"]["start_x"] == 1.0
    assert [st["height"] for st in s.terrain["stairs"]["steps"]] == [0.020, 0.075]
    assert s.pushes[0].force == (0.0, 30.0, 0.0)
    # round trip through to_dict
    assert scenario_from_dict(s.to_dict()) == s


def test_command_profile_piecewise_linear() -> None:
    s = scenario_from_dict(base())
    assert s.command_at(-1.0) == (0.0, 0.0, 0.0)
    assert s.command_at(0.5) == pytest.approx((0.8, 0.0, 0.0))
    assert s.command_at(0.25) == pytest.approx((0.4, 0.0, 0.0))
    assert s.command_at(1.0) == pytest.approx((1.6, 0.0, 0.0))
    assert s.command_at(100.0) == pytest.approx((1.6, 0.0, 0.0))


def test_command_step_with_equal_times() -> None:
    d = base()
    d["commands"] = [{"t": 0.0}, {"t": 1.0, "vy": 0.2}, {"t": 1.0, "vy": -0.2, "wz": 1.0},
                     {"t": 2.0, "vy": 0.0}]
    s = scenario_from_dict(d)
    assert s.command_at(0.5) == pytest.approx((0.0, 0.1, 0.0))
    assert s.command_at(1.0) == pytest.approx((0.0, -0.2, 1.0))
    assert s.command_at(1.5) == pytest.approx((0.0, -0.1, 0.5))


def test_posture_piecewise_constant() -> None:
    d = base()
    d["posture"] = [{"t": 0.5, "pitch_deg": 10.0}, {"t": 2.0, "roll_deg": -5.0}]
    s = scenario_from_dict(d)
    assert s.posture_at(0.49) == (0.0, 0.0)
    assert s.posture_at(0.5) == pytest.approx((0.0, math.radians(10.0)))
    assert s.posture_at(1.9) == pytest.approx((0.0, math.radians(10.0)))
    assert s.posture_at(2.0) == pytest.approx((math.radians(-5.0), 0.0))


def test_push_force_window() -> None:
    s = scenario_from_dict(base())
    assert s.push_force_at(2.99) == (0.0, 0.0, 0.0)
    assert s.push_force_at(3.05) == (0.0, 30.0, 0.0)
    assert s.push_force_at(3.1) == (0.0, 0.0, 0.0)


def test_defaults_minimal() -> None:
    s = scenario_from_dict({"duration": 1.0, "gait": "stand", "model": 1})
    assert s.commands == () and s.terrain == {} and s.is_flat and s.estimator == "kf"
    assert s.command_at(0.3) == (0.0, 0.0, 0.0)


def _set(d: dict, path: list, value) -> dict:
    d = copy.deepcopy(d)
    cur = d
    for k in path[:-1]:
        cur = cur[k]
    if value is KeyError:
        del cur[path[-1]]
    else:
        cur[path[-1]] = value
    return d


BAD = [
    (["gait"], "walkk", r"^gait: 'walkk' is not one of stand\|walk\|hop\|run"),
    (["model"], 4, r"^model: 4 is not one of 1\|2\|3"),
    (["model"], True, r"^model:"),
    (["duration"], -1.0, r"^duration:"),
    (["duration"], "long", r"^duration:"),
    (["duration"], KeyError, r"^duration: is required"),
    (["gait"], KeyError, r"^gait: is required"),
    (["seed"], -3, r"^seed:"),
    (["seed"], 1.5, r"^seed:"),
    (["estimator"], "ekf", r"^estimator: 'ekf' is not one of kf\|ground_truth"),
    (["speed"], 1.0, r"^speed: unknown key; allowed keys: name\|"),
    (["commands", 1, "vz"], 1.0, r"^commands\[1\]\.vz: unknown key; allowed keys: t\|vx\|vy\|wz"),
    (["commands", 1, "vx"], "fast", r"^commands\[1\]\.vx:"),
    (["commands", 1, "t"], KeyError, r"^commands\[1\]\.t: is required"),
    (["commands", 1, "t"], -1.0, r"^commands\[1\]\.t:"),
    (["commands"], {"t": 0}, r"^commands: expected a list"),
    (["posture", 0, "yaw_deg"], 3.0, r"^posture\[0\]\.yaw_deg: unknown key"),
    (["posture", 0, "pitch_deg"], 90.0, r"^posture\[0\]\.pitch_deg:"),
    (["pushes", 0, "force"], [1.0, 2.0], r"^pushes\[0\]\.force:"),
    (["pushes", 0, "duration"], 0.0, r"^pushes\[0\]\.duration:"),
    (["pushes", 0, "duration"], KeyError, r"^pushes\[0\]\.duration: is required"),
    (["terrain", "stairs", "steps", 0, "height"], -0.1, r"^terrain\.stairs\.steps\[0\]\.height:"),
    (["terrain", "stairs", "steps", 1, "length"], 0.0, r"^terrain\.stairs\.steps\[1\]\.length:"),
    (["terrain", "stairs", "steps", 1, "depth"], 0.1, r"^terrain\.stairs\.steps\[1\]\.depth: unknown key"),
    (["terrain", "stairs", "steps"], [], r"^terrain\.stairs\.steps:"),
    (["terrain", "hills"], {}, r"^terrain\.hills: unknown key; allowed keys: stairs\|random_stairs"),
    (["name"], "", r"^name: '' must be a non-empty string"),
    (["name"], 5, r"^name: 5 is not a string"),
    (["description"], ["x"], r"^description: \['x'\] is not a string"),
    (["model"], 3.0, r"^model: 3\.0 is not one of 1\|2\|3"),
    (["model"], "3", r"^model: '3' is not one of 1\|2\|3"),
    (["gait"], True, r"^gait: True is not one of"),
    (["duration"], float("nan"), r"^duration: nan is not finite"),
    (["duration"], 4000.0, r"^duration: 4000\.0 must be <= 3600"),
    (["duration"], True, r"^duration: True is not a number"),
    (["seed"], "1", r"^seed: '1' is not an integer"),
    (["commands", 0], [0.0], r"^commands\[0\]: expected a mapping, got list"),
    (["commands", 1, "vx"], 11.0, r"^commands\[1\]\.vx: 11\.0 must be <= 10"),
    (["posture", 0, "pitch_deg"], 21.0, r"^posture\[0\]\.pitch_deg: 21\.0 must be <= 20\.0535"),
    (["pushes", 0, "force"], "up", r"^pushes\[0\]\.force: 'up' must be a list of 3 numbers"),
    (["pushes", 0, "force", 2], 2000.0, r"^pushes\[0\]\.force\[2\]: 2000\.0 must be <= 1000"),
    (["pushes", 0, "force", 0], None, r"^pushes\[0\]\.force\[0\]: None is not a number"),
    (["terrain"], [1.0], r"^terrain: expected a mapping, got list"),
    (["terrain", "type"], "hill", r"^terrain\.type: 'hill' is not one of flat\|stairs"),
    (["terrain", "type"], "flat", r"^terrain: type flat with stairs given"),
    (["terrain", "random_stairs"], {"seed": 1}, r"^terrain: give either stairs or random_stairs, not both"),
    (["terrain", "stairs", "start_x"], 101.0, r"^terrain\.stairs\.start_x: 101\.0 must be <= 100"),
    (["terrain", "stairs", "width"], 0, r"^terrain\.stairs\.width: 0 must be > 0"),
    (["terrain", "stairs", "steps", 0, "height"], 0.3,
     r"^terrain\.stairs\.steps\[0\]\.height: 0\.3 must be <= 0\.2"),
    (["terrain", "stairs", "steps", 0], "step", r"^terrain\.stairs\.steps\[0\]: expected a mapping, got str"),
]


@pytest.mark.parametrize(("path", "value", "pattern"), BAD,
                         ids=[".".join(map(str, b[0])) + "=" + repr(b[1]) for b in BAD])
def test_bad_field_refused_by_name(path, value, pattern) -> None:
    with pytest.raises(ScenarioError, match=pattern):
        scenario_from_dict(_set(base(), path, value))


def test_decreasing_command_times_refused() -> None:
    d = base()
    d["commands"] = [{"t": 1.0}, {"t": 0.5}]
    with pytest.raises(ScenarioError, match=r"^commands: times"):
        scenario_from_dict(d)


def test_file_errors_name_the_file(tmp_path: Path) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(ISSUE_EXAMPLE.replace("gait: walk", "gait: walkk"))
    with pytest.raises(ScenarioError, match=r"bad\.yaml: gait: 'walkk' is not one of stand\|walk\|hop\|run"):
        load_scenario(p)


def test_random_stairs_expands_to_paper_bounds() -> None:
    pytest.importorskip("biped_sim.terrain")
    d = base()
    d["terrain"] = {"random_stairs": {"seed": 7, "start_x": 1.0}}
    s = scenario_from_dict(d)
    steps = s.terrain["stairs"]["steps"]
    assert sum(x["length"] for x in steps) == pytest.approx(2.4)
    hs = [x["height"] for x in steps]
    assert all(0.020 <= h <= 0.075 for h in hs)
    assert all(abs(a - b) <= 0.055 + 1e-12 for a, b in itertools.pairwise(hs))
    assert scenario_from_dict(d) == s  # same seed, same stairs


def test_shipped_scenarios_load() -> None:
    files = sorted(SCENARIO_DIR.glob("*.yaml"))
    assert len(files) >= 20, files
    for f in files:
        s = load_scenario(f)
        assert s.name == f.stem, f


RANDOM_BAD = [
    ({"seed": 1.5}, r"^terrain\.random_stairs\.seed: 1\.5 is not an integer"),
    ({"seed": -1}, r"^terrain\.random_stairs\.seed: -1 must be >= 0"),
    ({"start_x": 1.0}, r"^terrain\.random_stairs\.seed: is required"),
    (None, r"^terrain\.random_stairs\.seed: is required"),
    ({"seed": 1, "heights": [0.1]}, r"^terrain\.random_stairs\.heights: unknown key; allowed keys: seed\|"),
    ({"seed": 1, "total_length": 0.1}, r"^terrain: random_stairs: need"),  # biped_sim.terrain's own bound
    ({"seed": 1, "width": -2.0}, r"^terrain\.random_stairs\.width: -2\.0 must be > 0"),
]


@pytest.mark.parametrize(("random_stairs", "pattern"), RANDOM_BAD, ids=[repr(b[0]) for b in RANDOM_BAD])
def test_bad_random_stairs_refused_by_name(random_stairs, pattern) -> None:
    d = base()
    d["terrain"] = {"random_stairs": random_stairs}
    with pytest.raises(ScenarioError, match=pattern):
        scenario_from_dict(d)


@pytest.mark.parametrize("top", [None, [], "walk", 3])
def test_not_a_mapping_refused(top) -> None:
    with pytest.raises(ScenarioError, match=r"^scenario: expected a mapping, got "):
        scenario_from_dict(top)


def test_every_bad_field_reported_one_line_each(tmp_path: Path) -> None:
    d = base()
    d.update(duration=-1.0, gait="walkk", seed=1.5)
    d["commands"][1]["vx"] = "fast"
    p = tmp_path / "many.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    lines = str(e.value).splitlines()
    assert [line.split(": ")[1] for line in lines] == ["duration", "gait", "commands[1].vx", "seed"], lines
    assert all(line.startswith(f"{p}: ") for line in lines)


def test_null_lists_are_empty() -> None:
    d = base()
    d.update(commands=None, posture=None, pushes=None, terrain=None)
    s = scenario_from_dict(d)
    assert (s.commands, s.posture, s.pushes, s.terrain) == ((), (), (), {})


def test_ints_are_floats_and_stairs_get_the_simulator_defaults() -> None:
    d = base()
    d["duration"] = 6
    d["terrain"] = {"stairs": {"steps": [{"length": 1, "height": 0}]}}
    s = scenario_from_dict(d)
    assert isinstance(s.duration, float) and s.duration == 6.0
    assert s.terrain == {"type": "stairs", "stairs": {"start_x": 0.5, "width": 2.0,
                                                      "steps": [{"length": 1.0, "height": 0.0}]}}


def test_replace_validates_again() -> None:
    s = scenario_from_dict(base())
    r = dataclasses.replace(s, duration=3.0)
    assert r.duration == 3.0 and r.terrain == s.terrain and r.commands == s.commands
    with pytest.raises(ValueError, match="duration"):
        dataclasses.replace(s, duration=-3.0)


# -- property tests: junk anywhere is refused by name; what is accepted the JSON Schema accepts too ------
JUNK = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True),
                 st.text(max_size=4), st.lists(st.integers(), max_size=3),
                 st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))
INDEX = r"(\[(\d+|'[^']*')\])*"
FIELD = re.compile(rf"^(scenario|[a-z_]+{INDEX}(\.[a-z_]+{INDEX})*|{INDEX}): \S")


def _paths(d, prefix=()) -> list[tuple]:
    """Every key/index path inside the nested mapping/list `d`."""
    items = d.items() if isinstance(d, dict) else enumerate(d) if isinstance(d, list) else []
    out = []
    for k, v in items:
        out.append((*prefix, k))
        out += _paths(v, (*prefix, k))
    return out


PATHS = _paths(yaml.safe_load(ISSUE_EXAMPLE))
SCHEMA = scenario_json_schema()


def _schema_check(d: object) -> None:
    """jsonschema's check of `d` against the scenario JSON Schema (raises ValidationError)."""
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.Draft202012Validator(SCHEMA).validate(d)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(PATHS), JUNK)
def test_junk_is_refused_by_field_or_accepted_by_the_json_schema(path, junk) -> None:
    d = _set(base(), list(path), junk)
    try:
        s = scenario_from_dict(d)
    except ScenarioError as e:
        lines = str(e).splitlines()
        assert lines and all(FIELD.match(line) for line in lines), lines
        return
    _schema_check(d)  # the schema is never stricter than the validator
    assert scenario_from_dict(s.to_dict()) == s


POINT = st.fixed_dictionaries({"t": st.floats(0.0, 100.0)}, optional={
    "vx": st.floats(-10.0, 10.0), "vy": st.integers(-10, 10), "wz": st.floats(-10.0, 10.0)})


@settings(max_examples=100, deadline=None)
@given(st.lists(POINT, max_size=6), st.floats(1e-3, 3600.0), st.sampled_from(["stand", "walk", "hop", "run"]))
def test_valid_profiles_load_and_match_the_json_schema(points, duration, gait) -> None:
    d = {"duration": duration, "gait": gait, "model": 2, "commands": sorted(points, key=lambda p: p["t"])}
    _schema_check(d)
    s = scenario_from_dict(d)
    assert [c.t for c in s.commands] == sorted(float(p["t"]) for p in points)
    assert scenario_from_dict(s.to_dict()) == s


def test_json_schema_accepts_every_shipped_scenario() -> None:
    jsonschema = pytest.importorskip("jsonschema")
    schema = scenario_json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    for f in sorted(SCENARIO_DIR.glob("*.yaml")):
        jsonschema.validate(yaml.safe_load(f.read_text()), schema)
    assert set(schema["properties"]) >= {"duration", "gait", "model", "terrain", "commands", "pushes"}
    assert schema["properties"]["gait"]["enum"] == ["stand", "walk", "hop", "run"]
