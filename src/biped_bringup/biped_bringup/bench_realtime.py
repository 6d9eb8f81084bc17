"""`biped bench realtime`: the node graph in realtime (`--sync realtime`) on this machine: does it keep up?

    biped bench realtime [--scenario S.yaml] [--seconds N] [--latency-steps 8] [--json F] [--out DIR]

1. The reference: the same scenario in the plain loop (= lockstep, bit for bit): its velocity tracking.
2. The realtime run, as `biped run S --sync realtime` makes it (recorder on): the sim's real-time factor and
   the age of the command it applied at each step (sim_node's command_age_*: ticks between the state a
   command answered and the step that applied it; p50/p99/max and the fraction within 2 ticks), a fall,
   the velocity tracking against the reference, and every node process's CPU (user + system, all threads,
   /proc) per sim tick and in cores, over the steady part of the run (the first 20 % of its wall time and
   the start-up before the first step left out).
3. The command latency (skip with --latency-steps 0): the graph stands in realtime with no scripted
   profile, and a separate process (cmd_latency_node, as a teleop in another terminal) steps /cmd_vel and
   times, on the wall clock, until /mpc/diagnostics shows a plan tracking the new command.

Every figure comes from this run on this machine; on a loaded machine (other jobs on the cores) realtime
fails first: the load average is printed with the results.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml
from biped_mpc.bench import machine_info, stats

from biped_bringup.bench_graph import CpuSampler, holds_earlier_run, stat_fields
from biped_bringup.launcher import NodeSpec
from biped_bringup.loop_runner import run_scenario_loop
from biped_bringup.runner import (
    GraphSession,
    RunClient,
    add_compose_argument,
    add_record_in_sim_argument,
    build_specs,
    composed_specs,
    default_compose,
    default_record_in_sim,
    realtime_overrides,
    recorder_in_sim,
    with_overrides,
)
from biped_bringup.runner import run as run_scenario
from biped_bringup.scenario import load_scenario

NODES = ("sim_node", "estimator_node", "mpc_node", "lowlevel_node", "recorder_node", "cmd_latency_node",
         "controller_container", "sim_container")
SIMS = ("sim_node", "sim_container")  # the process that steps the simulation
SCENARIOS = Path(__file__).resolve().parent / "scenarios"  # the installed copies (setup.py data_files)


def node_groups() -> dict[str, int]:
    """{node executable: process group} of the graph's node processes now running (each is the leader of
    its own group: the launcher starts it in a new session)."""
    out: dict[str, int] = {}
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            args = cmdline.read_bytes().split(b"\0")
        except OSError:
            continue
        name = next((a.rsplit(b"/", 1)[-1].decode() for a in args[:3] if b"/lib/biped_" in a), None)
        if name in NODES:
            pid = int(cmdline.parent.name)
            fields = stat_fields(cmdline.parent / "stat")
            if fields is not None and int(fields[2]) == pid:
                out[name] = pid
    return out


def steady_cpu(samples: list[tuple[float, dict[str, float]]], rtf: float, skip: float = 0.2
               ) -> dict[str, dict[str, float]]:
    """Per node: CPU ms per sim tick and cores (CPU s per wall s) between the sample at `skip` of the span
    in which the sim ran and the last sample with the sim alive; sim ticks = wall time * rtf * 1000."""
    alive = [(t, v) for t, v in samples if any(n in v for n in SIMS)]
    if len(alive) < 3 or rtf <= 0:
        return {}
    t_first, t_last = alive[0][0], alive[-1][0]
    start = next(s for s in alive if s[0] >= t_first + skip * (t_last - t_first))
    (a_t, a), (b_t, b) = start, alive[-1]
    wall = b_t - a_t
    if wall <= 0:
        return {}
    out = {n: {"ms_per_tick": round((b[n] - a[n]) * 1e3 / (wall * rtf * 1000), 3),
               "cores": round((b[n] - a[n]) / wall, 3)} for n in b if n in a}
    out["total"] = {k: round(sum(v[k] for v in out.values()), 3) for k in ("ms_per_tick", "cores")}
    return out


def _scenario_file(path: str, seconds: float | None, out: Path) -> tuple[Path, Any]:
    sc = load_scenario(path)
    if seconds is not None:
        sc = dataclasses.replace(sc, duration=seconds)
    f = out / f"{sc.name}.yaml"
    f.write_text(yaml.safe_dump(sc.to_dict(), sort_keys=False))
    return f, sc


def realtime_run(scenario_file: Path, out: Path, client: RunClient, rtf: float = 1.0,
                 compose: Sequence[str] = (), record_in_sim: bool = False) -> dict[str, Any]:
    """Phase 2 (module docstring): the metrics of `biped run --sync realtime [--rtf R] [--compose]` plus the
    CPU figures."""
    with CpuSampler(node_groups) as cpu:
        code = run_scenario(scenario_file, out, client, sync="realtime", plots=False, echo=lambda _s: None,
                            overrides=realtime_overrides(rtf), compose=compose, record_in_sim=record_in_sim)
    if not (out / "metrics.json").exists():  # the run died before its report: nothing to measure
        return {"exit_code": code or 1, "metrics": None, "cpu": None}
    m = json.loads((out / "metrics.json").read_text())
    # the sim's own pace (from its first step); the run's factor also counts the start-up and the drain
    rtf = float(m.get("sim_real_time_factor") or m.get("real_time_factor") or 0.0)
    return {"exit_code": code, "metrics": m, "cpu": steady_cpu(cpu.samples, rtf)}


def latency_run(steps: int, out: Path, client: RunClient, step_period: float = 1.0, rtf: float = 1.0,
                compose: Sequence[str] = (), record_in_sim: bool = False) -> dict[str, Any]:
    """Phase 3 (module docstring): standing in realtime, `steps` /cmd_vel steps from another process
    (compose: these nodes in one process, runner.composed_specs)."""
    sc = load_scenario(SCENARIOS / "stand.yaml")
    start_delay = 3.0
    # sim seconds for the steps' wall seconds (the sim runs rtf sim s per wall s)
    sc = dataclasses.replace(sc, duration=rtf * (start_delay + steps * step_period) + 2.0)
    rec, graph = build_specs(sc, out, "realtime", False)
    graph = composed_specs(graph, compose) if compose else graph
    if record_in_sim:
        rec, graph = recorder_in_sim(rec, graph)
    graph = [with_overrides(g, realtime_overrides(rtf)) for g in graph]
    result = out / "cmd_latency.json"
    lat = NodeSpec("biped_bringup", "cmd_latency_node", node_name="cmd_latency", label="cmd_latency",
                   overrides={"out_json": str(result.resolve()), "step_period": step_period,
                              "start_delay": start_delay, "steps": steps})
    with GraphSession(client, [*rec, lat], graph[1:], graph[:1], logs=out / "logs", progress=False,
                      echo=lambda _s: None, launcher_echo=lambda _s: None) as session:
        code = session.run(sc, timeout_s=120.0 + 20.0 * sc.duration)
    if not result.exists():
        return {"exit_code": code, "error": f"cmd_latency_node wrote nothing; logs in {out / 'logs'}"}
    r = json.loads(result.read_text())
    lat_ms = r["latencies_ms"]
    return {"exit_code": code, "steps": r["steps"], "answered": len(lat_ms), "unanswered": r["unanswered"],
            "latency_ms": stats(lat_ms) if lat_ms else None}


def main(argv: Sequence[str], client: RunClient, latency_client: RunClient | None = None) -> int:
    """`biped bench realtime [options]` (cli.py passes its ROS clients); returns the exit code."""
    p = argparse.ArgumentParser(prog="biped bench realtime", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default=str(SCENARIOS / "walk_0p5.yaml"), help="scenario (default walk_0p5)")
    p.add_argument("--seconds", type=float, help="simulated seconds (default: the scenario's duration)")
    p.add_argument("--latency-steps", type=int, default=8, help="/cmd_vel steps timed (0: skip phase 3)")
    p.add_argument("--rtf", type=float, default=1.0, help="the sim's real_time_factor (biped run --rtf)")
    p.add_argument("--json", help="write the results to this JSON file")
    p.add_argument("--out", help="output directory (default: a temporary one)")
    add_compose_argument(p)
    add_record_in_sim_argument(p)
    a = p.parse_args(argv)
    a.compose = default_compose(a.compose)  # as biped run: composed by default
    a.record_in_sim = default_record_in_sim(a.record_in_sim)  # and recorded in the sim
    out = Path(a.out or tempfile.mkdtemp(prefix="bench_realtime_"))
    if holds_earlier_run("bench realtime", out, ("run", "latency")):
        return 2
    out.mkdir(parents=True, exist_ok=True)
    f, sc = _scenario_file(a.scenario, a.seconds, out)
    load0 = os.getloadavg()
    t0 = time.monotonic()
    print(f"bench realtime: {sc.name}, {sc.duration} s; 1. the plain loop (the lockstep reference)",
          flush=True)
    ref = run_scenario_loop(sc)
    where = f"{' + '.join(a.compose)} in one process" if a.compose else "one process per node"
    where += ", the recorder in the sim's process" if a.record_in_sim else ""
    print(f"bench realtime: 2. the graph in realtime, recorder on, {where}", flush=True)
    rt = realtime_run(f, out / "run", client, a.rtf, a.compose, a.record_in_sim)
    if rt["metrics"] is None:
        print(f"bench realtime: the realtime run wrote no metrics (exit {rt['exit_code']}); logs in "
              f"{out / 'run'}", file=sys.stderr)
        return 1
    res: dict[str, Any] = {"scenario": sc.name, "seconds": sc.duration, "rtf_target": a.rtf,
                           "composed": list(a.compose), "record_in_sim": a.record_in_sim,
                           "reference_plain_loop": {
        k: ref.get(k) for k in ("fell", "vx_error_rms_mps", "vx_error_max_mps", "pitch_max_abs_deg")},
        "realtime": rt}
    m = rt["metrics"]
    if a.latency_steps > 0:
        print(f"bench realtime: 3. /cmd_vel latency, {a.latency_steps} steps from another process",
              flush=True)
        if latency_client is None:
            from biped_bringup.cli import RosRunClient

            latency_client = RosRunClient(scripted=False)
        res["cmd_vel"] = latency_run(a.latency_steps, out / "latency", latency_client, rtf=a.rtf,
                                     compose=a.compose, record_in_sim=a.record_in_sim)
    res.update(load_average_before=load0, load_average_after=os.getloadavg(), machine=machine_info(),
               wall_total_s=round(time.monotonic() - t0, 1),
               command="biped bench realtime " + " ".join(argv))
    ref_vx, rt_vx = ref.get("vx_error_rms_mps"), m.get("vx_error_rms_mps")
    print(f"load average before/after: {load0[0]:.2f} / {res['load_average_after'][0]:.2f} (2 cores: above "
          "~1, other jobs share them)")
    print(f"realtime: sim real-time factor {m.get('sim_real_time_factor') or 0:.3f} (the run's with start-up "
          f"and drain {m.get('real_time_factor') or 0:.3f}; ticks given up "
          f"{m.get('slipped_ticks')}, stepped late in bursts {m.get('late_ticks')}), fell {m.get('fell')} "
          f"(t {m.get('fall_time_s')}), exit {rt['exit_code']}")
    print(f"  command age [ticks] p50 {m.get('command_age_p50_ticks')} p99 {m.get('command_age_p99_ticks')} "
          f"max {m.get('command_age_max_ticks')}; within 2 ticks: {m.get('command_age_within_2_ticks')} "
          f"of {m.get('command_age_steps')} steps")
    diff = None if ref_vx is None or rt_vx is None else round(rt_vx - ref_vx, 4)
    res["vx_error_rms_realtime_minus_lockstep_mps"] = diff
    print(f"  vx error rms [m/s]: realtime {rt_vx}, lockstep (plain loop) {ref_vx}, difference {diff}")
    cpu = rt["cpu"]
    if cpu:
        parts = ", ".join(f"{n} {v['ms_per_tick']:.2f}" for n, v in cpu.items() if n != "total")
        print(f"  CPU per sim tick total {cpu['total']['ms_per_tick']:.2f} ms ({parts}); "
              f"{cpu['total']['cores']:.2f} cores")
    lat = res.get("cmd_vel")
    if lat is not None:
        s = lat.get("latency_ms")
        if s:
            print(f"/cmd_vel -> plan latency [ms wall]: p50 {s['p50_ms']:.1f} max {s['max_ms']:.1f} "
                  f"({lat['answered']} of {lat['steps']} steps answered)")
        else:
            print(f"/cmd_vel latency: {lat.get('error') or 'no step answered'}")
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=2))
        print(f"wrote {a.json}")
    return 0 if rt["exit_code"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:], __import__("biped_bringup.cli", fromlist=["RosRunClient"]).RosRunClient()))
