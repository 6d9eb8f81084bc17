"""The `biped` command.

  biped run SCENARIO.yaml --out DIR [--sync lockstep|realtime] [--video] [--video-size WxH] [--no-plots]
            [--foxglove [--foxglove-port 8765]] [--respawn] [--discovery localhost|subnet|env]
  biped report BAG --out DIR [--no-plots]
  biped bag-recover BAG -> biped_bringup.bagrecover:main(argv) (closes a killed recorder's open segment)
  biped validate SCENARIO.yaml... | --schema
  biped sweep SCENARIO.yaml --out DIR ... -> biped_bringup.sweep:sweep_main(argv) (plain-loop runs on Ray)
  biped teleop          -> biped_bringup.teleop_node:main(argv) (keyboard -> /cmd_vel, /gait_cmd)
  biped bench graph ... -> biped_bringup.bench_graph:main(argv, RosRunClient())
  biped bench soak ...  -> biped_bringup.soak:main(argv, RosRunClient()) (memory of a long lockstep run)
  biped bench mpc ...   -> biped_bringup.qp_recording:bench_mpc_main(argv) (records from the plain
                           loop, then biped_mpc.bench replays)
  biped launch ...      -> biped_bringup.launcher:launch_main(argv)

This file is a shell: the only ROS code is :class:`RosRunClient`, the client that publishes a scenario's
command profile on /cmd_vel_stamped (geometry_msgs/TwistStamped) and its posture on /posture_cmd_stamped
(geometry_msgs/Vector3Stamped: x = roll rad, y = pitch rad), each sample stamped with the sim time from which
it applies, every 10 ms of sim time and 1 s ahead of the sim time (runner.CMD_STEP_MS, CMD_LEAD_MS), and
watches /sim/events. It learns the sim time from the sim's own /diagnostics status (10 Hz of sim time,
stamped with its tick), not from /clock: a 1 kHz /clock reader costs the sim one more delivery every tick.
Users' own commands go to /cmd_vel and /posture_cmd, which apply when they arrive.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import threading
from collections.abc import Sequence
from typing import Any

from biped_bringup.scenario import Scenario, ScenarioError, load_scenario


class RosRunClient:
    """rclpy node in a background thread (see the module docstring). scripted=False: the scenario's command
    and posture profiles are not published (a run driven by users' /cmd_vel, e.g. `biped bench realtime`'s
    command-latency phase)."""

    def __init__(self, scripted: bool = True) -> None:
        self.scripted = scripted
        self._node: Any = None  # rclpy Node (rclpy is imported in start(), not with the module)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._t = 0.0
        self._next_cmd_ms = 0  # ms of sim time: the next stamped sample to publish
        self._fell = False
        self._done = False
        self._lock = threading.Lock()
        self._rclpy_started = False

    def start(self, scenario: Scenario) -> None:
        import rclpy
        from biped_core.ticks import seconds_to_tick, tick_to_seconds
        from biped_ros.stamps import tick_to_stamp
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import TwistStamped, Vector3Stamped
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        from biped_bringup.report import SIM_STATUS
        from biped_bringup.runner import CMD_LEAD_MS, CMD_START_MS, CMD_STEP_MS

        rclpy.init(args=None, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self._rclpy_started = True
        self._t, self._next_cmd_ms, self._fell, self._done = 0.0, 0, False, False  # a new run
        node = rclpy.create_node("biped_run_client")
        # transient local: samples published before the MPC node has matched still reach it
        scripted_qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL)
        pub_cmd = node.create_publisher(TwistStamped, "/cmd_vel_stamped", scripted_qos)
        pub_post = node.create_publisher(Vector3Stamped, "/posture_cmd_stamped", scripted_qos)
        twist, post = TwistStamped(), Vector3Stamped()

        def publish_until(until_ms: int) -> None:
            if not self.scripted:
                return
            with self._lock:
                first = self._next_cmd_ms
                last = until_ms // CMD_STEP_MS * CMD_STEP_MS
                self._next_cmd_ms = max(first, last + CMD_STEP_MS)
            for tick in range(first, last + 1, CMD_STEP_MS):  # the profile, ahead of the clock
                ts = tick_to_seconds(tick)  # the same float as the plain loop's t
                vx, vy, wz = scenario.command_at(ts)
                tick_to_stamp(tick, twist.header.stamp)
                twist.twist.linear.x, twist.twist.linear.y, twist.twist.angular.z = vx, vy, wz
                pub_cmd.publish(twist)
                post.header.stamp = twist.header.stamp
                post.vector.x, post.vector.y = scenario.posture_at(ts)
                pub_post.publish(post)

        def on_diagnostics(msg: DiagnosticArray) -> None:
            if not any(st.name == SIM_STATUS for st in msg.status):
                return  # another node's status
            t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            with self._lock:
                self._t = max(self._t, t)
            publish_until(seconds_to_tick(t) + CMD_LEAD_MS)

        publish_until(CMD_START_MS)  # before the sim runs: kept (transient local) for the MPC node

        def on_event(msg: String) -> None:
            try:
                ev = json.loads(msg.data).get("event")
            except ValueError:
                return
            if ev == "fall":
                self._fell = True
            elif ev in ("done", "divergence"):
                self._done = True

        # the sim time from the sim's /diagnostics (module docstring): the profile runs CMD_LEAD_MS ahead, so
        # 0.1 s of resolution is plenty
        node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        node.create_subscription(String, "/sim/events", on_event, QoSProfile(depth=100,
                                 reliability=ReliabilityPolicy.RELIABLE))
        self._node = node
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from biped_ros.spin import spin
        from rclpy.executors import ExternalShutdownException

        try:
            spin(self._node, until=self._stop.is_set)
        except (ExternalShutdownException, RuntimeError):
            pass

    def poll(self) -> None:
        return None

    def sim_time(self) -> float:
        with self._lock:
            return self._t

    def fell(self) -> bool:
        return self._fell

    def done(self) -> bool:
        return self._done

    def node_names(self) -> list[str]:
        return list(self._node.get_node_names()) if self._node is not None else []

    def publisher_count(self, topic: str) -> int:
        return self._node.count_publishers(topic) if self._node is not None else 0

    def close(self) -> None:
        if not self._rclpy_started:  # interrupted before rclpy.init (maybe inside its import: importing it
            return  # again would fail with "type ... is already registered"); nothing to shut down
        import rclpy

        # the spin thread must be gone before the node and rclpy: a thread still inside the C++ wait at exit
        # aborts the process ("terminate called without an active exception", exit 134), which is what an
        # interrupted run, returning right after close(), did. The wait ends within its 0.1 s timeout.
        self._stop.set()
        thread = self._thread
        if thread is not None:
            thread.join(timeout=5.0)
            self._thread = None
        if self._node is not None:
            self._node.destroy_node()
            self._node = None
        rclpy.try_shutdown()


def _video_size(text: str) -> tuple[int, int]:
    """argparse type of --video-size: 'WxH' -> (W, H) px (biped_sim.render.parse_size's checks)."""
    from biped_sim.render import parse_size

    try:
        return parse_size(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _parser() -> argparse.ArgumentParser:
    from biped_bringup.runner import add_compose_argument, add_record_in_sim_argument

    p = argparse.ArgumentParser(prog="biped", description="biped MPC: run scenarios, report bags, benchmarks")
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run a scenario on the node graph, record, measure, plot")
    r.add_argument("scenario")
    r.add_argument("--out", required=True, help="output directory (bag/, metrics.json, plots/)")
    r.add_argument("--sync", choices=("lockstep", "realtime"), default="lockstep")
    r.add_argument("--rtf", type=float, default=1.0, metavar="R",
                   help="realtime: sim seconds per wall second, in [0.01, 1] (below 1: a slowed-down "
                   "realtime for a machine too slow for real time)")
    r.add_argument("--video", action="store_true", help="also DIR/video.mp4 (headless render, 640x480)")
    r.add_argument("--video-size", type=_video_size, metavar="WxH",
                   help="size of video.mp4 in pixels, e.g. 1280x720 (implies --video)")
    r.add_argument("--no-plots", action="store_true")
    r.add_argument("--foxglove", action="store_true",
                   help="serve the live 3-D view on a Foxglove WebSocket (foxglove_node)")
    r.add_argument("--foxglove-port", type=int, default=8765, help="its port (default 8765)")
    r.add_argument("--respawn", action="store_true",
                   help="restart a controller node (estimator, mpc, lowlevel) that dies, as launch's "
                        "respawn=True does; metrics.json reports the respawns and whether the robot fell")
    r.add_argument("--discovery", choices=("localhost", "subnet", "env"), default="localhost",
                   help="DDS discovery range of the run's nodes (ROS_AUTOMATIC_DISCOVERY_RANGE): this host "
                        "only (default), the subnet, or as the environment sets it")
    add_compose_argument(r)
    add_record_in_sim_argument(r)
    rp = sub.add_parser("report", help="metrics.json and plots from a bag alone")
    rp.add_argument("bag")
    rp.add_argument("--out", required=True)
    rp.add_argument("--no-plots", action="store_true")
    lp = sub.add_parser("loop", help="run a scenario in a plain loop (same cores, no DDS; fast sweeps)")
    lp.add_argument("scenario")
    lp.add_argument("--out", help="write DIR/metrics.json")
    lp.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                    help="override a parameter of config/<NODE>.yaml for this run (repeatable), e.g. "
                         "--set mpc_node.attitude_int_limit=0.1; NODE 'shared': every node that reads it, as "
                         "config/shared.yaml (--set shared.foot_switches=false)")
    lp.add_argument("--trace-every", type=int, metavar="TICKS",
                    help="print the state, estimate, MPC status and torque every TICKS ticks (1 ms)")
    pp = sub.add_parser("params", help="every node parameter: value from the params files, default, unit")
    pp.add_argument("nodes", nargs="*", help="node names (default: all)")
    pp.add_argument("--markdown", action="store_true", help="print docs/PARAMETERS.md (all nodes, defaults)")
    pp.add_argument("--check", action="store_true",
                    help="check the params files (unknown keys, restated defaults, ...): exit 1 on a problem")
    v = sub.add_parser("validate", help="check scenario files (every bad field of every file: exit 2)")
    v.add_argument("scenarios", nargs="*")
    v.add_argument("--schema", action="store_true", help="print the scenario files' JSON Schema")
    sub.add_parser("urdf", help="print the robot's URDF, generated from the MJCF (/robot_description)")
    sub.add_parser("bench", help="benchmarks: mpc (biped_mpc.bench), graph (biped_bringup.bench_graph), "
                   "realtime (biped_bringup.bench_realtime), soak",
                   add_help=False)
    sub.add_parser("launch", help="start nodes with the launcher", add_help=False)
    sub.add_parser("teleop", help="drive /cmd_vel and /gait_cmd from the keyboard (needs a terminal)",
                   add_help=False)
    sub.add_parser("bag-recover", help="close the segment a killed recorder left open: biped bag-recover BAG",
                   add_help=False)
    sub.add_parser("sweep", help="many plain-loop runs (seeds, --set/--grid variants) on Ray: biped sweep -h",
                   add_help=False)
    return p


def _params(nodes: list[str], markdown: bool, check: bool) -> int:
    """`biped params`: the parameters each node runs with (params files over defaults)."""
    from biped_core.config import config_to_params, param_specs

    from biped_bringup import config_files as cf

    if markdown:
        print(cf.parameters_markdown(), end="")
        return 0
    if check:
        problems = cf.check_params_files()
        print("\n".join(problems) if problems else f"{cf.config_dir()}: ok")
        return 1 if problems else 0
    classes = cf.node_config_classes()
    unknown = sorted(set(nodes) - set(classes))
    if unknown:
        raise ValueError(f"no node named {unknown} ({', '.join(classes)})")
    for node in nodes or list(classes):
        values = config_to_params(cf.node_config(node))
        print(f"{node}  ({', '.join(str(p) for p in cf.params_files(node))})")
        for s in param_specs(classes[node]):
            default = list(s.default) if isinstance(s.default, tuple) else s.default
            mark = "" if values[s.name] == default else f"   (default {default!r})"
            unit = f" [{s.unit}]" if s.unit else ""
            print(f"  {s.name} = {values[s.name]!r}{unit}{mark}\n      {s.description}")
    return 0


def _validate(files: list[str], schema: bool) -> int:
    """`biped validate`: check every file, print each bad field; 2 when one is bad. --schema: JSON Schema."""
    if schema:
        import json

        from biped_bringup.scenario import scenario_json_schema

        print(json.dumps(scenario_json_schema(), indent=2))
        return 0
    if not files:
        raise ValueError("give scenario files to check (or --schema)")
    bad = 0
    for f in files:
        try:
            s = load_scenario(f)
        except ScenarioError as e:
            print(e, file=sys.stderr)
            bad += 1
            continue
        print(f"{f}: ok ({s.name}: {s.gait}, model {s.model}, {s.duration} s)")
    return 2 if bad else 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["teleop"]:  # keyboard driving (its own argument parser; exit 2 without a terminal)
        from biped_bringup.teleop_node import main as teleop

        return teleop(argv[1:])
    if argv[:2] == ["bench", "graph"]:
        from biped_bringup.bench_graph import main as bench_graph

        return bench_graph(argv[2:], RosRunClient())
    if argv[:2] == ["bench", "realtime"]:
        from biped_bringup.bench_realtime import main as bench_realtime

        return bench_realtime(argv[2:], RosRunClient(), RosRunClient(scripted=False))
    if argv[:1] == ["sweep"]:
        from biped_bringup.sweep import sweep_main

        return sweep_main(argv[1:])
    if argv[:1] == ["bag-recover"]:
        from biped_bringup.bagrecover import main as bag_recover

        return bag_recover(argv[1:])
    if argv[:2] == ["bench", "soak"]:
        from biped_bringup.soak import main as bench_soak

        return bench_soak(argv[2:], RosRunClient())
    if argv and argv[0] in ("bench", "launch"):
        bench = argv[0] == "bench"
        mod, fn = ("biped_mpc.bench", "main") if bench else ("biped_bringup.launcher", "launch_main")
        if bench and argv[1:2] == ["mpc"]:  # its recording runs the plain loop: bringup's wrapper
            mod, fn, argv = "biped_bringup.qp_recording", "bench_mpc_main", argv[1:]
        try:
            f = getattr(importlib.import_module(mod), fn)
        except (ImportError, AttributeError):
            print(f"biped {argv[0]}: {mod}.{fn} is not available yet", file=sys.stderr)
            return 2
        return int(f(argv[1:]) or 0)
    a = _parser().parse_args(argv)
    try:
        if a.cmd == "urdf":
            from biped_sim.urdf import robot_urdf

            print(robot_urdf(), end="")
            return 0
        if a.cmd == "params":
            return _params(a.nodes, a.markdown, a.check)
        if a.cmd == "validate":
            return _validate(a.scenarios, a.schema)
        if a.cmd == "report":
            from biped_bringup.report import report, summary_table

            m = report(a.bag, a.out, plots=not a.no_plots)
            print(summary_table(m))
            print(f"wrote {a.out}/metrics.json" + ("" if a.no_plots else f" and {a.out}/plots/"))
            return 0
        if a.cmd == "loop":
            import json
            from pathlib import Path

            from biped_bringup.loop_runner import parse_overrides, run_scenario_loop, trace_observer
            from biped_bringup.report import summary_table

            trace = trace_observer(a.trace_every) if a.trace_every is not None else None
            m = run_scenario_loop(load_scenario(a.scenario), overrides=parse_overrides(a.set), observer=trace)
            print(summary_table(m))
            if a.out:
                Path(a.out).mkdir(parents=True, exist_ok=True)
                (Path(a.out) / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
                print(f"wrote {a.out}/metrics.json")
            return 0
        from biped_bringup.runner import default_compose, default_record_in_sim, realtime_overrides, run

        if a.rtf != 1.0 and a.sync != "realtime":
            raise ValueError("--rtf applies to --sync realtime only")
        return run(a.scenario, a.out, RosRunClient(), sync=a.sync, video=a.video or a.video_size is not None,
                   plots=not a.no_plots, video_size=a.video_size,
                   foxglove_port=a.foxglove_port if a.foxglove else None, respawn=a.respawn,
                   discovery=a.discovery, overrides=realtime_overrides(a.rtf),
                   compose=default_compose(a.compose),
                   record_in_sim=default_record_in_sim(a.record_in_sim))
    except (ScenarioError, FileExistsError, ValueError) as e:
        print(f"biped {a.cmd}: {type(e).__name__}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
