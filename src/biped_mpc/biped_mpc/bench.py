"""Benchmarks: `biped bench mpc` (QP solvers on QPs recorded from a real walk) and `biped bench graph`.

bench mpc
    Records N MPC updates (default 10,000) from the plain loop (the simulator and controller cores,
    configured from config/*.yaml as the nodes are) walking a cyclic command programme
    (biped_bringup.qp_recording; this module only replays a biped_mpc.qp_record.Recording), then replays
    the identical problems:
    - osqp (and --solver daqp, --r-weight, --polishing variants): a fresh ConvexMpc, problems in recorded
      order, exactly as the controller runs it (OSQP set up once, then update + warm start). The QP time is
      MpcResult.solve_time_ms: OSQP's update() (new values, KKT refactorisation) plus solve(), or DAQP's
      daqp.solve(); update_time_ms (build + solve) gives the whole MPC update figures ("mpc_updates").
      A run with another r_weight solves another QP: its deviations are against that QP's reference, and
      max_dev_u0_vs_default_qp against the default QP's (how far the weight itself moves the wrench).
    - daqp, quadprog, clarabel through qpsolvers on the default scaled QP (H, f, C, l, u of
      ConvexMpc.qp_matrices; rows l = u as equalities, infinite sides dropped); the timed call is
      qpsolvers.solve_problem (wrapper overhead included), the problem conversion is not timed.
    Each solver's max_dev is its largest deviation over all problems and all horizon inputs from the
    reference (Clarabel, tolerances 1e-10), unscaled: N for forces, N m for moments; max_dev_u0 the same on
    the first step's inputs only (the wrench the robot applies). OpenBLAS is limited to one thread first.
bench graph
    Starts the real node graph in lockstep with the launcher (sim_node, estimator_node, mpc_node,
    lowlevel_node as `biped run` builds them, without the recorder) on a scenario (default walk_0p5.yaml,
    duration --seconds) plus a probe process (rclpy, started as `python -c PROBE_SOURCE`, so this module
    stays ROS-free). The probe subscribes raw to /joint_states and /joint_command and notes, per tick k (from
    the header stamp, which both carry = k ms), the wall time (time.monotonic) at which it received the
    state k and the command answering it. Per-hop latency = t(command k) - t(state k): sim publishes ->
    estimator -> (mpc on every 30th tick) -> lowlevel -> command, as seen by one observer. RTF = sim seconds
    / wall seconds between the first state after --warmup s of sim time and the last state (start-up and
    discovery excluded). Latencies are split into MPC ticks (k % 30 == 0) and the others.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from collections.abc import Callable, Sequence

import numpy as np

from biped_mpc.mpc import ConvexMpc, MpcConfig, MpcProblem
from biped_mpc.qp_record import Recording, load, save, single_thread_blas

BIG = 1e19
REFERENCE = ("clarabel", dict(tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10, tol_ktratio=1e-8))
OTHER_SOLVERS = ("daqp", "quadprog", "clarabel")


def machine_info() -> dict:
    model = ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        load_avg = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load_avg = []
    import osqp
    import qpsolvers
    return {"nproc": os.cpu_count(), "cpu": model, "python": platform.python_version(),
            "osqp": getattr(osqp, "__version__", "?"), "qpsolvers": qpsolvers.__version__,
            "loadavg_1_5_15": load_avg}


def stats(ms: Sequence[float]) -> dict:
    a = np.asarray(ms, float)
    return {"p50_ms": round(float(np.percentile(a, 50)), 4), "p99_ms": round(float(np.percentile(a, 99)), 4),
            "max_ms": round(float(a.max()), 4), "n": int(a.size)}


def qpsolvers_problem(h, f, c, lo, hi):
    """The scaled QP as a qpsolvers.Problem: rows with l = u are equalities, each finite side a G row."""
    import qpsolvers
    eq = lo == hi
    up = ~eq & (hi < BIG)
    dn = ~eq & (lo > -BIG)
    g = np.vstack([c[up], -c[dn]])
    return qpsolvers.Problem(h, f, g, np.concatenate([hi[up], -lo[dn]]), c[eq], lo[eq])


def reference_solutions(mpc: ConvexMpc, problems: Sequence[MpcProblem]) -> np.ndarray:
    import qpsolvers
    out = np.full((len(problems), mpc.n_var), np.nan)
    for i, p in enumerate(problems):
        import scipy.sparse as sp
        pr = qpsolvers_problem(*mpc.qp_matrices(p))
        pr = qpsolvers.Problem(sp.csc_matrix(pr.P), pr.q, sp.csc_matrix(pr.G), pr.h,
                               sp.csc_matrix(pr.A), pr.b)
        sol = qpsolvers.solve_problem(pr, solver=REFERENCE[0], **REFERENCE[1])
        if sol.x is not None:
            out[i] = sol.x
    return out


def _deviation(mpc: ConvexMpc, z: np.ndarray | None, ref: np.ndarray) -> tuple[float, float]:
    if z is None or not np.all(np.isfinite(z)) or not np.all(np.isfinite(ref)):
        return float("nan"), float("nan")
    d = np.abs((z - ref) * mpc.scale)
    return float(d.max()), float(d[:mpc.nu].max())


def mpc_label(cfg: MpcConfig) -> str:
    """Name of a ConvexMpc run in the results: the solver plus any setting that differs from MpcConfig()."""
    d = MpcConfig()
    name = cfg.solver if cfg.solver == "osqp" else f"{cfg.solver} in ConvexMpc"
    extra = []
    if cfg.r_weight != d.r_weight:
        extra.append(f"r_weight {cfg.r_weight:g}")
    if cfg.solver == "osqp":
        if cfg.polishing != d.polishing:
            extra.append("polishing" if cfg.polishing else "no polishing")
        if (cfg.eps_abs, cfg.eps_rel) != (d.eps_abs, d.eps_rel):
            extra.append(f"eps {cfg.eps_abs:g}/{cfg.eps_rel:g}")
    return name + (f" ({', '.join(extra)})" if extra else "")


def bench_mpc(cfg: MpcConfig, problems: Sequence[MpcProblem], refs: np.ndarray,
              default_refs: np.ndarray | None = None) -> tuple[dict, dict]:
    """ConvexMpc as the controller runs it (one instance, problems in order; OSQP set up once, then update +
    warm start); returns (QP figures from MpcResult.solve_time_ms, whole-update figures from update_time_ms).
    refs: reference solutions of this cfg's QP; default_refs (if the QP differs from the default config's,
    e.g. another r_weight): those of the default QP, giving how far the changed weights move the wrench."""
    mpc = ConvexMpc(cfg)
    qp_ms, upd_ms, iters, devs, dev0, dev0_def, fails = [], [], [], [], [], [], 0
    for i, p in enumerate(problems):
        res = mpc.solve(p)
        if i == 0:
            continue  # the set-up call is not a steady-state update
        qp_ms.append(res.solve_time_ms)
        upd_ms.append(res.update_time_ms)
        iters.append(res.iterations)
        if not res.success:
            fails += 1
            continue
        z = res.inputs.reshape(-1) / mpc.scale
        d, d0 = _deviation(mpc, z, refs[i])
        devs.append(d)
        dev0.append(d0)
        if default_refs is not None:
            dev0_def.append(_deviation(mpc, z, default_refs[i])[1])
    qp = stats(qp_ms)
    qp.update(max_dev=round(float(np.nanmax(devs)), 5) if devs else None,
              max_dev_u0=round(float(np.nanmax(dev0)), 5) if dev0 else None,
              p50_dev_u0=round(float(np.nanmedian(dev0)), 5) if dev0 else None,
              p99_dev_u0=round(float(np.nanpercentile(dev0, 99)), 5) if dev0 else None, failures=fails,
              iterations_p50=float(np.percentile(iters, 50)), iterations_p99=float(np.percentile(iters, 99)),
              iterations_max=int(np.max(iters)),
              timed="MpcResult.solve_time_ms: OSQP update()+solve() warm-started / daqp.solve(), "
                    f"MpcConfig solver={cfg.solver} r_weight={cfg.r_weight:g} eps={cfg.eps_abs:g} "
                    f"polishing={cfg.polishing}")
    if default_refs is not None and dev0_def:
        qp.update(max_dev_u0_vs_default_qp=round(float(np.nanmax(dev0_def)), 5),
                  p50_dev_u0_vs_default_qp=round(float(np.nanmedian(dev0_def)), 5))
    upd = stats(upd_ms)
    upd["timed"] = f"MpcResult.update_time_ms: ConvexMpc.solve, QP build + {cfg.solver}"
    return qp, upd


def bench_qpsolvers(cfg: MpcConfig, name: str, problems: Sequence[MpcProblem], refs: np.ndarray) -> dict:
    import qpsolvers
    mpc = ConvexMpc(cfg)
    ms, devs, dev0, fails = [], [], [], 0
    for i, p in enumerate(problems):
        prob = qpsolvers_problem(*mpc.qp_matrices(p))
        if name == "clarabel":  # it wants CSC: convert outside the timed call
            import scipy.sparse as sp
            prob = qpsolvers.Problem(sp.csc_matrix(prob.P), prob.q, sp.csc_matrix(prob.G), prob.h,
                                     sp.csc_matrix(prob.A), prob.b)
        t = time.perf_counter()
        sol = qpsolvers.solve_problem(prob, solver=name)
        ms.append((time.perf_counter() - t) * 1e3)
        if sol.x is None or not sol.found:
            fails += 1
            continue
        d, d0 = _deviation(mpc, sol.x, refs[i])
        devs.append(d)
        dev0.append(d0)
    out = stats(ms)
    out.update(max_dev=round(float(np.nanmax(devs)), 5) if devs else None,
               max_dev_u0=round(float(np.nanmax(dev0)), 5) if dev0 else None,
               p50_dev_u0=round(float(np.nanmedian(dev0)), 5) if dev0 else None, failures=fails,
               timed="qpsolvers.solve_problem, cold, default settings")
    return out


def run_mpc_bench(rec: Recording, cfg: MpcConfig | None = None,
                  solvers: Sequence[str] = OTHER_SOLVERS,
                  mpc_configs: Sequence[MpcConfig] | None = None) -> dict:
    """ConvexMpc runs (mpc_configs, default [cfg]) then the qpsolvers solvers on cfg's QP. "mpc_update" is the
    first ConvexMpc run's whole-update figures, "mpc_updates" those of every run."""
    import qpsolvers
    cfg = cfg or MpcConfig()
    mpc_configs = list(mpc_configs) if mpc_configs else [cfg]
    probs = rec.problems
    ref_cache: dict[float, np.ndarray] = {}

    def refs_for(c: MpcConfig) -> np.ndarray:  # the QP depends on the weights, not on the solver
        if c.r_weight not in ref_cache:
            ref_cache[c.r_weight] = reference_solutions(ConvexMpc(c), probs)
        return ref_cache[c.r_weight]

    refs = refs_for(cfg)
    result: dict = {"solvers": {}, "mpc_updates": {}}
    for c in mpc_configs:
        default_refs = refs_for(MpcConfig()) if c.r_weight != MpcConfig().r_weight else None
        qp, upd = bench_mpc(c, probs, refs_for(c), default_refs)
        result["solvers"][mpc_label(c)] = qp
        result["mpc_updates"][mpc_label(c)] = upd
    result["mpc_update"] = next(iter(result["mpc_updates"].values()))
    for name in solvers:
        if name in qpsolvers.available_solvers:
            result["solvers"][name] = bench_qpsolvers(cfg, name, probs, refs)
    live_ok = rec.live_update_ms.size > 0
    result["recording"] = {
        "qps": len(probs), "sim_seconds": round(rec.sim_seconds, 2), "falls": rec.falls,
        "reference": f"{REFERENCE[0]} {REFERENCE[1]}",
        "live_update_ms": stats(rec.live_update_ms) if live_ok else None,
        "live_solve_only_ms": stats(rec.live_solve_ms) if live_ok else None,
        "live_failures": int((~rec.live_success).sum()),
    }
    return result


def _fmt(v: float | None) -> str:
    return f"{v:9.4f}" if v is not None else "      n/a"


def print_table(res: dict) -> None:
    w = max(10, *(len(n) for n in res["solvers"]), *(len(n) + 7 for n in res.get("mpc_updates", {})))
    print(f"{'solver':{w}s} {'n':>6s} {'p50 ms':>8s} {'p99 ms':>8s} {'max ms':>8s} {'max dev':>9s} "
          f"{'dev u0':>8s} {'fail':>4s} {'iter p50/p99':>12s}")
    for name, s in res["solvers"].items():
        it = f"{s['iterations_p50']:.0f}/{s['iterations_p99']:.0f}" if "iterations_p50" in s else ""
        print(f"{name:{w}s} {s['n']:6d} {s['p50_ms']:8.3f} {s['p99_ms']:8.3f} {s['max_ms']:8.3f} "
              f"{_fmt(s['max_dev'])} {_fmt(s['max_dev_u0'])[1:]} {s['failures']:4d} {it:>12s}")
    for name, u in res.get("mpc_updates", {"": res["mpc_update"]}).items():
        print(f"{'update ' + name:{w}s} {u['n']:6d} {u['p50_ms']:8.3f} {u['p99_ms']:8.3f} {u['max_ms']:8.3f}"
              "   (ConvexMpc.solve: build + QP)")
    for name, s in res["solvers"].items():
        if "max_dev_u0_vs_default_qp" in s:
            print(f"{name}: first-step wrench vs the default QP's optimum: "
                  f"max {s['max_dev_u0_vs_default_qp']:.3f}"
                  f" / p50 {s['p50_dev_u0_vs_default_qp']:.3f} (N, N m)")
    print("max dev / dev u0: largest |U - U_ref| in N and N m over the whole horizon / over the first step")


def mpc_main(argv: Sequence[str], record: Callable[..., Recording] | None = None) -> int:
    """`biped bench mpc`'s command line. record(n, progress=True) records n MPC updates (the simulator's
    plain loop: biped_bringup.qp_recording.record_walk); without it only --load replays."""
    p = argparse.ArgumentParser(prog="biped bench mpc", description=__doc__.split("bench graph")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, default=10000, help="number of MPC updates to record (default 10000)")
    p.add_argument("--json", help="write the results to this JSON file")
    p.add_argument("--save", help="also save the recorded problems to this .npz")
    p.add_argument("--load", help="replay problems from this .npz instead of recording a walk")
    p.add_argument("--solvers", default=",".join(OTHER_SOLVERS),
                   help="qpsolvers solvers, called cold on the default QP ('' for none)")
    p.add_argument("--solver", default="daqp,osqp",
                   help="ConvexMpc solver(s), comma-separated: daqp | osqp (MpcConfig.solver; default both, "
                        "daqp first: the controller's default)")
    p.add_argument("--r-weight", type=float, default=MpcConfig().r_weight,
                   help="MpcConfig.r_weight of the ConvexMpc runs (default %(default)g)")
    p.add_argument("--polishing", action="store_true",
                   help="MpcConfig.polishing (OSQP) in the ConvexMpc runs")
    a = p.parse_args(argv)
    if a.n < 1:
        p.error("--n must be >= 1")
    if record is None and not a.load:
        p.error("recording a walk needs the simulator's plain loop: run `biped bench mpc` "
                "(biped_bringup.qp_recording), or replay one with --load")
    try:
        mpc_configs = [MpcConfig(solver=s, r_weight=a.r_weight, polishing=a.polishing)
                       for s in a.solver.split(",") if s]
    except ValueError as e:
        p.error(str(e))
    blas = single_thread_blas()
    warnings.filterwarnings("ignore", module="qpsolvers")
    t0 = time.time()
    if a.load:
        rec = load(a.load)
        rec.problems = rec.problems[:a.n]
    else:
        print(f"recording {a.n} MPC updates from a walk (plain loop, MuJoCo) ...", flush=True)
        rec = record(a.n, progress=True)
        if a.save:
            save(a.save, rec)
    t_rec = time.time() - t0
    print(f"{len(rec.problems)} QPs ({rec.sim_seconds:.0f} s simulated, {rec.falls} falls) in {t_rec:.0f} s; "
          "replaying ...", flush=True)
    res = run_mpc_bench(rec, solvers=[s for s in a.solvers.split(",") if s], mpc_configs=mpc_configs or None)
    res["machine"] = machine_info()
    res["machine"]["blas_single_thread"] = bool(blas)
    res["command"] = "biped bench mpc " + " ".join(argv)
    print_table(res)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=2)
        print(f"wrote {a.json}")
    return 0


PROBE_SOURCE = r"""
import json, signal, struct, sys, time
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from sensor_msgs.msg import JointState
from biped_msgs.msg import JointCommand
out, wall_limit = sys.argv[1], float(sys.argv[2])
rclpy.init()
node = Node("bench_probe")
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
st, cm = {}, {}
def tick_of(raw):
    sec, nsec = struct.unpack_from("<iI", raw, 4)
    return int(round(sec * 1000 + nsec * 1e-6))
def on_state(raw):
    k = tick_of(raw)
    if k not in st:
        st[k] = time.monotonic()
def on_cmd(raw):
    k = tick_of(raw)
    if k not in cm:
        cm[k] = time.monotonic()
node.create_subscription(JointState, "/joint_states", on_state, qos, raw=True)
node.create_subscription(JointCommand, "/joint_command", on_cmd, qos, raw=True)
stop = []
signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
signal.signal(signal.SIGINT, lambda *a: stop.append(1))
t0 = time.monotonic()
while not stop and time.monotonic() - t0 < wall_limit:  # until the launcher stops it (the sim finished)
    rclpy.spin_once(node, timeout_sec=0.1)
with open(out, "w") as fh:
    json.dump({"state": st, "command": cm}, fh)
node.destroy_node()
rclpy.try_shutdown()
"""


def graph_stats(state: dict, command: dict, warmup_s: float, mpc_period: int = 30) -> dict:
    """RTF and per-hop latency from the probe's {tick: wall time} maps (see the module docstring)."""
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


def graph_main(argv: Sequence[str]) -> int:
    import dataclasses
    import tempfile
    from pathlib import Path

    from biped_bringup.launcher import Launcher, NodeSpec
    from biped_bringup.runner import build_specs
    from biped_bringup.scenario import load_scenario

    p = argparse.ArgumentParser(prog="biped bench graph", description=__doc__.split("bench graph")[-1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    here = Path(__file__).resolve()
    default_sc = None
    for base in [Path.cwd(), *here.parents]:
        cand = base / "src" / "biped_bringup" / "scenarios" / "walk_0p5.yaml"
        if cand.exists():
            default_sc = cand
            break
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
    probe = NodeSpec("biped_mpc", "bench_probe", cmd=(sys.executable, "-c", PROBE_SOURCE, str(probe_json),
                                                      str(60.0 + 20.0 * a.seconds)), label="bench_probe")
    specs = [probe, *graph]  # the probe first: it must see tick 0 onwards
    print(f"bench graph: {sc.name} for {a.seconds} s of sim time in lockstep; logs in {out}", flush=True)
    t0 = time.monotonic()
    with Launcher(specs, out_dir=out / "logs") as la:
        code = la.wait(timeout=120.0 + 20.0 * a.seconds)
    # the probe writes its file on SIGTERM; give it a moment if the launcher stopped it
    for _ in range(50):
        if probe_json.exists():
            break
        time.sleep(0.1)
    if not probe_json.exists():
        print(f"bench graph: the probe wrote nothing (launcher exit {code}); logs in {out}", file=sys.stderr)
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


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "bench":
        argv = argv[1:]
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: biped bench {mpc,graph} [options]   (biped bench mpc --help)")
        return 0 if argv else 2
    if argv[0] == "mpc":
        return mpc_main(argv[1:])
    if argv[0] == "graph":
        return graph_main(argv[1:])
    print(f"biped bench: unknown benchmark {argv[0]!r} (mpc | graph)", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
