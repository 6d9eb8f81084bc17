"""`biped bench mpc`: QP solvers on QPs recorded from a real walk (`biped bench graph` is
biped_bringup.bench_graph: it runs the node graph).

bench mpc
    Records N MPC updates (default 10,000) from the plain loop (the simulator and controller cores,
    configured from config/*.yaml as the nodes are) walking a cyclic command programme
    (biped_bringup.qp_recording; this module only replays a biped_mpc.qp_record.Recording), then replays
    the identical problems:
    - osqp (and --solver daqp, --r-weight, --polishing variants): a fresh ConvexMpc, problems in recorded
      order, exactly as the controller runs it (OSQP set up once, then update + warm start). The QP time is
      MpcResult.solve_time_ms: OSQP's update() (new values, KKT refactorisation) plus solve(), or DAQP's
      daqp.solve(); update_time_ms (build + solve) gives the whole MPC update figures ("mpc_updates"), and
      the thread's CPU time over the same call their "cpu" figures (the wall time's tail on a loaded
      machine is the scheduler's, not the update's).
      A run with another r_weight solves another QP: its deviations are against that QP's reference, and
      max_dev_u0_vs_default_qp against the default QP's (how far the weight itself moves the wrench).
    - daqp, quadprog, clarabel through qpsolvers on the default scaled QP (H, f, C, l, u of
      ConvexMpc.qp_matrices; rows l = u as equalities, infinite sides dropped); the timed call is
      qpsolvers.solve_problem (wrapper overhead included), the problem conversion is not timed.
    Each solver's max_dev is its largest deviation over all problems and all horizon inputs from the
    reference (Clarabel, tolerances 1e-10), unscaled: N for forces, N m for moments; max_dev_u0 the same on
    the first step's inputs only (the wrench the robot applies). The reference is polished on Clarabel's
    active set (the exact KKT solution, when it checks): at 1e-10 alone it is ~0.01 N off along the QP's
    flat directions. OpenBLAS is limited to one thread first.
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
from typing import Any

import numpy as np
from biped_core.arrays import FloatArray

from biped_mpc.mpc import ConvexMpc, MpcConfig, MpcProblem
from biped_mpc.qp_record import Recording, load, save, single_thread_blas

BIG = 1e19
REFERENCE_SOLVER = "clarabel"
REFERENCE_OPTIONS: dict[str, Any] = dict(tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10,
                                         tol_ktratio=1e-8)
OTHER_SOLVERS = ("daqp", "quadprog", "clarabel")


def machine_info() -> dict[str, Any]:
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


def stats(ms: Sequence[float] | FloatArray) -> dict[str, Any]:
    a = np.asarray(ms, float)
    return {"p50_ms": round(float(np.percentile(a, 50)), 4), "p99_ms": round(float(np.percentile(a, 99)), 4),
            "max_ms": round(float(a.max()), 4), "n": int(a.size)}


def qpsolvers_problem(h: FloatArray, f: FloatArray, c: FloatArray, lo: FloatArray,
                      hi: FloatArray) -> Any:
    """The scaled QP as a qpsolvers.Problem: rows with l = u are equalities, each finite side a G row."""
    import qpsolvers
    eq = lo == hi
    up = ~eq & (hi < BIG)
    dn = ~eq & (lo > -BIG)
    g = np.vstack([c[up], -c[dn]])
    return qpsolvers.Problem(h, f, g, np.concatenate([hi[up], -lo[dn]]), c[eq], lo[eq])


def polish_on_active_set(h: FloatArray, f: FloatArray, g: FloatArray, hv: FloatArray, a: FloatArray,
                         b: FloatArray, z: FloatArray) -> FloatArray | None:
    """The exact optimum of min 1/2 z'Hz + f'z s.t. G z <= hv, A z = b from an interior-point solution z:
    for a guessed active set (the rows with slack hv - G z < tol, tol from 1e-6 up to 3e-2) the KKT system
    [H Ga' A'; Ga 0 0; A 0 0] [z; l] = [-f; hv_a; b], solved by least squares; the first guess whose result
    is feasible (1e-9) with inequality multipliers >= -1e-6 (so it satisfies the KKT conditions: the
    optimum) is returned, None if none does. An interior-point method stopped at 1e-10 keeps its iterate
    strictly inside, ~1e-2 (scaled) from weakly active rows, which on this QP's nearly flat directions
    (cond(H) ~ 3e8) leaves ~0.01 N in the inputs."""
    slack = hv - g @ z
    n, ne = z.size, a.shape[0]
    for tol in (1e-6, 1e-4, 1e-3, 1e-2, 3e-2):
        act = slack < tol
        ga = g[act]
        na = int(act.sum())
        kkt = np.zeros((n + na + ne, n + na + ne))
        kkt[:n, :n] = h
        kkt[:n, n:n + na] = ga.T
        kkt[n:n + na, :n] = ga
        kkt[:n, n + na:] = a.T
        kkt[n + na:, :n] = a
        rhs = np.concatenate([-f, hv[act], b])
        try:  # LU first (the KKT matrix is square); least squares when the active rows are dependent
            sol = np.linalg.solve(kkt, rhs)
        except np.linalg.LinAlgError:
            sol = np.linalg.lstsq(kkt, rhs, rcond=None)[0]
        if not np.all(np.isfinite(sol)):
            sol = np.linalg.lstsq(kkt, rhs, rcond=None)[0]
        zp: FloatArray = sol[:n]
        lam = sol[n:n + na]
        if np.all(g @ zp <= hv + 1e-9) and np.allclose(a @ zp, b, atol=1e-9) and np.all(lam >= -1e-6):
            return zp
    return None


def reference_solutions(mpc: ConvexMpc, problems: Sequence[MpcProblem], every: int = 1) -> np.ndarray:
    """The reference optimum of each problem's default scaled QP: Clarabel at 1e-10, then polished on its
    active set (polish_on_active_set) when that checks; NaN rows where Clarabel failed and, with every > 1,
    for all but every `every`-th problem (the deviations are then taken over that subset)."""
    import qpsolvers
    import scipy.sparse as sp
    out = np.full((len(problems), mpc.n_var), np.nan)
    for i, p in enumerate(problems):
        if i % every:
            continue
        pr = qpsolvers_problem(*mpc.qp_matrices(p))
        sparse = qpsolvers.Problem(sp.csc_matrix(pr.P), pr.q, sp.csc_matrix(pr.G), pr.h,
                                   sp.csc_matrix(pr.A), pr.b)
        sol = qpsolvers.solve_problem(sparse, solver=REFERENCE_SOLVER, **REFERENCE_OPTIONS)
        if sol.x is not None:
            polished = polish_on_active_set(0.5 * (pr.P + pr.P.T), pr.q, pr.G, pr.h, pr.A, pr.b, sol.x)
            out[i] = sol.x if polished is None else polished
    return out


def _deviation(mpc: ConvexMpc, z: np.ndarray | None, ref: np.ndarray) -> tuple[float, float]:
    if z is None or not np.all(np.isfinite(z)) or not np.all(np.isfinite(ref)):
        return float("nan"), float("nan")
    d = np.abs((z - ref) * mpc.scale)
    return float(d.max()), float(d[:mpc.nu].max())


def mpc_label(cfg: MpcConfig) -> str:
    """Name of a ConvexMpc run in the results: the solver plus any setting that differs from MpcConfig()."""
    d = MpcConfig()
    name = {"osqp": "osqp", "osqp_sparse": "osqp sparse"}.get(cfg.solver, f"{cfg.solver} in ConvexMpc")
    if cfg.horizon != d.horizon:
        name += f" k={cfg.horizon}"
    extra = []
    if cfg.r_weight != d.r_weight:
        extra.append(f"r_weight {cfg.r_weight:g}")
    if cfg.solver in ("osqp", "osqp_sparse"):
        if cfg.polishing != d.polishing:
            extra.append("polishing" if cfg.polishing else "no polishing")
        if (cfg.eps_abs, cfg.eps_rel) != (d.eps_abs, d.eps_rel):
            extra.append(f"eps {cfg.eps_abs:g}/{cfg.eps_rel:g}")
    return name + (f" ({', '.join(extra)})" if extra else "")


def bench_mpc(cfg: MpcConfig, problems: Sequence[MpcProblem], refs: np.ndarray,
              default_refs: np.ndarray | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """ConvexMpc as the controller runs it (one instance, problems in order; OSQP set up once, then update +
    warm start); returns (QP figures from MpcResult.solve_time_ms, whole-update figures from update_time_ms).
    refs: reference solutions of this cfg's QP; default_refs (if the QP differs from the default config's,
    e.g. another r_weight): those of the default QP, giving how far the changed weights move the wrench."""
    mpc = ConvexMpc(cfg)
    qp_ms, upd_ms, cpu_ms, iters, devs, dev0, dev0_def, fails = [], [], [], [], [], [], [], 0
    for i, p in enumerate(problems):
        cpu0 = time.thread_time()
        res = mpc.solve(p)
        cpu = (time.thread_time() - cpu0) * 1e3
        if i == 0:
            continue  # the set-up call is not a steady-state update
        qp_ms.append(res.solve_time_ms)
        upd_ms.append(res.update_time_ms)
        cpu_ms.append(cpu)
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
    # the same calls' CPU time (this thread): what the update costs without the waits of a shared machine,
    # whose preemptions dominate the wall-time tail under load
    upd["cpu"] = stats(cpu_ms)
    return qp, upd


def bench_qpsolvers(cfg: MpcConfig, name: str, problems: Sequence[MpcProblem],
                    refs: np.ndarray) -> dict[str, Any]:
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
                  mpc_configs: Sequence[MpcConfig] | None = None, reference_every: int = 1) -> dict[str, Any]:
    """ConvexMpc runs (mpc_configs, default [cfg]) then the qpsolvers solvers on cfg's QP. "mpc_update" is the
    first ConvexMpc run's whole-update figures, "mpc_updates" those of every run. The deviations are taken
    on every `reference_every`-th problem (the reference's cost grows fast with the horizon)."""
    import qpsolvers
    cfg = cfg or MpcConfig()
    mpc_configs = list(mpc_configs) if mpc_configs else [cfg]
    probs = rec.problems
    ref_cache: dict[float, np.ndarray] = {}

    def refs_for(c: MpcConfig) -> np.ndarray:  # the QP depends on the weights, not on the solver
        if c.r_weight not in ref_cache:
            ref_cache[c.r_weight] = reference_solutions(ConvexMpc(c), probs, reference_every)
        return ref_cache[c.r_weight]

    refs = refs_for(cfg)
    result: dict[str, Any] = {"solvers": {}, "mpc_updates": {}}
    for c in mpc_configs:
        default_refs = refs_for(MpcConfig(horizon=c.horizon)) if c.r_weight != MpcConfig().r_weight else None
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
        "reference": f"{REFERENCE_SOLVER} {REFERENCE_OPTIONS}", "reference_every": reference_every,
        "live_update_ms": stats(rec.live_update_ms) if live_ok else None,
        "live_solve_only_ms": stats(rec.live_solve_ms) if live_ok else None,
        "live_failures": int((~rec.live_success).sum()),
    }
    return result


def _fmt(v: float | None) -> str:
    return f"{v:9.4f}" if v is not None else "      n/a"


def print_table(res: dict[str, Any]) -> None:
    w = max(10, *(len(n) for n in res["solvers"]), *(len(n) + 7 for n in res.get("mpc_updates", {})))
    print(f"{'solver':{w}s} {'n':>6s} {'p50 ms':>8s} {'p99 ms':>8s} {'max ms':>8s} {'max dev':>9s} "
          f"{'dev u0':>8s} {'fail':>4s} {'iter p50/p99':>12s}")
    for name, s in res["solvers"].items():
        it = f"{s['iterations_p50']:.0f}/{s['iterations_p99']:.0f}" if "iterations_p50" in s else ""
        print(f"{name:{w}s} {s['n']:6d} {s['p50_ms']:8.3f} {s['p99_ms']:8.3f} {s['max_ms']:8.3f} "
              f"{_fmt(s['max_dev'])} {_fmt(s['max_dev_u0'])[1:]} {s['failures']:4d} {it:>12s}")
    for name, u in res.get("mpc_updates", {"": res["mpc_update"]}).items():
        print(f"{'update ' + name:{w}s} {u['n']:6d} {u['p50_ms']:8.3f} {u['p99_ms']:8.3f} {u['max_ms']:8.3f}"
              "   (ConvexMpc.solve: build + QP, wall)")
        if "cpu" in u:
            c = u["cpu"]
            print(f"{'  cpu ' + name:{w}s} {c['n']:6d} {c['p50_ms']:8.3f} {c['p99_ms']:8.3f} "
                  f"{c['max_ms']:8.3f}   (the same, thread CPU time)")
    for name, s in res["solvers"].items():
        if "max_dev_u0_vs_default_qp" in s:
            print(f"{name}: first-step wrench vs the default QP's optimum: "
                  f"max {s['max_dev_u0_vs_default_qp']:.3f}"
                  f" / p50 {s['p50_dev_u0_vs_default_qp']:.3f} (N, N m)")
    every = res.get("recording", {}).get("reference_every", 1)
    print("max dev / dev u0: largest |U - U_ref| in N and N m over the whole horizon / over the first step"
          + (f" (every {every}th problem)" if every > 1 else ""))


def mpc_main(argv: Sequence[str], record: Callable[..., Recording] | None = None) -> int:
    """`biped bench mpc`'s command line. record(n, progress=True, horizon=k or None) records n MPC updates
    (the simulator's plain loop: biped_bringup.qp_recording.record_walk); without it only --load replays."""
    p = argparse.ArgumentParser(prog="biped bench mpc", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, default=10000, help="number of MPC updates to record (default 10000)")
    p.add_argument("--json", help="write the results to this JSON file")
    p.add_argument("--save", help="also save the recorded problems to this .npz")
    p.add_argument("--load", help="replay problems from this .npz instead of recording a walk")
    p.add_argument("--solvers", default=",".join(OTHER_SOLVERS),
                   help="qpsolvers solvers, called cold on the default QP ('' for none)")
    p.add_argument("--solver", default="daqp,osqp,osqp_sparse",
                   help="ConvexMpc solver(s), comma-separated: daqp | osqp | osqp_sparse (MpcConfig.solver; "
                        "default all three, daqp first: the controller's default)")
    p.add_argument("--horizon", default="",
                   help="MPC horizon(s) in steps, comma-separated (default: the params files' horizon). Each "
                        "records its own walk with that horizon (--n updates) and replays it; the first is "
                        "the main result, a last table compares the update cost of all")
    p.add_argument("--r-weight", type=float, default=MpcConfig().r_weight,
                   help="MpcConfig.r_weight of the ConvexMpc runs (default %(default)g)")
    p.add_argument("--polishing", action="store_true",
                   help="MpcConfig.polishing (OSQP) in the ConvexMpc runs")
    p.add_argument("--reference-every", type=int, default=1,
                   help="compute the reference (and the deviations) on every K-th problem only (default 1: "
                        "all; at horizon 40 the reference costs ~1 s per problem)")
    a = p.parse_args(argv)
    if a.n < 1:
        p.error("--n must be >= 1")
    if a.reference_every < 1:
        p.error("--reference-every must be >= 1")
    if record is None and not a.load:
        p.error("recording a walk needs the simulator's plain loop: run `biped bench mpc` "
                "(biped_bringup.qp_recording), or replay one with --load")
    try:
        horizons: list[int | None] = [int(h) for h in a.horizon.split(",") if h] or [None]
        solvers = [s for s in a.solver.split(",") if s]
        for s in solvers:
            MpcConfig(solver=s)
    except ValueError as e:
        p.error(str(e))
    if a.load and len(horizons) > 1:
        p.error("--load replays one recording: give at most one --horizon")
    blas = single_thread_blas()
    warnings.filterwarnings("ignore", module="qpsolvers")
    runs: dict[int, dict[str, Any]] = {}
    for horizon in horizons:
        t0 = time.time()
        if a.load:
            rec = load(a.load)
            rec.problems = rec.problems[:a.n]
        else:
            assert record is not None  # p.error above otherwise
            print(f"recording {a.n} MPC updates from a walk (plain loop, MuJoCo"
                  f"{'' if horizon is None else f', horizon {horizon}'}) ...", flush=True)
            rec = record(a.n, progress=True, horizon=horizon)
            if a.save:
                save(a.save if len(horizons) == 1 else a.save.replace(".npz", f"_k{horizon}.npz"), rec)
        k = rec.problems[0].x_ref.shape[0]
        if horizon is not None and k != horizon:
            p.error(f"the recording's horizon is {k}, not {horizon}")
        t_rec = time.time() - t0
        print(f"{len(rec.problems)} QPs, horizon {k} ({rec.sim_seconds:.0f} s simulated, {rec.falls} falls) "
              f"in {t_rec:.0f} s; replaying ...", flush=True)
        mpc_configs = [MpcConfig(solver=s, r_weight=a.r_weight, polishing=a.polishing, horizon=k)
                       for s in solvers]
        res = run_mpc_bench(rec, cfg=MpcConfig(horizon=k), solvers=[s for s in a.solvers.split(",") if s],
                            mpc_configs=mpc_configs or None, reference_every=a.reference_every)
        res["horizon"] = k
        print_table(res)
        runs[k] = res
    res = dict(next(iter(runs.values())))
    if len(runs) > 1:
        res["horizons"] = {str(k): r for k, r in runs.items()}
        print_horizons(runs)
    res["machine"] = machine_info()
    res["machine"]["blas_single_thread"] = bool(blas)
    res["command"] = "biped bench mpc " + " ".join(argv)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=2)
        print(f"wrote {a.json}")
    return 0


def print_horizons(runs: dict[int, dict[str, Any]]) -> None:
    """One row per horizon and ConvexMpc solver: the whole update (build + QP) and its deviation."""
    print("\nthe MPC update (ConvexMpc.solve: build + QP) by horizon")
    print(f"{'horizon':>7s} {'solver':24s} {'n':>6s} {'p50 ms':>8s} {'p99 ms':>8s} {'max ms':>8s} "
          f"{'max dev':>9s} {'fail':>4s} {'cpu p50/p99':>12s}")
    for k, res in runs.items():
        for name, u in res["mpc_updates"].items():
            s = res["solvers"][name]
            cpu = f"{u['cpu']['p50_ms']:.3f}/{u['cpu']['p99_ms']:.3f}" if "cpu" in u else ""
            print(f"{k:7d} {name:24s} {u['n']:6d} {u['p50_ms']:8.3f} {u['p99_ms']:8.3f} {u['max_ms']:8.3f} "
                  f"{_fmt(s['max_dev'])} {s['failures']:4d} {cpu:>12s}")


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "bench":
        argv = argv[1:]
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: biped bench {mpc,graph,realtime,soak} [options]   (biped bench mpc --help)")
        return 0 if argv else 2
    if argv[0] == "mpc":
        return mpc_main(argv[1:])
    if argv[0] == "graph":  # it starts the node graph: the biped command (biped_bringup) runs it
        print("biped bench graph: run it as `biped bench graph` (biped_bringup.bench_graph)", file=sys.stderr)
        return 2
    print(f"biped bench: unknown benchmark {argv[0]!r} (mpc | graph)", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
