"""A controller that sees only some of the states walks as one that sees them all (realtime's case).

In `--sync realtime` on a machine that cannot keep up, the estimator takes only the newest sensor sample
(best effort, depth 1) and skips the rest: in a loaded run on the 2-core development machine it answered two
states of three. The plain loop below does the same deterministically: on one tick in three (never an MPC
tick) the controller is not called and the sim applies the last torque again, as sim_node does. Judged from
the simulator's ground truth. Before the estimator predicted over the elapsed ticks (biped_mpc.estimator,
MAX_GAP_TICKS), its position lagged by the skipped share and walk_0p5 walked at 0.63-0.67 m/s (bound below);
realtime runs of the graph showed the same.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from biped_bringup.loop_runner import PlainLoop
from biped_bringup.scenario import load_scenario
from biped_core.ticks import tick_to_seconds

WALK = Path(__file__).resolve().parents[1] / "src" / "biped_bringup" / "scenarios" / "walk_0p5.yaml"


def forward_speed(skip_every: int | None, seconds: float = 4.0) -> tuple[np.ndarray, bool]:
    """Ground-truth forward speed (m/s) per tick of walk_0p5, the controller skipping every `skip_every`-th
    non-MPC tick (None: none); and whether it fell."""
    sc = load_scenario(WALK)
    loop = PlainLoop(sc)
    ctl = loop.controller
    vx = []
    for k in range(round(seconds * 1000)):
        t = tick_to_seconds(k)
        skipped = skip_every is not None and k % ctl.n_period != 0 and k % skip_every == skip_every - 1
        if loop.mpc_tick:  # the scripted command samples: taken on MPC ticks, which are never skipped
            loop.control(sc.command_at(t), sc.posture_at(t))
        elif not skipped:
            loop.control(sc.command_at(t), sc.posture_at(t))
        if loop.advance():  # the last torque computed: held over a skipped tick
            return np.array(vx), True
        vx.append(float(loop.sim.ground_truth().linvel[0]))
    return np.array(vx), False


def test_walking_at_the_commanded_speed_with_a_third_of_the_states_skipped() -> None:
    full, fell_full = forward_speed(None)
    skipped, fell_skipped = forward_speed(3)
    assert not fell_full and not fell_skipped
    steady = slice(2000, 4000)  # 2-4 s: the command is 0.5 m/s from 1.5 s
    assert abs(full[steady].mean() - 0.5) < 0.01  # m/s, measured 0.4985
    # measured 0.4985 (0.63-0.67 when the filter stepped one tick per update)
    assert abs(skipped[steady].mean() - full[steady].mean()) < 0.03
    assert np.sqrt(np.mean((skipped[steady] - 0.5) ** 2)) < 0.03  # m/s rms, measured 0.0154 (all: 0.0150)
