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


@pytest.mark.parametrize("nodes", [("estimator_node", "mpc_node", "lowlevel_node"),
                                   ("estimator_node", "lowlevel_node")])
def test_composed_nodes_are_the_runner_container(tmp_path: Path, nodes: tuple[str, ...]) -> None:
    """compose: one container record (no name: its nodes keep theirs) in the first composed node's place,
    the node executables as arguments, the params files and an overrides file with each node's block:
    the command line `biped run --compose` starts (Launcher.argv)."""
    import yaml
    from biped_bringup.launcher import Launcher
    from biped_bringup.runner import composed_specs

    launched = launch_nodes(SCENARIO, tmp_path / "a", nodes)
    (tmp_path / "b").mkdir()
    rec, graph = build_specs(load_scenario(SCENARIO), tmp_path / "b", "realtime", video=False)
    specs = [*rec, *composed_specs(graph, nodes)]
    assert [n.executable for n in launched] == [s.executable for s in specs]
    container = next(n for n in launched if n.arguments)
    assert (container.package, container.executable, container.name) == ("biped_mpc", "controller_container",
                                                                         None)
    assert container.arguments == nodes
    argv = Launcher(specs, tmp_path / "b").argv(next(s for s in specs if s.composed))
    assert argv[1:1 + len(nodes)] == list(nodes)
    files = [f for f in container.parameters if isinstance(f, str)]
    assert len(files) == len(container.parameters) and all(Path(f).is_file() for f in files)
    expected = [a for flag, a in zip(argv, argv[1:], strict=False) if flag == "--params-file"]
    assert [Path(f).name for f in files] == [Path(f).name for f in expected]
    blocks = yaml.safe_load(Path(files[-1]).read_text())
    assert set(blocks) == {f"/{n}" for n in nodes}  # each node's overrides under its own name
    assert all(b["ros__parameters"]["sync"] == "realtime" for b in blocks.values())
    assert len(launched) == 5 - len(nodes) + 1


def test_launch_file_maps_every_field() -> None:
    src = (PKG / "launch" / "biped.launch.py").read_text()
    tree = ast.parse(src)
    names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    assert {"generate_launch_description", "launch_nodes", "Node", "Shutdown"} <= names | {
        f.name for f in tree.body if isinstance(f, ast.FunctionDef)}
    kw = {k.arg for c in ast.walk(tree) if isinstance(c, ast.Call) and getattr(c.func, "id", "") == "Node"
          for k in c.keywords}
    assert {"package", "executable", "name", "arguments", "parameters", "on_exit"} <= kw
    assert {"compose", "record_in_sim"} <= {c.args[0].value for c in ast.walk(tree) if isinstance(c, ast.Call)
                                            and getattr(c.func, "id", "") == "DeclareLaunchArgument"}


def test_record_in_sim_is_the_runner_sim_container(tmp_path: Path) -> None:
    """record_in_sim: no recorder record; a sim_container record where the sim was, its nodes' executables
    as arguments, an overrides file with the sim's and the recorder's blocks; it ends the launch."""
    import yaml

    launched = launch_nodes(SCENARIO, tmp_path / "a", ("estimator_node", "mpc_node", "lowlevel_node"),
                            record_in_sim=True)
    assert [n.executable for n in launched] == ["sim_container", "controller_container"]
    sim = launched[0]
    assert (sim.package, sim.name, sim.arguments, sim.stops_launch) == ("biped_bringup", None,
                                                                        ("sim_node", "recorder_node"), True)
    files = [Path(f) for f in sim.parameters if isinstance(f, str)]
    assert [f.name for f in files[:-1]] == ["shared.yaml", "sim_node.yaml", "recorder_node.yaml"]
    blocks = yaml.safe_load(files[-1].read_text())
    assert set(blocks) == {"/sim_node", "/recorder_node"}
    assert blocks["/sim_node"]["ros__parameters"]["sync"] == "realtime"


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
