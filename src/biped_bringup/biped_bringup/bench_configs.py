"""The parameters of the benchmark nodes (relay_node, bench_probe_node), apart from bench_graph.py so that
those processes start without its imports (the MPC benchmark, the solvers, MuJoCo): the floor relay is
meant to be bare. No rclpy.
"""

from __future__ import annotations

import dataclasses

from biped_core.config import param


@dataclasses.dataclass(frozen=True)
class RelayConfig:
    """relay_node's parameters (the floor of `biped bench graph`)."""

    role: str = param("source", "", "link of the chain", choices=("source", "state", "command"))
    ticks: int = param(3000, "ticks", "round trips the source runs before it writes out_json and exits")
    out_json: str = param("", "", "source: JSON file of the measured round trips")
    spin: str = param("rclpy", "", "executor: rclpy (rclpy.spin, the issue's floor) or lean (biped_ros.spin, "
                      "the loop the graph's nodes run)", choices=("rclpy", "lean"))


@dataclasses.dataclass(frozen=True)
class ProbeConfig:
    """bench_probe_node's parameters."""

    out_json: str = param("", "", "JSON file of the first-arrival wall times, written on shutdown (required)")
    wall_limit: float = param(600.0, "s wall", "longest run, a guard against a launcher that never stops it")

    def __post_init__(self) -> None:
        if not self.out_json:
            raise ValueError("bench_probe_node: parameter out_json is required")
        if not self.wall_limit > 0:
            raise ValueError(f"bench_probe_node: wall_limit must be > 0 s, got {self.wall_limit}")


@dataclasses.dataclass(frozen=True)
class CmdLatencyConfig:
    """cmd_latency_node's parameters (the /cmd_vel latency of `biped bench realtime`)."""

    out_json: str = param("", "", "JSON file of the measured latencies, written on shutdown (required)")
    speed: float = param(0.2, "m/s", "the forward command of every other step (0 in between)")
    steps: int = param(8, "", "command steps, then the command stays")
    step_period: float = param(1.0, "s wall", "time between two command steps")
    start_delay: float = param(3.0, "s wall", "wait after the first /mpc/diagnostics before the first step")
    rate: float = param(20.0, "Hz", "/cmd_vel publishing rate (a teleop's)")
    wall_limit: float = param(600.0, "s wall", "longest run, a guard against a launcher that never stops it")

    def __post_init__(self) -> None:
        if not self.out_json:
            raise ValueError("cmd_latency_node: parameter out_json is required")
        if not (self.step_period > 0 and self.rate > 0 and self.wall_limit > 0 and self.start_delay >= 0
                and self.steps >= 1):
            raise ValueError("cmd_latency_node: step_period, rate, wall_limit > 0, start_delay >= 0 and "
                             "steps >= 1 needed")
