"""`biped bench graph`: real-time factor, per-hop latency and CPU per tick of the node graph in lockstep,
against the DDS floor measured in the same run. No rclpy here.

1. The floor (skip with --floor-ticks 0): a bare relay chain of three rclpy processes (relay_node.py: sim ->
   "estimator" -> "low level" -> sim, a JointState and two float arrays per tick, reliable depth 10,
   rclpy's executor, no work at all) runs --floor-ticks round trips; its ticks per wall second / 1000 is the
   floor RTF, the most a lockstep graph of Python nodes can reach here. Then the same chain spinning the
   graph nodes' own loop (biped_ros.spin, "lean"): the floor of this project's nodes.
2. The graph: a :class:`runner.GraphSession` as ``biped run`` builds it (recorder, sim_node, estimator_node,
   mpc_node, lowlevel_node, with the run client publishing the scenario's stamped commands; by default, as
   biped run, the three controller nodes in one process and the recorder in the sim's: --compose none /
   --compose NODES and --no-record-in-sim change that; --no-recorder leaves the recorder out) on
   a scenario (default walk_0p5.yaml, duration --seconds). The timings come from the bag the recorder
   writes anyway: each message's MCAP publish time is its DDS source timestamp, the wall time
   (CLOCK_REALTIME) at which its publisher wrote it (:func:`bag_publish_times`), so no observer is added to
   the graph. Per tick k:
   t(state k) = when the sim published /joint_states k, t(command k) = when the low level published the
   /joint_command answering it. Per-hop latency = t(command k) - t(state k): sim -> estimator -> (mpc on
   every 30th tick) -> lowlevel. With --no-recorder there is no bag: the probe node (bench_probe_node.py)
   notes the wall time at which it received each state and command instead (it adds its own CPU and two
   readers to the graph: some 0.7 ms of CPU per tick here). RTF = sim seconds / wall seconds between the
   first state after --warmup s of sim time and the last state (start-up and discovery excluded).
   Latencies are split into MPC ticks (k % 30 == 0) and the others.

CPU per tick: every 0.2 s of wall time the benchmark reads the CPU time (user + system, all threads, all
processes of the node's process group, /proc/<pid>/stat) of every node it started, and divides the CPU spent
between the first and the last measured state by the ticks in between; the same for the main threads alone
(/proc/<pid>/task/<pid>/stat: the node's Python; the rest is Fast DDS's threads). Both phases are printed,
and the graph's RTF as a fraction of each floor's.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from biped_mpc.bench import machine_info, stats

from biped_bringup.launcher import Launcher, NodeSpec
from biped_bringup.runner import (
    GraphSession,
    RunClient,
    add_compose_argument,
    add_record_in_sim_argument,
    build_specs,
    composed_specs,
    default_compose,
    default_record_in_sim,
    recorder_in_sim,
)
from biped_bringup.scenario import load_scenario

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")  # /proc/<pid>/stat time unit (1/s)


def stat_fields(path: Path) -> list[str] | None:
    """The fields of a /proc stat file after the command name (state ppid pgrp ... utime(11) stime(12)), or
    None when the process or thread ended meanwhile."""
    try:
        return path.read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None


def process_group_cpu_s(pgid: int) -> float:
    """CPU time (s, user + system, all threads) of the live processes of process group `pgid`."""
    return process_group_cpu_split_s(pgid)[0]


def process_group_cpu_split_s(pgid: int) -> tuple[float, float]:
    """(all threads, main threads only) CPU time (s, user + system) of the live processes of process group
    `pgid`. A node's main thread runs its Python (callbacks, rclpy take/publish, the math); the other threads
    are Fast DDS's (shared-memory and UDP receive, events) and any BLAS threads."""
    total = main = 0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        fields = stat_fields(stat)
        if fields is None or int(fields[2]) != pgid:
            continue
        total += int(fields[11]) + int(fields[12])
        thread = stat_fields(stat.parent / "task" / stat.parent.name / "stat")  # tid == pid: the main thread
        if thread is not None:
            main += int(thread[11]) + int(thread[12])
    return total / CLOCK_TICKS, main / CLOCK_TICKS


class CpuSampler:
    """Samples the CPU time of named process groups every `period` s in a thread: `samples` is a list of
    (time.monotonic, {name: cpu s}) over all threads, `main_samples` the same for the main threads only."""

    def __init__(self, groups: Callable[[], dict[str, int]], period: float = 0.2) -> None:
        self.groups, self.period = groups, period
        self.samples: list[tuple[float, dict[str, float]]] = []
        self.main_samples: list[tuple[float, dict[str, float]]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            now = time.monotonic()
            split = {n: process_group_cpu_split_s(g) for n, g in self.groups().items()}
            self.samples.append((now, {n: v[0] for n, v in split.items()}))
            self.main_samples.append((now, {n: v[1] for n, v in split.items()}))
            self._stop.wait(self.period)

    def __enter__(self) -> CpuSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


def cpu_per_tick_ms(samples: Sequence[tuple[float, dict[str, float]]], t0: float, t1: float,
                    ticks: int) -> dict[str, float]:
    """Per process: CPU ms per tick between wall times t0 and t1 (s, monotonic) over `ticks` ticks, from the
    samples nearest inside that span; the key "total" sums them."""
    inside = [s for s in samples if t0 <= s[0] <= t1]
    if len(inside) < 2 or ticks < 1:
        return {}
    (a_t, a), (b_t, b) = inside[0], inside[-1]
    span_ticks = ticks * (b_t - a_t) / (t1 - t0)  # ticks in the sampled span (uniform rate)
    out = {n: round((b[n] - a.get(n, 0.0)) * 1e3 / span_ticks, 3) for n in b if n in a}
    out["total"] = round(sum(out.values()), 3)
    return out


def bag_publish_times(bag: Path, state_topic: str = "/joint_states", command_topic: str = "/joint_command",
                      clock_offset_ns: int | None = None) -> tuple[dict[int, float], dict[int, float]]:
    """({tick: t}, {tick: t}): the first publish time of each tick's state and command in the bag folder
    `bag` (tick_publish_times of those two topics)."""
    times = tick_publish_times(bag, (state_topic, command_topic), clock_offset_ns)
    return times[state_topic], times[command_topic]


def tick_publish_times(bag: Path, topics: Sequence[str], clock_offset_ns: int | None = None
                       ) -> dict[str, dict[int, float]]:
    """{topic: {tick: t}}: the first publish time of each tick's message of every topic in the bag folder
    `bag` (every closed .mcap segment; tick = the stamp at the message's start in ms: its header's, or a
    /clock's time), as time.monotonic() s of this machine: the MCAP publish time is the DDS source
    timestamp, CLOCK_REALTIME ns, shifted by `clock_offset_ns` (realtime - monotonic, ns; default: measured
    now)."""
    from mcap.reader import make_reader

    from biped_bringup.bagio import cdr_stamp_ns

    offset = time.time_ns() - time.monotonic_ns() if clock_offset_ns is None else clock_offset_ns
    out: dict[str, dict[int, float]] = {tp: {} for tp in topics}
    for seg in sorted(Path(bag).glob("*.mcap")):
        with seg.open("rb") as f:
            for _schema, channel, message in make_reader(f).iter_messages(topics=list(out)):
                ns = cdr_stamp_ns(message.data)
                if ns is None:
                    continue
                k = round(ns / 1e6)
                seen = out[channel.topic]
                t = (message.publish_time - offset) * 1e-9
                if k not in seen or t < seen[k]:
                    seen[k] = t
    return out


def graph_stats(state: dict, command: dict, warmup_s: float, mpc_period: int = 30) -> dict:
    """RTF and per-hop latency from {tick: wall time s} maps of the states and commands (the bag's publish
    times or the probe's receive times; module docstring)."""
    ts = {int(k): v for k, v in state.items()}
    tc = {int(k): v for k, v in command.items()}
    ticks = sorted(k for k in ts if k >= warmup_s * 1000)
    if len(ticks) < 2:
        raise RuntimeError(f"too few joint states after the warm-up ({len(ticks)})")
    k0, k1 = ticks[0], ticks[-1]
    rtf = (k1 - k0) * 1e-3 / (ts[k1] - ts[k0])
    lat = {k: (tc[k] - ts[k]) * 1e3 for k in ticks if k in tc and tc[k] >= ts[k]}
    all_ms = list(lat.values())
    mpc = [v for k, v in lat.items() if k % mpc_period == 0]
    other = [v for k, v in lat.items() if k % mpc_period != 0]
    out = {"rtf": round(rtf, 4), "sim_seconds_measured": round((k1 - k0) * 1e-3, 3),
           "wall_seconds_measured": round(ts[k1] - ts[k0], 3), "ticks_measured": len(ticks),
           "ticks_without_command": len(ticks) - len(lat),
           "hop_latency": stats(all_ms) if all_ms else None,
           "hop_latency_mpc_ticks": stats(mpc) if mpc else None,
           "hop_latency_other_ticks": stats(other) if other else None}
    return out


def _groups(launchers: Sequence[Launcher | None]) -> dict[str, int]:
    return {r.spec.name: r.pgid for la in launchers if la is not None for r in la.running}


def run_floor(ticks: int, out: Path, spin: str = "rclpy") -> dict:
    """The bare relay chain (module docstring, 1.) for `ticks` round trips, its nodes spinning `spin`
    ("rclpy": rclpy.spin; "lean": biped_ros.spin, the graph nodes' loop): its RTF and CPU per tick."""
    result = out / f"relay_{spin}.json"
    logs = out / f"relay_logs_{spin}"
    specs = [NodeSpec("biped_bringup", "relay_node", node_name="relay_node", label=f"relay_{role}",
                      overrides={"role": role, "ticks": ticks, "out_json": str(result.resolve()),
                                 "spin": spin},
                      on_exit="stop" if role == "source" else "fail")
             for role in ("state", "command", "source")]
    launcher = Launcher(specs, out_dir=logs)
    with CpuSampler(lambda: _groups([launcher])) as cpu:
        try:
            launcher.start()
            code = launcher.wait(timeout=60.0 + ticks * 0.02)
        finally:
            launcher.stop()
    if not result.exists():
        raise RuntimeError(f"the relay chain did not finish (exit {code}); logs in {logs}")
    r = json.loads(result.read_text())
    return {"rtf": round(r["ticks"] / r["wall_s"] / 1000.0, 4), "ticks": r["ticks"],
            "wall_s": round(r["wall_s"], 3),
            "cpu_ms_per_tick": cpu_per_tick_ms(cpu.samples, r["t0"], r["t1"], r["ticks"]),
            "cpu_main_thread_ms_per_tick": cpu_per_tick_ms(cpu.main_samples, r["t0"], r["t1"], r["ticks"])}


def _cpu_line(cpu: dict[str, float]) -> str:
    """'total 2.9 ms (sim_node 0.8, ...)' from cpu_per_tick_ms's dict."""
    if not cpu:
        return "n/a (too short to sample)"
    parts = ", ".join(f"{n} {v:.2f}" for n, v in cpu.items() if n != "total")
    return f"total {cpu['total']:.2f} ms ({parts})"


def _default_scenario() -> Path | None:
    here = Path(__file__).resolve()
    for base in [Path.cwd(), *here.parents]:
        cand = base / "src" / "biped_bringup" / "scenarios" / "walk_0p5.yaml"
        if cand.exists():
            return cand
    return None


def holds_earlier_run(prog: str, out: Path, parts: Sequence[str]) -> bool:
    """True (and says so on stderr) if the --out directory `out` already holds one of an earlier run's
    `parts`: a run that then failed would report that run's figures (bench graph, bench realtime)."""
    used = [name for name in parts if (out / name).exists()]
    if used:
        print(f"{prog}: --out {out} already holds {', '.join(used)} of an earlier run: choose a new or empty "
              "directory", file=sys.stderr)
    return bool(used)


def main(argv: Sequence[str], client: RunClient) -> int:
    """`biped bench graph [options]` (cli.py passes its ROS client); returns the exit code."""
    p = argparse.ArgumentParser(prog="biped bench graph", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    default_sc = _default_scenario()
    p.add_argument("--scenario", default=str(default_sc) if default_sc else None,
                   help="scenario YAML (default src/biped_bringup/scenarios/walk_0p5.yaml)")
    p.add_argument("--seconds", type=float, default=10.0, help="simulated seconds (the scenario's duration)")
    p.add_argument("--warmup", type=float, default=1.0, help="simulated seconds excluded at the start")
    p.add_argument("--json", help="write the results to this JSON file")
    p.add_argument("--out", help="launcher log directory (default: a temporary directory)")
    p.add_argument("--floor-ticks", type=int, default=3000,
                   help="round trips of the bare relay chain measured first (0: skip the floor)")
    p.add_argument("--no-recorder", action="store_true", help="leave the recorder out of the graph")
    p.add_argument("--sim-time", action="store_true",
                   help="start the controller nodes with use_sim_time true (a /clock subscription each; "
                        "biped run leaves it false)")
    p.add_argument("--tf-period", type=float, metavar="S",
                   help="sim_node's tf_period (s of sim time; 0: no /tf) instead of its params file's")
    p.add_argument("--foxglove", action="store_true", help="add the live view (foxglove_node), no client")
    p.add_argument("--foxglove-port", type=int, default=8765, help="its port (default 8765)")
    add_compose_argument(p)
    add_record_in_sim_argument(p)
    a = p.parse_args(argv)
    if not a.scenario:
        p.error("--scenario is required (walk_0p5.yaml not found)")
    if a.seconds <= a.warmup:
        p.error("--seconds must exceed --warmup")
    if a.record_in_sim and a.no_recorder:
        p.error("--record-in-sim needs the recorder (not --no-recorder)")
    # as biped run starts the graph: composed, recorded in the sim's process (--no-recorder: the sim alone)
    a.compose = default_compose(a.compose)
    a.record_in_sim = default_record_in_sim(a.record_in_sim) and not a.no_recorder
    sc = dataclasses.replace(load_scenario(a.scenario), duration=a.seconds)
    out = Path(a.out or tempfile.mkdtemp(prefix="bench_graph_"))
    if holds_earlier_run("bench graph", out, ("bag", "probe.json", "logs")):
        return 2
    out.mkdir(parents=True, exist_ok=True)
    floor = lean_floor = None
    if a.floor_ticks > 0:
        for spin in ("rclpy", "lean"):
            print(f"bench graph: the floor ({spin} spin), {a.floor_ticks} round trips of a bare 3-process "
                  "relay chain", flush=True)
            f = run_floor(a.floor_ticks, out, spin)
            print(f"floor ({spin} spin) RTF {f['rtf']:.3f} ({f['ticks']} ticks in {f['wall_s']:.1f} s wall), "
                  f"CPU per tick {_cpu_line(f['cpu_ms_per_tick'])}, main threads "
                  f"{_cpu_line(f['cpu_main_thread_ms_per_tick'])}", flush=True)
            floor, lean_floor = (f, lean_floor) if spin == "rclpy" else (floor, f)
    rec, graph = build_specs(sc, out, "lockstep", False, a.foxglove_port if a.foxglove else None,
                              use_sim_time=a.sim_time)
    if a.compose:
        graph = composed_specs(graph, a.compose)
    if a.tf_period is not None:
        graph[0] = dataclasses.replace(graph[0], overrides={**graph[0].overrides, "tf_period": a.tf_period})
    if a.record_in_sim:  # after the sim's own overrides above
        rec, graph = recorder_in_sim(rec, graph)
    probe_json = out / "probe.json"
    probe = NodeSpec("biped_bringup", "bench_probe_node", node_name="bench_probe", label="bench_probe",
                     overrides={"out_json": str(probe_json.resolve()), "wall_limit": 60.0 + 20.0 * a.seconds})
    first = [probe] if a.no_recorder else rec  # the observer: the probe, or the recorder's bag
    if a.no_recorder:  # the sim waits for the estimator and the probe instead of the recorder
        graph[0] = dataclasses.replace(graph[0], overrides={**graph[0].overrides,
                                                            "wait_for_nodes": "estimator_node,bench_probe"})
    composed = f", {' + '.join(a.compose)} in one process" if a.compose else ""
    composed += ", the recorder in the sim's process" if a.record_in_sim else ""
    print(f"bench graph: {sc.name} for {a.seconds} s of sim time in lockstep"
          f"{'' if a.no_recorder else ', recorder on'}{composed}; logs in {out}", flush=True)
    t0 = time.monotonic()
    # the probe (or recorder) first (it must see tick 0 onwards), then the controller, then the sim
    with GraphSession(client, first, graph[1:], graph[:1], logs=out / "logs", progress=False) as session, \
            CpuSampler(lambda: _groups([session.first, session.controller, session.sim])) as cpu:
        code = session.run(sc, timeout_s=120.0 + 20.0 * a.seconds)
    if code != 0:  # a node died or the run was stopped: its bag is partial, no figure is honest
        print(f"bench graph: the graph run failed (exit {code}); no figures; logs in {out / 'logs'}",
              file=sys.stderr)
        return 1
    if a.no_recorder:
        if not probe_json.exists():  # the probe writes its file when it is stopped
            print(f"bench graph: the probe wrote nothing (exit {code}); logs in {out}", file=sys.stderr)
            return 1
        data = json.loads(probe_json.read_text())
        state, command = data["state"], data["command"]
    else:
        state, command = bag_publish_times(out / "bag")
        if not state:
            print(f"bench graph: no /joint_states in the bag {out / 'bag'} (exit {code})", file=sys.stderr)
            return 1
    res = graph_stats(state, command, a.warmup)
    res["timings"] = "probe (receive times)" if a.no_recorder else "bag (publish times)"
    ts = {int(k): v for k, v in state.items()}
    k0 = min(k for k in ts if k >= a.warmup * 1000)
    k1 = max(ts)
    res["cpu_ms_per_tick"] = cpu_per_tick_ms(cpu.samples, ts[k0], ts[k1], k1 - k0)
    res["cpu_main_thread_ms_per_tick"] = cpu_per_tick_ms(cpu.main_samples, ts[k0], ts[k1], k1 - k0)
    res["floor"] = floor
    res["rtf_of_floor"] = round(res["rtf"] / floor["rtf"], 3) if floor else None
    res["floor_lean_spin"] = lean_floor
    res["rtf_of_lean_floor"] = round(res["rtf"] / lean_floor["rtf"], 3) if lean_floor else None
    res["recorder"] = not a.no_recorder
    res["composed"] = list(a.compose)
    res["record_in_sim"] = a.record_in_sim
    res["foxglove"] = a.foxglove
    res.update(scenario=sc.name, seconds=a.seconds, warmup_s=a.warmup, launcher_exit=code,
               wall_total_s=round(time.monotonic() - t0, 1), machine=machine_info(),
               command="biped bench graph " + " ".join(argv))
    h, hm, ho = res["hop_latency"], res["hop_latency_mpc_ticks"], res["hop_latency_other_ticks"]
    print(f"RTF {res['rtf']:.3f} over {res['sim_seconds_measured']:.1f} s of sim time "
          f"({res['wall_seconds_measured']:.1f} s wall, after {a.warmup} s warm-up)")
    if floor and lean_floor:
        print(f"graph RTF / floor RTF = {res['rtf_of_floor']:.2f} (rclpy spin), "
              f"{res['rtf_of_lean_floor']:.2f} (lean spin)")
    print(f"CPU per tick {_cpu_line(res['cpu_ms_per_tick'])}")
    print(f"  of which main threads (the nodes' Python) {_cpu_line(res['cpu_main_thread_ms_per_tick'])}")
    for name, s in (("all ticks", h), ("MPC ticks", hm), ("other ticks", ho)):
        if s:
            print(f"hop latency state->command, {name:11s}: p50 {s['p50_ms']:.3f} ms  "
                  f"p99 {s['p99_ms']:.3f} ms"
                  f"  max {s['max_ms']:.3f} ms  (n {s['n']})")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=2)
        print(f"wrote {a.json}")
    return 0 if code == 0 else 1
