"""The MPC benchmark's recording: the MPC problems of a real walk in the plain loop (`biped bench mpc`).

`record_walk(n)` runs the plain loop (`biped_bringup.loop_runner.PlainLoop`: the simulator and controller
cores, configured from config/<node>.yaml as the nodes are) through a cyclic command programme (PROGRAMME:
stand, walk in place, forward 0.5 m/s, turn, sideways, forward, backwards, forward while turning the other
way, walk in place, stand) until `n` MPC updates have been captured: each the MpcProblem the planner solved
(`LocomotionPlanner.last_problem`) with the live controller's own timings. A fall restarts the programme on a
fresh loop (counted) and recording goes on. `biped_mpc.bench` replays a recording (pure: no simulator);
`bench_mpc_main(argv)` is `biped bench mpc`, its command line with this recorder.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from biped_mpc.bench import mpc_main
from biped_mpc.mpc import MpcProblem
from biped_mpc.qp_record import Recording

from biped_bringup.loop_runner import PlainLoop
from biped_bringup.scenario import scenario_from_dict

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
PROGRAMME_S = sum(seg[2] for seg in PROGRAMME)  # s, one cycle
# what the loop takes from a scenario: flat ground, no pushes, seed 0, model 3, the Kalman filter estimator;
# the command and the gait come from the programme
SCENARIO = scenario_from_dict({"name": "bench_mpc_programme", "duration": PROGRAMME_S, "gait": "stand",
                               "model": 3})


def command_at(t: float) -> tuple[str, np.ndarray]:
    """Gait and ramped command (3,) [vx, vy m/s, wz rad/s] of the cyclic programme at time t (s) since the
    (re)start."""
    tc = t % PROGRAMME_S
    prev = np.asarray(PROGRAMME[-1][1], float)
    start = 0.0
    for gait, cmd, dur in PROGRAMME:
        if tc < start + dur:
            a = min(1.0, (tc - start) / RAMP_S)
            return gait, prev + a * (np.asarray(cmd, float) - prev)
        prev = np.asarray(cmd, float)
        start += dur
    return PROGRAMME[-1][0], prev


def record_walk(n: int, progress: bool = False, overrides: Mapping[str, Mapping[str, Any]] | None = None,
                config_dir: Path | None = None, horizon: int | None = None) -> Recording:
    """Capture `n` MPC updates from the plain loop walking the cyclic programme; `overrides` and `config_dir`
    as in `loop_runner.controller_config`; `horizon` (steps), if given, is mpc_node's MPC horizon."""
    if horizon is not None:
        overrides = {**(overrides or {})}
        overrides["mpc_node"] = {**overrides.get("mpc_node", {}), "horizon": horizon}
    problems: list[MpcProblem] = []
    live: list[tuple[float, float, int, bool]] = []  # the live MpcResult's figures of each problem
    falls, sim_ticks = 0, 0
    loop, gait_now = PlainLoop(SCENARIO, overrides, config_dir), SCENARIO.gait
    while len(problems) < n:
        gait, cmd = command_at(loop.t)
        if gait != gait_now:
            loop.request_gait(gait)
            gait_now = gait
        loop.control(cmd, (0.0, 0.0))
        if loop.mpc_tick:
            planner = loop.controller.planner
            res = planner.last_result
            assert res is not None and planner.last_problem is not None  # control() planned this tick
            problems.append(planner.last_problem)
            live.append((res.solve_time_ms, res.update_time_ms, res.iterations, res.success))
        fell = loop.advance()
        sim_ticks += 1
        if progress and loop.tick % 30000 == 0:
            print(f"  recorded {len(problems)}/{n} MPC updates ({sim_ticks / 1000:.0f} s simulated)",
                  flush=True)
        if fell:
            falls += 1
            loop, gait_now = PlainLoop(SCENARIO, overrides, config_dir), SCENARIO.gait
    arr = np.array(live, dtype=float).reshape(-1, 4)
    return Recording(problems, arr[:, 0], arr[:, 1], arr[:, 2].astype(int), arr[:, 3].astype(bool), falls,
                     sim_ticks * 1e-3)


def bench_mpc_main(argv: Sequence[str]) -> int:
    """`biped bench mpc [options]`: biped_mpc.bench's MPC benchmark, recording with `record_walk`."""
    return mpc_main(argv, record=record_walk)
