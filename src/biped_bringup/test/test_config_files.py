"""The params files: one source per parameter, shared values in shared.yaml, every key known."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml
from biped_bringup.config_files import (
    check_params_files,
    config_dir,
    node_config,
    node_config_classes,
    node_params,
    params_files,
    readers,
)
from biped_core.config import ConfigError, config_to_params, param_specs


def _write(d: Path, shared: dict | None = None, **nodes: dict) -> Path:
    (d / "shared.yaml").write_text(yaml.safe_dump({"/**": {"ros__parameters": shared or {}}}))
    for node, params in nodes.items():
        (d / f"{node}.yaml").write_text(yaml.safe_dump({f"/{node}": {"ros__parameters": params}}))
    return d


def test_the_shipped_params_files_are_clean() -> None:
    assert check_params_files() == []
    for node in node_config_classes():
        assert [p.name for p in params_files(node)] == ["shared.yaml", f"{node}.yaml"]


def test_the_shipped_configs_are_the_defaults() -> None:
    """The shipped files hold no deviation: every node runs with its dataclass defaults."""
    for node, cls in node_config_classes().items():
        assert node_config(node) == cls()


def test_planted_mistakes_are_each_reported(tmp_path: Path) -> None:
    d = _write(tmp_path, shared={"mpc_dt": 0.03, "nobody_reads_me": 1, "use_ground_truth": True},
               mpc_node={"attitude_int_limt": 0.1, "swing_apex_height": 0.1, "height": 0.5},
               lowlevel_node={"speed_brake": 6.0}, sim_node={"fall_height": 5.0})
    problems = check_params_files(d)
    expected = [
        "shared.yaml: 'mpc_dt' = 0.03 restates the default",
        "shared.yaml: 'nobody_reads_me' is no node's parameter",
        "shared.yaml: 'use_ground_truth' is read by estimator_node only",
        "mpc_node.yaml: 'attitude_int_limt' is not a parameter of mpc_node",
        "mpc_node.yaml: 'swing_apex_height' is read by ['lowlevel_node', 'mpc_node']",
        "mpc_node.yaml: 'height' = 0.5 restates the default",
        "sim_node: its params files give a config it refuses",
    ]
    for e in expected:
        assert any(p.startswith(e) for p in problems), (e, problems)
    assert len(problems) == len(expected), problems  # speed_brake: 6.0 is a legitimate deviation


def test_a_shared_value_reaches_every_node_that_reads_it(tmp_path: Path) -> None:
    d = _write(tmp_path, shared={"mpc_dt": 0.06, "swing_apex_height": 0.1, "sync": "realtime"})
    assert check_params_files(d) == []
    assert node_config("mpc_node", directory=d).planner.mpc.dt == 0.06
    assert node_config("estimator_node", directory=d).mpc_dt == 0.06
    assert node_config("lowlevel_node", directory=d).mpc_dt == 0.06
    assert node_config("mpc_node", directory=d).planner.swing.apex_height == 0.1
    assert node_config("lowlevel_node", directory=d).lowlevel.swing.apex_height == 0.1
    assert node_config("sim_node", directory=d).sync == "realtime"
    assert "mpc_dt" not in node_params("sim_node", d)  # only what the node declares


def test_overrides_win_and_unknown_names_are_refused(tmp_path: Path) -> None:
    d = _write(tmp_path, mpc_node={"attitude_ki": 2.5})
    assert node_config("mpc_node", directory=d).planner.attitude_ki == 2.5
    assert node_config("mpc_node", {"attitude_ki": 3.0}, d).planner.attitude_ki == 3.0
    with pytest.raises(ConfigError, match="attitude_kii"):
        node_config("mpc_node", {"attitude_kii": 3.0}, d)
    with pytest.raises(ConfigError, match="qp_solver"):
        node_config("mpc_node", {"qp_solver": "gurobi"}, d)


def test_each_parameter_is_defined_by_one_field() -> None:
    """A name read by several nodes comes from one field definition (same default, unit, description)."""
    shared = {name: nodes for name, nodes in readers().items() if len(nodes) > 1}
    assert {"mpc_dt", "sync", "swing_apex_height", "swing_apex_phase", "swing_apex_hold"} <= set(shared)
    classes = node_config_classes()
    for name, nodes in shared.items():
        specs = [{s.name: s for s in param_specs(classes[n])}[name] for n in nodes]
        assert all(dataclasses.replace(s, field="") == dataclasses.replace(specs[0], field="")
                   for s in specs), name


def test_config_round_trips_through_its_params() -> None:
    for node, cls in node_config_classes().items():
        values = config_to_params(cls())
        assert set(values) == {s.name for s in param_specs(cls)}, node
        assert node_config(node, values) == cls()


def test_config_dir_is_the_package_data() -> None:
    assert (config_dir() / "shared.yaml").is_file()


def test_parameters_doc_is_up_to_date() -> None:
    from biped_bringup.config_files import parameters_markdown

    doc = Path(__file__).resolve().parents[3] / "docs" / "PARAMETERS.md"
    assert doc.read_text() == parameters_markdown(), \
        "out of date: run biped params --markdown > docs/PARAMETERS.md"


def test_no_node_declares_a_parameter_by_hand() -> None:
    """Every ROS parameter is declared by biped_ros.params.declare_config from a config dataclass, so no
    default, unit or description is written a second time in a node (checked with ast)."""
    import ast

    src = Path(__file__).resolve().parents[3] / "src"
    allowed = src / "biped_ros" / "biped_ros" / "params.py"
    found, nodes = [], []
    for path in sorted(src.glob("*/*/*.py")):
        tree = ast.parse(path.read_text())
        calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)]
        if path.name.endswith("_node.py"):
            nodes.append(path.name)
            assert "declare_config(self, " in path.read_text(), f"{path.name} does not use declare_config"
        found += [f"{path.relative_to(src)}:{c.lineno}" for c in calls
                  if c.func.attr in ("declare_parameter", "declare_parameters") and path != allowed]
    assert len(nodes) >= 6, nodes  # the scan found the node shells
    assert found == []


def test_video_is_640x480_unless_set() -> None:
    """`biped run --video` renders at sim_node's render_width x render_height: 640x480 (params files)."""
    cfg = node_config("sim_node")
    assert (cfg.render_width, cfg.render_height) == (640, 480)
