"""launcher.compose and a container's command line: the composed nodes' names as arguments, their params
files once each in order, their overrides one block per node (no process is started)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from biped_bringup.launcher import Launcher, NodeSpec, compose


def _specs(tmp_path: Path) -> list[NodeSpec]:
    shared, est, low = (tmp_path / n for n in ("shared.yaml", "estimator_node.yaml", "lowlevel_node.yaml"))
    for f in (shared, est, low):
        f.write_text("{}\n")
    return [NodeSpec("biped_sim", "sim_node", on_exit="stop"),
            NodeSpec("biped_mpc", "estimator_node", params_files=(str(shared), str(est)),
                     overrides={"sync": "lockstep", "use_ground_truth": True}, env={"A": "1"}),
            NodeSpec("biped_mpc", "mpc_node", params_files=(str(shared),)),
            NodeSpec("biped_mpc", "lowlevel_node", params_files=(str(shared), str(low)),
                     overrides={"sync": "lockstep"})]


def test_compose_replaces_the_nodes_where_the_first_was(tmp_path: Path) -> None:
    specs = _specs(tmp_path)
    out = compose(specs, ("estimator_node", "lowlevel_node"), "biped_mpc", "controller_container", "ctl")
    assert [s.name for s in out] == ["sim_node", "ctl", "mpc_node"]
    assert [c.name for c in out[1].composed] == ["estimator_node", "lowlevel_node"]
    assert out[1].on_exit == "fail"


def test_compose_names_a_missing_node(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="each once among the specs"):
        compose(_specs(tmp_path), ("estimator_node", "teleop_node"), "biped_mpc", "controller_container", "c")


def test_container_parameters_belong_to_its_nodes() -> None:
    with pytest.raises(ValueError, match="composed nodes"):
        NodeSpec("biped_mpc", "controller_container", overrides={"sync": "lockstep"},
                 composed=(NodeSpec("biped_mpc", "estimator_node"),))


def test_container_command_line(tmp_path: Path) -> None:
    exe = tmp_path / "prefix" / "lib" / "biped_mpc" / "controller_container"
    exe.parent.mkdir(parents=True)
    exe.write_text("#!/bin/sh\n")
    exe.chmod(0o755)
    specs = _specs(tmp_path)
    container = compose(specs, ("estimator_node", "lowlevel_node"), "biped_mpc", "controller_container",
                        "ctl")[1]
    la = Launcher([container], out_dir=tmp_path / "logs", prefixes=[str(tmp_path / "prefix")])
    (tmp_path / "logs").mkdir()
    argv = la.argv(container)
    assert argv[:3] == [str(exe), "estimator_node", "lowlevel_node"]
    files = [argv[i + 1] for i, a in enumerate(argv) if a == "--params-file"]
    assert [Path(f).name for f in files] == ["shared.yaml", "estimator_node.yaml", "lowlevel_node.yaml",
                                             "ctl.overrides.yaml"]
    blocks = yaml.safe_load(Path(files[-1]).read_text())
    assert blocks == {"/estimator_node": {"ros__parameters": {"sync": "lockstep", "use_ground_truth": True}},
                      "/lowlevel_node": {"ros__parameters": {"sync": "lockstep"}}}


def test_compose_option() -> None:
    from biped_bringup.runner import COMPOSED_NODES, compose_option

    assert compose_option("lowlevel_node,estimator_node") == ("lowlevel_node", "estimator_node")
    assert compose_option("all") == COMPOSED_NODES == ("estimator_node", "mpc_node", "lowlevel_node")
    for bad in ("estimator_node", "estimator_node,sim_node", "walk.yaml", "mpc_node,mpc_node"):
        with pytest.raises(ValueError, match="--compose"):
            compose_option(bad)
    assert compose_option("none") == ()


def test_realtime_composes_the_controller_unless_told_otherwise() -> None:
    """biped run: without --compose, realtime runs the three controller nodes in one process and lockstep
    one process per node; --compose none and --compose NODES are kept as given in both."""
    import argparse

    from biped_bringup.runner import COMPOSED_NODES, add_compose_argument, default_compose

    p = argparse.ArgumentParser()
    add_compose_argument(p, realtime_default=True)

    def resolved(argv: list[str], sync: str) -> tuple[str, ...]:
        return default_compose(p.parse_args(argv).compose, sync)

    assert resolved([], "realtime") == COMPOSED_NODES
    assert resolved([], "lockstep") == ()
    assert resolved(["--compose", "none"], "realtime") == ()
    assert resolved(["--compose"], "lockstep") == COMPOSED_NODES
    assert resolved(["--compose=estimator_node,lowlevel_node"], "realtime") == ("estimator_node",
                                                                                "lowlevel_node")
    q = argparse.ArgumentParser()
    add_compose_argument(q)  # bench graph: lockstep only, no None
    assert q.parse_args([]).compose == ()
