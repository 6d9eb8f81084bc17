"""`biped sweep`: many independent plain-loop runs of one scenario's variants on Ray, one JSON row per run.

    biped sweep SCENARIO.yaml --out DIR [--seeds A-B] [--set NODE.PARAM=V ...] [--grid NODE.PARAM=V1,V2,...]
                [--address RAY_ADDRESS] [--workers N] [--timeout S] [--touchdowns] [--serial]

The variants (biped_bringup.sweep_variants): every seed of --seeds times every point of the --grid product,
each with the --set settings; each is one `run_scenario_loop` (the same call `biped loop` makes, so a row's
metrics equal a serial run's, wall times excepted) in a Ray task of one CPU. Ray: without --address (and
without RAY_ADDRESS) a local Ray is started for the sweep with --workers CPUs (default: all of the machine)
and shut down after it; with one, the sweep is a job of that cluster and uses all its CPUs. Each worker gets
one BLAS/OpenMP thread and the driver's PYTHONPATH (runtime_env env_vars), so on a cluster every node must
have the same workspace install at the same path (see the README's Sweeps section). --serial runs the same
rows one after another in this process, without Ray.

Output, in DIR (which must not hold a runs.jsonl yet):
  runs.jsonl   one JSON object per run, appended as runs finish: run, seed, overrides ({"NODE.PARAM": value}),
               speed_mps, push_magnitude_n, push_direction_deg, every metrics.json key, passed, error (null,
               or why the run failed: an exception in the run, a crashed worker, the --timeout), host,
               node (Ray's node id), run_wall_s, run_cpu_s (s, the task's own wall and CPU time)
  sweep.json   the sweep: scenario, argv, variants, Ray resources, wall time, whether it was interrupted
  summary.md, plots/   biped_bringup.sweep_report (pass rates per variant and per speed, failures, pushes)
Ctrl-C stops the sweep: the rows finished so far stay (every row is a flushed line), the summary is written
from them, and the exit status is 130.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import socket
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml

from biped_bringup.sweep_variants import (
    SCENARIO_PARAMS,
    Variant,
    expand,
    parse_grid,
    parse_seeds,
    passed,
    variant_fields,
    variant_scenario,
)

# one thread per worker process: the runs are the parallelism (multi-threaded OpenBLAS on busy cores made the
# MPC's QP build ~4x slower, scripts/env.sh)
WORKER_ENV: dict[str, str] = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
# a row's keys that differ between two makings of the same run (timings, the host); the rest is bit for bit
WALL_TIME_KEYS = frozenset({"wall_time_s", "real_time_factor", "mpc_solve_ms", "run_wall_s", "run_cpu_s",
                            "host", "node"})
DEFAULT_TIMEOUT_S = 900.0  # s of wall time per run, counted from its submission


def run_variant(raw: Mapping[str, Any], variant: Variant, name: str = "scenario",
                touchdowns: bool = False) -> dict[str, Any]:
    """One run of the sweep (what a Ray task executes; also callable serially): the row of `variant` of the
    scenario mapping `raw`. Never raises for a failed run: its exception goes into the row's `error`."""
    from biped_bringup.loop_runner import run_scenario_loop

    t0, c0 = time.perf_counter(), time.process_time()
    row: dict[str, Any] = {"run": variant.run, "seed": variant.seed, "overrides": variant.overrides()}
    try:
        scenario, overrides = variant_scenario(raw, variant, name)
        row["seed"] = scenario.seed
        row.update(variant_fields(scenario))
        log = None
        if touchdowns:
            from biped_sim.terrain import terrain_from_dict

            from biped_bringup.touchdowns import TouchdownLog

            log = TouchdownLog(terrain_from_dict(dict(scenario.terrain) or None))
        m = run_scenario_loop(scenario, overrides=overrides, observer=log)
        row.update(m)
        row.update(passed=passed(m, scenario), error=None)
        if log is not None:
            row.update(touchdown_fields(log, m))
    except Exception as e:  # a failed run is a row (KeyboardInterrupt and SystemExit are not failures)
        row.update(passed=False, error=f"{type(e).__name__}: {e}")
    row.update(host=socket.gethostname(), node=_ray_node_id(), run_wall_s=time.perf_counter() - t0,
               run_cpu_s=time.process_time() - c0)
    return row


def _ray_node_id() -> str | None:
    """The Ray node this runs on (None outside a Ray worker)."""
    try:
        import ray

        return str(ray.get_runtime_context().get_node_id()) if ray.is_initialized() else None
    except Exception:  # not in Ray, or no runtime context: the row just has no node
        return None


def touchdown_fields(log: Any, m: Mapping[str, Any]) -> dict[str, Any]:
    """The --touchdowns columns from a biped_bringup.touchdowns.TouchdownLog: landings per kind, scuffs,
    and, when the run fell, the landings in the 0.6 s and the scuffs in the 0.1 s before the fall."""
    kinds: dict[str, int] = {}
    for td in log.touchdowns:
        kinds[td.kind] = kinds.get(td.kind, 0) + 1
    fall_t = m["fall_time_s"] if m["fell"] else None
    return {
        "touchdowns": kinds, "scuffs": len(log.scuffs),
        "landings_before_fall": None if fall_t is None else [td.kind for td in log.before(fall_t)],
        "scuffs_before_fall": None if fall_t is None else [
            {"leg": s.leg, "t": s.t, "phase": s.phase} for s in log.scuffs_before(fall_t)],
    }


def error_row(variant: Variant, error: str) -> dict[str, Any]:
    """The row of a run that returned nothing (its worker crashed, or it timed out)."""
    return {"run": variant.run, "seed": variant.seed, "overrides": variant.overrides(), "passed": False,
            "error": error}


@dataclass
class Progress:
    """The progress line on `stream`: redrawn in place on a terminal, one line per run otherwise."""

    total: int
    stream: IO[str] = field(default_factory=lambda: sys.stderr)
    done: int = 0
    passed: int = 0
    errors: int = 0
    t0: float = field(default_factory=time.monotonic)

    def update(self, row: Mapping[str, Any]) -> None:
        self.done += 1
        self.passed += bool(row.get("passed"))
        self.errors += row.get("error") is not None
        elapsed = time.monotonic() - self.t0
        eta = elapsed / self.done * (self.total - self.done)
        width = 24
        bar = "#" * round(width * self.done / self.total)
        line = (f"[{bar:<{width}}] {self.done}/{self.total} runs, passed {self.passed}/{self.done}, "
                f"errors {self.errors}, {elapsed:.0f} s, eta {eta:.0f} s")
        if self.stream.isatty():
            self.stream.write("\r" + line + ("\n" if self.done == self.total else ""))
        else:
            verdict = "error" if row.get("error") else ("pass" if row.get("passed") else "FAIL")
            ov = "".join(f" {k}={v}" for k, v in (row.get("overrides") or {}).items())
            self.stream.write(f"{line}  (run {row['run']} seed {row['seed']}{ov}: {verdict})\n")
        self.stream.flush()


@dataclass
class SweepResult:
    rows: list[dict[str, Any]]
    interrupted: bool
    wall_s: float
    resources: dict[str, Any]


def _ray_init(address: str | None, workers: int | None) -> None:
    import logging

    import ray

    env = {**WORKER_ENV, "PYTHONPATH": os.environ.get("PYTHONPATH", "")}
    common: dict[str, Any] = {"runtime_env": {"env_vars": env}, "logging_level": logging.ERROR,
                              "log_to_driver": False, "include_dashboard": False}
    address = address or os.environ.get("RAY_ADDRESS") or None
    if address:
        ray.init(address=address, **common)
    else:  # "local": a new Ray for this sweep, never one someone else started on this machine
        ray.init(address="local", num_cpus=workers or os.cpu_count() or 1, **common)


def run_sweep(raw: Mapping[str, Any], variants: Sequence[Variant], out_dir: str | Path, *,
              name: str = "scenario", address: str | None = None, workers: int | None = None,
              timeout_s: float = DEFAULT_TIMEOUT_S, touchdowns: bool = False, serial: bool = False,
              meta: Mapping[str, Any] | None = None,
              progress: Callable[[Mapping[str, Any]], None] | None = None) -> SweepResult:
    """Run every variant on Ray and write DIR/runs.jsonl, sweep.json, summary.md, plots/ (module docstring).
    Uses the Ray this process is connected to, else starts or joins one (`address`, `workers` as in the CLI)
    and shuts it down at the end; `serial`: no Ray, the runs one after another in this process (no
    timeout). A KeyboardInterrupt stops it with the rows finished so far."""
    from biped_bringup.sweep_report import write_report

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows_path = out / "runs.jsonl"
    if rows_path.exists():
        raise FileExistsError(f"{rows_path} exists: give a new --out directory")
    t0 = time.monotonic()
    rows: list[dict[str, Any]] = []
    info: dict[str, Any] = {**dict(meta or {}), "name": name, "runs": len(variants), "timeout_s": timeout_s}
    with rows_path.open("a") as f:

        def record(row: dict[str, Any]) -> None:
            f.write(json.dumps(row) + "\n")
            f.flush()
            rows.append(row)
            if progress is not None:
                progress(row)

        def started(resources: Mapping[str, Any], **more: Any) -> None:
            info.update(ray=dict(resources), **more)
            (out / "sweep.json").write_text(json.dumps(info, indent=2) + "\n")

        if serial:
            interrupted = _run_serially(raw, variants, name, touchdowns, record, started)
        else:
            interrupted = _run_on_ray(raw, variants, name, touchdowns, timeout_s, address, workers, record,
                                      started)
    wall = time.monotonic() - t0
    info.update(wall_s=wall, interrupted=interrupted, finished=len(rows))
    (out / "sweep.json").write_text(json.dumps(info, indent=2) + "\n")
    write_report(out, rows, info)
    return SweepResult(rows, interrupted, wall, info["ray"])


def _run_serially(raw: Mapping[str, Any], variants: Sequence[Variant], name: str, touchdowns: bool,
                  record: Callable[[dict[str, Any]], None], started: Callable[..., None]) -> bool:
    """The variants one after another in this process; True when interrupted."""
    started({"cpus": 1.0, "nodes": 1}, serial=True)
    try:
        for v in variants:
            record(run_variant(raw, v, name, touchdowns))
    except KeyboardInterrupt:
        return True
    return False


def _run_on_ray(raw: Mapping[str, Any], variants: Sequence[Variant], name: str, touchdowns: bool,
                timeout_s: float, address: str | None, workers: int | None,
                record: Callable[[dict[str, Any]], None], started: Callable[..., None]) -> bool:
    """The variants as Ray tasks, as many in flight as the cluster has CPUs; True when interrupted."""
    import ray

    t0 = time.monotonic()
    own = not ray.is_initialized()
    if own:
        _ray_init(address, workers)
    interrupted = False
    try:
        resources = {"cpus": ray.cluster_resources().get("CPU", 0.0),
                     "nodes": len([n for n in ray.nodes() if n.get("Alive")])}
        started(resources, ray_version=ray.__version__, ray_init_s=time.monotonic() - t0)
        task = ray.remote(num_cpus=1, max_retries=0)(run_variant)
        raw_ref = ray.put(dict(raw))
        capacity = max(1, int(resources["cpus"]))  # in flight: a task starts when it is submitted
        queue = list(variants)
        pending: dict[Any, tuple[Variant, float]] = {}
        try:
            while queue or pending:
                while queue and len(pending) < capacity:
                    v = queue.pop(0)
                    pending[task.remote(raw_ref, v, name, touchdowns)] = (v, time.monotonic())
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
                for ref in ready:
                    v, _t = pending.pop(ref)
                    try:
                        row = ray.get(ref)
                    except ray.exceptions.RayError as e:  # the worker died, or the task could not run
                        row = error_row(v, f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}")
                    record(row)
                now = time.monotonic()
                for ref, (v, t_sub) in list(pending.items()):
                    if now - t_sub > timeout_s:
                        ray.cancel(ref, force=True)
                        del pending[ref]
                        record(error_row(v, f"timeout: no result after {timeout_s:g} s"))
        except KeyboardInterrupt:
            # no ray.cancel here: a Ctrl-C in a terminal reaches the workers too (one process group), and a
            # cancel racing with a dying worker's reply aborts Ray's core worker ("Tried to complete task that
            # was not pending", seen once in tests/test_sweep.py); ray.shutdown below ends the workers
            interrupted = True
    finally:
        if own:
            ray.shutdown()
    return interrupted


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="biped sweep", description="independent plain-loop runs of a scenario's variants on Ray",
        epilog="scenario settings for --set/--grid: "
        + "; ".join(f"{k} ({v})" for k, v in SCENARIO_PARAMS.items()))
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--out", required=True,
                   help="output directory (runs.jsonl, sweep.json, summary.md, plots/)")
    p.add_argument("--seeds", metavar="A-B",
                   help="one run per seed (replaces seed and terrain.random_stairs.seed), times every grid "
                        "point")
    p.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=V",
                   help="a node parameter (config/<NODE>.yaml, as biped loop --set) or a scenario setting, "
                        "for every run (repeatable)")
    p.add_argument("--grid", action="append", default=[], metavar="NODE.PARAM=V1,V2,...",
                   help="one run per value (repeatable: the product of all --grid keys)")
    p.add_argument("--address", help="Ray cluster to run on (default: RAY_ADDRESS, else a local Ray)")
    p.add_argument("--workers", type=int, help="CPUs of the local Ray (default: all of the machine)")
    p.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, metavar="S",
                   help=f"s of wall time per run before it is a timeout row (default {DEFAULT_TIMEOUT_S:g})")
    p.add_argument("--serial", action="store_true",
                   help="no Ray: the runs one after another in this process (the serial reference; no "
                        "timeout)")
    p.add_argument("--touchdowns", action="store_true",
                   help="label every landing on stairs and the scuffs before a fall "
                        "(biped_bringup.touchdowns)")
    return p


def check_variants(raw: Mapping[str, Any], variants: Sequence[Variant], name: str) -> None:
    """Build every variant's scenario and configuration before any run: a bad --set/--grid key or value is an
    error of the command, not a sweep of failed rows (ValueError)."""
    from biped_bringup.loop_runner import controller_config

    checked: set[tuple[str, ...]] = set()
    for v in variants:
        scenario, overrides = variant_scenario(raw, v, name)
        if v.settings not in checked:
            controller_config(scenario, overrides)
            checked.add(v.settings)


def sweep_main(argv: Sequence[str]) -> int:
    """`biped sweep ...`; exit status 0 (done), 2 (bad arguments), 130 (interrupted)."""
    p = _parser()
    a = p.parse_args(list(argv))
    from biped_bringup.scenario import ScenarioError

    try:
        path = Path(a.scenario)
        raw = yaml.safe_load(path.read_text())
        if not isinstance(raw, dict):
            raise ScenarioError(f"{path}: not a mapping")
        seeds = parse_seeds(a.seeds) if a.seeds else None
        variants = expand(seeds, a.set, parse_grid(a.grid))
        name = str(raw.get("name", path.stem))
        check_variants(raw, variants, name)
        if a.workers is not None and a.workers < 1:
            raise ValueError(f"--workers {a.workers}: must be >= 1")
        if a.address and (a.workers is not None or a.serial):
            raise ValueError("--address runs on that cluster's CPUs: --workers and --serial are for this "
                             "machine")
        if not a.timeout > 0 or not math.isfinite(a.timeout):
            raise ValueError(f"--timeout {a.timeout}: must be > 0 s")
        meta = {"scenario": str(path), "argv": ["biped", "sweep", *argv], "seeds": a.seeds, "set": a.set,
                "grid": a.grid}
        bar = Progress(len(variants))
        res = run_sweep(raw, variants, a.out, name=name, address=a.address, workers=a.workers,
                        timeout_s=a.timeout, touchdowns=a.touchdowns, serial=a.serial, meta=meta,
                        progress=bar.update)
    except (OSError, yaml.YAMLError, ValueError) as e:
        print(f"biped sweep: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    n_pass = sum(bool(r.get("passed")) for r in res.rows)
    n_err = sum(r.get("error") is not None for r in res.rows)
    state = "interrupted after" if res.interrupted else "done:"
    print(f"\nbiped sweep {state} {len(res.rows)}/{len(variants)} runs, passed {n_pass}, errors {n_err}, "
          f"{res.wall_s:.1f} s on {res.resources['cpus']:g} CPUs ({res.resources['nodes']} nodes); "
          f"wrote {a.out}/runs.jsonl, summary.md", file=sys.stderr)
    return 130 if res.interrupted else 0
