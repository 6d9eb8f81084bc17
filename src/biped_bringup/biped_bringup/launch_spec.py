"""The node list of ``launch/biped.launch.py`` (ros2 launch), from the same specs `biped run` starts.

Pure core: no launch, launch_ros or rclpy. :func:`launch_nodes` turns runner.build_specs' NodeSpecs (the
recorder, then sim, estimator, MPC, low level; the same params files config/shared.yaml + config/<node>.yaml
and the same per-run overrides) into plain records a launch file maps 1:1 onto ``launch_ros.actions.Node``.
Only realtime: in lockstep the MPC waits for the stamped command profile that `biped run`'s own client
publishes, which a launch file has not got; under ros2 launch the commands come from /cmd_vel (e.g.
`biped teleop`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from biped_bringup.launcher import NodeSpec
from biped_bringup.runner import build_specs
from biped_bringup.scenario import load_scenario


@dataclass(frozen=True)
class LaunchNode:
    """One ``launch_ros.actions.Node``: package, executable, name; parameters: the params files in load
    order, then one mapping of overrides (ROS parameter values); stops_launch: its exit ends the launch
    (the sim, at the scenario's duration)."""

    package: str
    executable: str
    name: str
    parameters: tuple[str | dict[str, Any], ...]
    stops_launch: bool


def _node(spec: NodeSpec) -> LaunchNode:
    if spec.composed:
        raise ValueError(f"{spec.name}: a composed process has no launch_ros.actions.Node equivalent here")
    files: tuple[str, ...] = (*spec.params_files, *((spec.params_file,) if spec.params_file else ()))
    return LaunchNode(spec.package, spec.executable, spec.name, (*files, dict(spec.overrides)),
                      spec.on_exit == "stop")


def launch_nodes(scenario_path: str | Path, out_dir: str | Path) -> list[LaunchNode]:
    """The nodes of `biped run SCENARIO --out OUT --sync realtime`, recorder first (bag in OUT/bag)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rec, graph = build_specs(load_scenario(scenario_path), out, "realtime", video=False)
    return [_node(s) for s in (*rec, *graph)]
