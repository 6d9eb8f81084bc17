"""A recording of MPC problems for the benchmark (biped_mpc.bench): the problems, in order, with the live
controller's timings. `save`/`load` keep one in a .npz file. The recording itself runs the plain loop with the
simulator: `biped_bringup.qp_recording.record_walk`.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from biped_core.arrays import BoolArray, FloatArray, IntArray

from biped_mpc.mpc import MpcProblem


def single_thread_blas() -> list[str]:
    """Limit every loaded OpenBLAS to one thread (as OPENBLAS_NUM_THREADS=1 would at start-up).

    On a 2-core machine shared with simulations, OpenBLAS threading of the ~130 x 100 products of the
    condensed QP costs several times the single-thread time. Returns the libraries changed.
    """
    done: list[str] = []
    try:
        with open("/proc/self/maps") as fh:
            libs = sorted({ln.split()[-1] for ln in fh
                           if "openblas" in ln.split()[-1].lower() and ".so" in ln.split()[-1]})
    except OSError:
        return done
    for path in libs:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
                     "openblas_set_num_threads64_", "openblas_set_num_threads"):
            fn = getattr(lib, name, None)
            if fn is not None:
                fn(ctypes.c_int(1))
                done.append(path)
                break
    return done


@dataclass
class Recording:
    """MPC problems in the order they were solved, with the live controller's MpcResult figures (one per
    problem) and the run's falls and simulated seconds."""

    problems: list[MpcProblem]
    live_solve_ms: FloatArray  # the live controller's MpcResult.solve_time_ms
    live_update_ms: FloatArray  # ... update_time_ms
    live_iterations: IntArray
    live_success: BoolArray
    falls: int = 0
    sim_seconds: float = 0.0
    info: dict[str, Any] = field(default_factory=dict)


def save(path: str, rec: Recording) -> None:
    ps = rec.problems
    has_j = ps[0].leg_jacobians is not None
    np.savez_compressed(
        path, x0=np.array([p.x0 for p in ps]), x_ref=np.array([p.x_ref for p in ps]),
        contact=np.array([p.contact for p in ps]), r_feet=np.array([p.r_feet for p in ps]),
        foot_yaw=np.array([p.foot_yaw for p in ps]), yaw_avg=np.array([p.yaw_avg for p in ps]),
        leg_jacobians=np.array([p.leg_jacobians for p in ps]) if has_j else np.zeros(0),
        disturbance=np.array([p.disturbance for p in ps]) if ps[0].disturbance is not None else np.zeros(0),
        live=np.c_[rec.live_solve_ms, rec.live_update_ms, rec.live_iterations, rec.live_success],
        falls=rec.falls, sim_seconds=rec.sim_seconds)


def load(path: str) -> Recording:
    with np.load(path) as npz:  # each npz[key] reads and decompresses the whole array: read each once
        z = {key: npz[key] for key in npz.files}
    n = len(z["x0"])
    jac = z["leg_jacobians"]
    dist = z["disturbance"] if "disturbance" in z else np.zeros(0)
    ps = [MpcProblem(z["x0"][i], z["x_ref"][i], z["contact"][i], z["r_feet"][i], z["foot_yaw"][i],
                     jac[i] if jac.size else None, float(z["yaw_avg"][i]), dist[i] if dist.size else None)
          for i in range(n)]
    live = z["live"]
    return Recording(ps, live[:, 0], live[:, 1], live[:, 2].astype(int), live[:, 3].astype(bool),
                     int(z["falls"]), float(z["sim_seconds"]))
