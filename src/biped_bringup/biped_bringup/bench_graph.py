"""`biped bench graph`: real-time factor and per-hop latency of the node graph in lockstep. No rclpy here.

Runs a :class:`runner.GraphSession` as ``biped run`` builds it (sim_node, estimator_node, mpc_node,
lowlevel_node, with the run client publishing the scenario's stamped commands) on a scenario (default
walk_0p5.yaml, duration --seconds), with the probe node (bench_probe_node.py) in the recorder's place: it
starts first and is the second subscriber the sim waits for. The probe notes, per tick k, the wall time
(time.monotonic) at which it received the state k and the command answering it. Per-hop latency =
t(command k) - t(state k): sim publishes -> estimator -> (mpc on every 30th tick) -> lowlevel -> command, as
seen by one observer. RTF = sim seconds / wall seconds between the first state after --warmup s of sim time
and the last state (start-up and discovery excluded). Latencies are split into MPC ticks (k % 30 == 0) and
the others.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from biped_core.config import param
from biped_mpc.bench import machine_info, stats

from biped_bringup.launcher import NodeSpec
from biped_bringup.runner import GraphSession, RunClient, build_specs
from biped_bringup.scenario import load_scenario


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


def graph_stats(state: dict, command: dict, warmup_s: float, mpc_period: int = 30) -> dict:
    """RTF and per-hop latency from the probe's {tick: wall time s} maps (see the module docstring)."""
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


def _default_scenario() -> Path | None:
    here = Path(__file__).resolve()
    for base in [Path.cwd(), *here.parents]:
        cand = base / "src" / "biped_bringup" / "scenarios" / "walk_0p5.yaml"
        if cand.exists():
            return cand
    return None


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
    a = p.parse_args(argv)
    if not a.scenario:
        p.error("--scenario is required (walk_0p5.yaml not found)")
    if a.seconds <= a.warmup:
        p.error("--seconds must exceed --warmup")
    sc = dataclasses.replace(load_scenario(a.scenario), duration=a.seconds)
    out = Path(a.out or tempfile.mkdtemp(prefix="bench_graph_"))
    out.mkdir(parents=True, exist_ok=True)
    _, graph = build_specs(sc, out, "lockstep", False)
    probe_json = out / "probe.json"
    probe = NodeSpec("biped_bringup", "bench_probe_node", node_name="bench_probe", label="bench_probe",
                     overrides={"out_json": str(probe_json.resolve()), "wall_limit": 60.0 + 20.0 * a.seconds})
    print(f"bench graph: {sc.name} for {a.seconds} s of sim time in lockstep; logs in {out}", flush=True)
    t0 = time.monotonic()
    # the probe first (it must see tick 0 onwards), then the controller, then the sim
    with GraphSession(client, [probe], graph[1:], graph[:1], logs=out / "logs", progress=False) as session:
        code = session.run(sc, timeout_s=120.0 + 20.0 * a.seconds)
    if not probe_json.exists():  # the probe writes its file when it is stopped
        print(f"bench graph: the probe wrote nothing (exit {code}); logs in {out}", file=sys.stderr)
        return 1
    data = json.loads(probe_json.read_text())
    res = graph_stats(data["state"], data["command"], a.warmup)
    res.update(scenario=sc.name, seconds=a.seconds, warmup_s=a.warmup, launcher_exit=code,
               wall_total_s=round(time.monotonic() - t0, 1), machine=machine_info(),
               command="biped bench graph " + " ".join(argv))
    h, hm, ho = res["hop_latency"], res["hop_latency_mpc_ticks"], res["hop_latency_other_ticks"]
    print(f"RTF {res['rtf']:.3f} over {res['sim_seconds_measured']:.1f} s of sim time "
          f"({res['wall_seconds_measured']:.1f} s wall, after {a.warmup} s warm-up)")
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
