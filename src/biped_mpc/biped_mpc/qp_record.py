"""Record the MPC problems of a real walk (plain loop: BipedController + the MuJoCo simulator core, no DDS).

`record_walk(n)` walks the robot through a cyclic command programme (stand, walk in place, forward 0.5 m/s,
turn, sideways, backwards, forward while turning) until `n` MPC updates have been captured, and returns
every update's MpcProblem (copied) with the live controller's own timings. A fall resets the simulator and
the controller (counted) and recording goes on. `save`/`load` keep a recording in one .npz file.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field

import numpy as np

from biped_mpc.mpc import MpcProblem

# (gait, (vx m/s, vy m/s, wz rad/s), seconds); commands are ramped linearly over RAMP_S between segments
PROGRAMME: tuple[tuple[str, tuple[float, float, float], float], ...] = (
    ("stand", (0.0, 0.0, 0.0), 2.0),
    ("walk", (0.0, 0.0, 0.0), 3.0),
    ("walk", (0.5, 0.0, 0.0), 10.0),
    ("walk", (0.3, 0.0, 0.5), 6.0),
    ("walk", (0.0, 0.2, 0.0), 6.0),
    ("walk", (0.5, 0.0, 0.0), 5.0),
    ("walk", (-0.2, 0.0, 0.0), 4.0),
    ("walk", (0.2, 0.0, -0.5), 5.0),
    ("walk", (0.0, 0.0, 0.0), 2.0),
    ("stand", (0.0, 0.0, 0.0), 3.0),
)
RAMP_S = 1.0


def single_thread_blas() -> list[str]:
    """Limit every loaded OpenBLAS to one thread (as OPENBLAS_NUM_THREADS=1 would at start-up).

    On a 2-core machine shared with simulations, OpenBLAS threading of the ~130 x 100 products of the
    condensed QP costs several times the single-thread time. Returns the libraries changed.
    """
    done = []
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
    problems: list[MpcProblem]
    live_solve_ms: np.ndarray  # the live controller's MpcResult.solve_time_ms
    live_update_ms: np.ndarray  # ... update_time_ms
    live_iterations: np.ndarray
    live_success: np.ndarray
    falls: int = 0
    sim_seconds: float = 0.0
    info: dict = field(default_factory=dict)


def command_at(t: float) -> tuple[str, np.ndarray]:
    """Gait and ramped command of the cyclic programme at time t (s) since the (re)start."""
    total = sum(seg[2] for seg in PROGRAMME)
    tc = t % total
    prev = np.asarray(PROGRAMME[-1][1], float)
    start = 0.0
    for gait, cmd, dur in PROGRAMME:
        if tc < start + dur:
            a = min(1.0, (tc - start) / RAMP_S)
            return gait, prev + a * (np.asarray(cmd, float) - prev)
        prev = np.asarray(cmd, float)
        start += dur
    return PROGRAMME[-1][0], prev


def _copy_problem(p: MpcProblem) -> MpcProblem:
    return MpcProblem(np.array(p.x0), np.array(p.x_ref), np.array(p.contact), np.array(p.r_feet),
                      np.array(p.foot_yaw), None if p.leg_jacobians is None else np.array(p.leg_jacobians),
                      float(p.yaw_avg), None if p.disturbance is None else np.array(p.disturbance))


def record_walk(n: int, progress: bool = False) -> Recording:
    """Capture `n` MPC updates from the plain loop walking the cyclic programme."""
    from biped_sim.simulator import SimConfig, Simulator

    from biped_mpc.controller import BipedController, ControllerConfig
    from biped_mpc.planner import PlannerConfig

    problems: list[MpcProblem] = []
    live: list[tuple[float, float, int, bool]] = []
    falls, sim_ticks = 0, 0

    def new_pair():
        sim = Simulator(SimConfig())
        ctl = BipedController(ControllerConfig(planner=PlannerConfig(gait="stand")))
        mpc = ctl.planner.mpc
        orig = mpc.solve

        def recording_solve(prob: MpcProblem):
            res = orig(prob)
            if len(problems) < n:
                problems.append(_copy_problem(prob))
                live.append((res.solve_time_ms, res.update_time_ms, res.iterations, res.success))
            return res

        mpc.solve = recording_solve  # instance attribute: only this controller's MPC records
        return sim, ctl

    sim, ctl = new_pair()
    tick, gait_now = 0, "stand"
    while len(problems) < n:
        t = tick * 1e-3
        gait, cmd = command_at(t)
        if gait != gait_now:
            ctl.planner.request_gait(gait, t)
            gait_now = gait
        st = sim.state()
        tau = ctl.step(tick, st.q, st.dq, st.quat, st.gyro, st.accel, cmd, (0.0, 0.0))
        sim.step(tau)
        tick += 1
        sim_ticks += 1
        if progress and tick % 30000 == 0:
            print(f"  recorded {len(problems)}/{n} MPC updates ({sim_ticks / 1000:.0f} s simulated)",
                  flush=True)
        if sim.fallen:
            falls += 1
            sim, ctl = new_pair()
            tick, gait_now = 0, "stand"
    arr = np.array(live, dtype=float).reshape(-1, 4)
    return Recording(problems, arr[:, 0], arr[:, 1], arr[:, 2].astype(int), arr[:, 3].astype(bool), falls,
                     sim_ticks * 1e-3)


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
    z = np.load(path)
    n = len(z["x0"])
    jac = z["leg_jacobians"]
    dist = z["disturbance"] if "disturbance" in z.files else np.zeros(0)
    ps = [MpcProblem(z["x0"][i], z["x_ref"][i], z["contact"][i], z["r_feet"][i], z["foot_yaw"][i],
                     jac[i] if jac.size else None, float(z["yaw_avg"][i]), dist[i] if dist.size else None)
          for i in range(n)]
    live = z["live"]
    return Recording(ps, live[:, 0], live[:, 1], live[:, 2].astype(int), live[:, 3].astype(bool),
                     int(z["falls"]), float(z["sim_seconds"]))
