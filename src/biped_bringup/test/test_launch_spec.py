"""launch/biped.launch.py's node list is biped run's (realtime): same nodes, order, params files, overrides.
launch_ros is not installed here, so the launch file itself is only parsed, not run."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from biped_bringup.launch_spec import launch_nodes
from biped_bringup.runner import build_specs
from biped_bringup.scenario import load_scenario

PKG = Path(__file__).resolve().parents[1]
SCENARIO = PKG / "scenarios" / "stairs_1p0.yaml"
ROS_TYPES = (bool, int, float, str)


def test_nodes_are_the_runner_specs(tmp_path: Path) -> None:
    nodes = launch_nodes(SCENARIO, tmp_path / "a")
    rec, graph = build_specs(load_scenario(SCENARIO), tmp_path / "a", "realtime", video=False)
    specs = [*rec, *graph]
    assert [n.executable for n in nodes] == ["recorder_node", "sim_node", "estimator_node", "mpc_node",
                                             "lowlevel_node"]
    for n, s in zip(nodes, specs, strict=True):
        assert (n.package, n.executable, n.name) == (s.package, s.executable, s.name)
        *files, over = n.parameters
        assert tuple(files) == s.params_files and all(Path(f).is_file() for f in files)
        assert over == s.overrides and all(isinstance(v, ROS_TYPES) for v in over.values()), over
    assert [n.stops_launch for n in nodes] == [False, True, False, False, False]  # the sim ends it
    sim, mpc = nodes[1].parameters[-1], nodes[3].parameters[-1]
    assert isinstance(sim, dict) and isinstance(mpc, dict)
    assert sim["sync"] == "realtime" and Path(sim["terrain_file"]).is_file()  # the scenario's stairs
    assert mpc["scripted_commands"] is False  # commands from /cmd_vel, not the runner's stamped profile


def test_launch_file_maps_every_field() -> None:
    src = (PKG / "launch" / "biped.launch.py").read_text()
    tree = ast.parse(src)
    names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    assert {"generate_launch_description", "launch_nodes", "Node", "Shutdown"} <= names | {
        f.name for f in tree.body if isinstance(f, ast.FunctionDef)}
    kw = {k.arg for c in ast.walk(tree) if isinstance(c, ast.Call) and getattr(c.func, "id", "") == "Node"
          for k in c.keywords}
    assert {"package", "executable", "name", "parameters", "on_exit"} <= kw


def test_realtime_overrides_slow_the_sim_and_stretch_the_watchdog() -> None:
    from biped_bringup.config_files import node_config
    from biped_bringup.runner import realtime_overrides

    assert realtime_overrides(1.0) == {}
    o = realtime_overrides(0.25)
    assert o["sim_node"] == {"real_time_factor": 0.25}
    watchdog = node_config("lowlevel_node").state_timeout
    assert o["lowlevel_node"]["state_timeout"] == pytest.approx(watchdog * 4)
    for bad in (0.0, 1.5):
        with pytest.raises(ValueError, match="real-time factor"):
            realtime_overrides(bad)
