"""ros2 launch biped_bringup biped.launch.py scenario:=PATH out:=DIR [compose:=all|none|NODE,NODE]
    [record_in_sim:=true|false]

The graph `biped run SCENARIO --out DIR --sync realtime [--compose[=NODES]]` starts (recorder, sim,
estimator, MPC, low level, with the same params files and overrides: biped_bringup.launch_spec), under ros2
launch; compose:=all (the default, as biped run's in realtime) runs the three controller nodes in one process
(biped_mpc's controller_container), compose:=estimator_node,lowlevel_node those two, compose:=none one
process per node; record_in_sim:=true (the default, as biped run's in realtime) runs the recorder in the sim's
process (biped_bringup's sim_container), false in its own. Commands come from
/cmd_vel (e.g. `biped teleop`); the launch ends when the sim exits at the scenario's duration. Needs a native
ROS 2 Jazzy with launch_ros (docker/); the PyPI-wheel workspace of `make setup` has no launch_ros.
"""

from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from biped_bringup.launch_spec import launch_nodes
from biped_bringup.runner import compose_option
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context, *args, **kwargs):
    scenario = LaunchConfiguration("scenario").perform(context)
    out = LaunchConfiguration("out").perform(context)
    compose = LaunchConfiguration("compose").perform(context)
    nodes = compose_option(compose) if compose else ()
    in_sim = LaunchConfiguration("record_in_sim").perform(context).strip().lower()
    if in_sim not in ("true", "false"):
        raise ValueError(f"record_in_sim:={in_sim!r}: true or false")
    return [Node(package=n.package, executable=n.executable, name=n.name, arguments=list(n.arguments),
                 parameters=list(n.parameters), output="screen",
                 on_exit=Shutdown() if n.stops_launch else None)
            for n in launch_nodes(scenario, out, nodes, record_in_sim=in_sim == "true")]


def generate_launch_description() -> LaunchDescription:
    share = get_package_share_directory("biped_bringup")
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value=os.path.join(share, "scenarios", "stand.yaml"),
                              description="scenario YAML (duration, gait, model, terrain, pushes, seed)"),
        DeclareLaunchArgument("out", default_value="out/launch", description="output directory (bag/)"),
        DeclareLaunchArgument("compose", default_value="all",
                              description="controller nodes in one process: all (default), none (one "
                                          "process each), or a comma list of estimator_node, mpc_node, "
                                          "lowlevel_node"),
        DeclareLaunchArgument("record_in_sim", default_value="true",
                              description="the recorder in the sim's process (true, default) or its own"),
        OpaqueFunction(function=_nodes),
    ])
