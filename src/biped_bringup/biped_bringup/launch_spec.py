"""The node list of ``launch/biped.launch.py`` (ros2 launch), from the same specs `biped run` starts.

Pure core: no launch, launch_ros or rclpy. :func:`launch_nodes` turns runner.build_specs' NodeSpecs (the
recorder, then sim, estimator, MPC, low level; the same params files config/shared.yaml + config/<node>.yaml
and the same per-run overrides) into plain records a launch file maps 1:1 onto ``launch_ros.actions.Node``.
Only realtime: in lockstep the MPC waits for the stamped command profile that `biped run`'s own client
publishes, which a launch file has not got; under ros2 launch the commands come from /cmd_vel (e.g.
`biped teleop`). `compose` puts controller nodes in one process as `biped run --compose` does (biped_mpc's
controller_container): its record has no name (the container names its nodes), the node executables as
arguments and, as parameters, the params files and one overrides file with a block per node;
`record_in_sim` puts the recorder in the sim's process the same way (biped_bringup's sim_container, `biped
run --record-in-sim`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from biped_bringup.launcher import NodeSpec, parameter_files
from biped_bringup.runner import build_specs, composed_specs, recorder_in_sim
from biped_bringup.scenario import load_scenario


@dataclass(frozen=True)
class LaunchNode:
    """One ``launch_ros.actions.Node``: package, executable, name (None: a container, whose nodes keep
    their own names); arguments: the command-line arguments before --ros-args (a container's node
    executables); parameters: the params files in load order, then one mapping of overrides (ROS parameter
    values) or, for a container, an overrides file; stops_launch: its exit ends the launch (the sim, at the
    scenario's duration)."""

    package: str
    executable: str
    name: str | None
    parameters: tuple[str | dict[str, Any], ...]
    stops_launch: bool
    arguments: tuple[str, ...] = ()


def _node(spec: NodeSpec, out: Path) -> LaunchNode:
    if spec.composed:
        return LaunchNode(spec.package, spec.executable, None, tuple(parameter_files(spec, out)),
                          spec.on_exit == "stop", tuple(c.executable for c in spec.composed))
    files: tuple[str, ...] = (*spec.params_files, *((spec.params_file,) if spec.params_file else ()))
    return LaunchNode(spec.package, spec.executable, spec.name, (*files, dict(spec.overrides)),
                      spec.on_exit == "stop")


def launch_nodes(scenario_path: str | Path, out_dir: str | Path, compose: Sequence[str] = (),
                 record_in_sim: bool = False) -> list[LaunchNode]:
    """The nodes of `biped run SCENARIO --out OUT --sync realtime [--compose=NODES] [--record-in-sim]`,
    recorder first (bag in OUT/bag); `compose`: these controller nodes in one container process (none: one
    process per node); `record_in_sim`: the recorder in the sim's process (sim_container, in the sim's
    place)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rec, graph = build_specs(load_scenario(scenario_path), out, "realtime", video=False)
    if compose:
        graph = composed_specs(graph, tuple(compose))
    if record_in_sim:
        rec, graph = recorder_in_sim(rec, graph)
    return [_node(s, out) for s in (*rec, *graph)]
