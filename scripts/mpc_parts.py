"""Where an MPC update's CPU goes: thread CPU time of each stage of ConvexMpc.solve with DAQP, over recorded
problems.

    python scripts/mpc_parts.py --load out/rec.npz          # a recording saved by `biped bench mpc --save`
    python scripts/mpc_parts.py --n 2000                    # or record 2000 updates from a walk first

It wraps the stages of biped_mpc.stance_qp.StanceQp (dynamics: B_w and the wrench maps; free_response;
gradient: f; hessian: H on the stance inputs; stance_rows: the constraint rows; solve_ldp: Cholesky, L^-1,
M = C L^-T and daqp.solve) and ConvexMpc.solve itself with timers (time.thread_time: this thread's CPU, so
a loaded machine's waits are not counted), replays the problems in order and prints each stage's p50 / p99
/ mean in us. Run with the environment loaded (`source scripts/env.sh`) from the repository root.
"""

from __future__ import annotations

import argparse
import collections
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from biped_mpc.qp_record import load, single_thread_blas

from biped_mpc import mpc, stance_qp

STAGES = ("dynamics", "free_response", "gradient", "hessian", "stance_rows", "solve_ldp")


def timed(acc: collections.defaultdict[str, list[float]], cls: type, name: str, key: str) -> None:
    """Replace cls.name by a wrapper appending its thread CPU time (us) to acc[key]."""
    f: Callable[..., Any] = getattr(cls, name)

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t = time.thread_time()
        try:
            return f(*args, **kwargs)
        finally:
            acc[key].append((time.thread_time() - t) * 1e6)

    setattr(cls, name, wrapper)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--load", help="a recording (.npz) of `biped bench mpc --save`")
    p.add_argument("--n", type=int, help="updates: the first N of the recording, or N to record (default "
                   "all of it / 2000)")
    a = p.parse_args()
    single_thread_blas()
    if a.load:
        problems = load(a.load).problems[:a.n]
    else:
        from biped_bringup.qp_recording import record_walk

        problems = record_walk(a.n or 2000).problems
    acc: collections.defaultdict[str, list[float]] = collections.defaultdict(list)
    for name in STAGES:
        timed(acc, stance_qp.StanceQp, name, name)
    timed(acc, mpc.ConvexMpc, "solve", "whole update (ConvexMpc.solve)")
    controller = mpc.ConvexMpc(mpc.MpcConfig(solver="daqp"))
    for prob in problems:
        controller.solve(prob)
    print(f"{len(problems)} MPC updates, DAQP, thread CPU per update (us); load average "
          f"{' '.join(open('/proc/loadavg').read().split()[:3])}")
    print(f"{'stage':32s} {'p50':>7s} {'p99':>7s} {'mean':>7s}")
    for key, values in acc.items():
        v = np.asarray(values[1:] or values)  # the first call sets up
        print(f"{key:32s} {np.percentile(v, 50):7.1f} {np.percentile(v, 99):7.1f} {v.mean():7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
