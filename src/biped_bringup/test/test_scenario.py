"""Scenario schema: the issue-4 example loads, profiles are right, every bad field is refused by name."""

from __future__ import annotations

import copy
import itertools
import math
from pathlib import Path

import pytest
import yaml
from biped_bringup.scenario import ScenarioError, load_scenario, scenario_from_dict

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
    (["name"], "", r"^name:"),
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
