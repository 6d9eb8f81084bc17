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


def test_composed_unless_told_otherwise() -> None:
    """biped run, bench graph, bench realtime: without --compose the three controller nodes in one process
    (both sync modes); --compose none and --compose NODES are kept as given. Without --[no-]record-in-sim
    the recorder runs in the sim's process."""
    import argparse

    from biped_bringup.runner import (
        COMPOSED_NODES,
        add_compose_argument,
        add_record_in_sim_argument,
        default_compose,
        default_record_in_sim,
    )

    p = argparse.ArgumentParser()
    add_compose_argument(p)
    add_record_in_sim_argument(p)

    def resolved(argv: list[str]) -> tuple[tuple[str, ...], bool]:
        a = p.parse_args(argv)
        return default_compose(a.compose), default_record_in_sim(a.record_in_sim)

    assert resolved([]) == (COMPOSED_NODES, True)
    assert resolved(["--compose", "none"]) == ((), True)
    assert resolved(["--compose", "--no-record-in-sim"]) == (COMPOSED_NODES, False)
    assert resolved(["--compose=estimator_node,lowlevel_node", "--record-in-sim"]) == (
        ("estimator_node", "lowlevel_node"), True)
