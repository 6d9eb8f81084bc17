"""The sweep's variants, pass rule, rows and summary (biped_bringup.sweep_variants, sweep_report, and
sweep.run_variant's failure path): pure code, no Ray, no DDS."""

from __future__ import annotations

import json
import math
from importlib.resources import files
from pathlib import Path

import pytest
import yaml
from biped_bringup.scenario import RANDOM_STAIRS_END_X, random_stairs_walk
from biped_bringup.sweep import run_sweep, run_variant, sweep_main
from biped_bringup.sweep_report import read_rows, summary_markdown, wilson, write_plots
from biped_bringup.sweep_variants import (
    Variant,
    expand,
    parse_grid,
    parse_seeds,
    passed,
    split_values,
    variant_fields,
    variant_scenario,
)

SCENARIOS = files("biped_bringup") / "scenarios"


def _raw(name: str) -> dict:
    return yaml.safe_load((SCENARIOS / name).read_text())


RANDOM_STAIRS = {
    "name": "random_stairs_1p6", "duration": 4.5, "gait": "walk", "model": 3,
    "terrain": {"random_stairs": {"seed": 0, "start_x": 1.0}},
    "commands": [{"t": 0.0, "vx": 0.0}, {"t": 0.5, "vx": 0.0}, {"t": 2.0, "vx": 1.6}], "seed": 0}


def test_parse_seeds():
    assert parse_seeds("3-5") == [3, 4, 5]
    assert parse_seeds("7") == [7]
    assert parse_seeds("1,4-5") == [1, 4, 5]
    for bad in ("5-3", "a", "-1", "1-"):
        with pytest.raises(ValueError, match="--seeds"):
            parse_seeds(bad)


def test_parse_grid_and_brackets():
    assert split_values("0.1,[1, 2],{a: 1, b: 2}") == ["0.1", "[1, 2]", "{a: 1, b: 2}"]
    assert parse_grid(["push.magnitude=30,60", "mpc_node.x=[1, 2],[3, 4]"]) == [
        ("push.magnitude", ["30", "60"]), ("mpc_node.x", ["[1, 2]", "[3, 4]"])]
    for bad in (["mpc_node=1,2"], ["mpc_node.x"], ["mpc_node.x=1,,2"], ["a.b=1", "a.b=2"]):
        with pytest.raises(ValueError, match="--grid"):
            parse_grid(bad)


def test_expand_seed_outer_sets_first():
    vs = expand([4, 5], ["mpc_node.a=1"], parse_grid(["push.magnitude=30,60", "push.direction_deg=0,90,180"]))
    assert len(vs) == 12
    assert [v.run for v in vs] == list(range(12))
    assert [v.seed for v in vs[:6]] == [4] * 6 and vs[6].seed == 5
    assert vs[1].settings == ("mpc_node.a=1", "push.magnitude=30", "push.direction_deg=90")
    assert vs[1].overrides() == {"mpc_node.a": 1, "push.magnitude": 30, "push.direction_deg": 90}
    assert [(v.seed, v.settings) for v in expand(None, [], [])] == [(None, ())]


def test_seed_replaces_both_seeds():
    """--seeds 7 on the random-stairs file gives random_stairs_walk(7, 1.6)'s terrain and seed."""
    sc, ov = variant_scenario(RANDOM_STAIRS, Variant(0, 7, ()))
    ref = random_stairs_walk(7, 1.6)
    assert sc.seed == 7 and ov == {}
    assert sc.terrain == ref.terrain and sc.duration == ref.duration and sc.commands == ref.commands
    assert sc.terrain != variant_scenario(RANDOM_STAIRS, Variant(0, 8, ()))[0].terrain
    assert RANDOM_STAIRS["terrain"]["random_stairs"]["seed"] == 0  # the mapping itself is not changed


def test_shipped_random_stairs_file_is_random_stairs_walk():
    """scenarios/sweeps/random_stairs_1p6.yaml is the mapping above: random_stairs_walk(seed, 1.6)."""
    path = Path(__file__).resolve().parents[1] / "scenarios" / "sweeps" / "random_stairs_1p6.yaml"
    raw = yaml.safe_load(path.read_text())
    raw.pop("description")
    assert raw == RANDOM_STAIRS


def test_push_and_speed_settings():
    raw = _raw("push_recovery.yaml")
    v = Variant(0, None, ("push.magnitude=90", "push.direction_deg=180", "mpc_node.height=0.5"))
    sc, ov = variant_scenario(raw, v)
    assert ov == {"mpc_node": {"height": 0.5}}
    assert sc.pushes[0].force == pytest.approx((-90.0, 0.0, 0.0), abs=1e-9)
    fields = variant_fields(sc)
    assert fields["push_magnitude_n"] == 90.0 and fields["push_direction_deg"] == 180.0
    assert fields["speed_mps"] == 0.5
    # magnitude alone keeps the file's direction (+y); direction alone keeps its 30 N
    assert variant_scenario(raw, Variant(0, None, ("push.magnitude=65",)))[0].pushes[0].force == \
        pytest.approx((0.0, 65.0, 0.0), abs=1e-9)
    f = variant_scenario(raw, Variant(0, None, ("push.direction_deg=45",)))[0].pushes[0].force
    assert f == pytest.approx((30 / math.sqrt(2), 30 / math.sqrt(2), 0.0))
    sc2, _ = variant_scenario(raw, Variant(0, None, ("scenario.speed=1.0", "scenario.duration=3.5")))
    assert sc2.command_at(10.0) == (1.0, 0.0, 0.0) and sc2.duration == 3.5


@pytest.mark.parametrize("setting, match", [
    ("scenario.speeed=1", "scenario.speeed: unknown"),
    ("push.magnitude=30", "no pushes"),
    ("scenario.speed=1.0", "no vx"),
    ("scenario.duration=-1", "duration"),
])
def test_bad_scenario_settings(setting, match):
    with pytest.raises(ValueError, match=match):
        variant_scenario(_raw("stand.yaml"), Variant(0, None, (setting,)))


def test_pass_rule():
    stairs, _ = variant_scenario(RANDOM_STAIRS, Variant(0, 3, ()))
    flat, _ = variant_scenario(_raw("walk_0p5.yaml"), Variant(0, None, ()))
    end = RANDOM_STAIRS_END_X
    assert passed({"fell": False, "distance_x_m": end + 0.01}, stairs)
    assert not passed({"fell": False, "distance_x_m": end - 0.01}, stairs)
    assert not passed({"fell": True, "distance_x_m": end + 1.0}, stairs)
    assert passed({"fell": False, "distance_x_m": 0.1}, flat)
    assert not passed({"fell": True, "distance_x_m": 2.0}, flat)


def test_failed_run_is_a_row():
    """An exception inside the run (here the variant's scenario is invalid) becomes the row's error."""
    row = run_variant(_raw("stand.yaml"), Variant(3, 2, ("scenario.duration=-1",)))
    assert row["run"] == 3 and row["seed"] == 2 and row["passed"] is False
    assert row["error"].startswith("ScenarioError: duration")
    assert row["overrides"] == {"scenario.duration": -1}


def test_wilson():
    assert wilson(0, 10)[0] == 0.0 and wilson(10, 10)[1] == 1.0
    lo, hi = wilson(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)


def _row(run, seed, mag, dirn, ok, speed=0.5, error=None):
    return {"run": run, "seed": seed, "overrides": {"push.magnitude": mag, "push.direction_deg": dirn},
            "speed_mps": speed, "push_magnitude_n": mag, "push_direction_deg": dirn, "passed": ok,
            "error": error, "fell": not ok, "fall_time_s": None if ok else 3.2, "distance_x_m": 1.5,
            "max_abs_joint_speed_radps": 12.0, "max_abs_torque_nm": 20.0}


def test_summary_and_plots(tmp_path):
    rows = [_row(0, 0, 30, 0, True), _row(1, 0, 90, 0, False), _row(2, 1, 30, 0, True),
            _row(3, 1, 90, 0, False, error="WorkerCrashedError: boom|x")]
    md = summary_markdown(rows, {"name": "push_recovery", "runs": 6, "wall_s": 12.0, "interrupted": True,
                                 "ray": {"cpus": 2, "nodes": 1}})
    assert "4 of 6 runs (interrupted), **2 passed** (50 %)" in md
    assert "| push.magnitude=30, push.direction_deg=0 | 2 | 2 | 100 % |" in md
    assert "| push.magnitude=90, push.direction_deg=0 | 2 | 0 | 0 % |" in md
    assert "| 0.50 | 4 | 2 | 50 % |" in md  # per speed
    assert "| 30 | 2/2 |" in md and "| 90 | 0/2 |" in md  # the push map
    assert "## Runs that did not pass (2)" in md and "WorkerCrashedError: boom\\|x" in md
    assert write_plots(rows[:1], tmp_path) == [tmp_path / "pass_rate_per_speed.png"]  # one push: no map
    names = [p.name for p in write_plots(rows, tmp_path)]
    assert names == ["pass_rate_per_speed.png", "push_failure_map.png"]


@pytest.mark.parametrize("args, message", [
    (["--set", "mpc_node.no_such_param=1"], "mpc_node has no parameter ['no_such_param']"),
    (["--grid", "push.magnitude=30,60"], "push.magnitude: the scenario has no pushes"),
    (["--seeds", "3-1"], "--seeds '3-1'"),
    (["--workers", "0"], "--workers 0"),
    (["--address", "10.0.0.1:6379", "--workers", "2"], "--address runs on that cluster's CPUs"),
])
def test_bad_arguments_fail_before_any_run(tmp_path, capsys, args, message):
    """A bad setting is the command's error (exit 2), found before Ray starts or any row is written."""
    out = tmp_path / "out"
    assert sweep_main([str(SCENARIOS / "stand.yaml"), "--out", str(out), *args]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_serial_sweep_writes_rows_and_summary(tmp_path):
    """--serial: the same rows without Ray, one after another in this process (a 0.2 s stand per seed)."""
    raw = _raw("stand.yaml")
    variants = expand([0, 1], ["scenario.duration=0.2"], [])
    res = run_sweep(raw, variants, tmp_path, name="stand", serial=True)
    rows = read_rows(tmp_path / "runs.jsonl")
    assert rows == json.loads(json.dumps(res.rows)) and [r["run"] for r in rows] == [0, 1]
    assert all(r["error"] is None and r["passed"] and r["sim_time_s"] < 0.2 for r in rows)
    assert [r["seed"] for r in rows] == [0, 1] and rows[0]["node"] is None
    assert "(serial, no Ray)" in (tmp_path / "summary.md").read_text()
    assert json.loads((tmp_path / "sweep.json").read_text())["serial"] is True
    with pytest.raises(FileExistsError):
        run_sweep(raw, variants, tmp_path, name="stand", serial=True)
