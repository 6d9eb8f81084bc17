"""How old may the applied command be? The plain loop with a constant command age: the torque answering the
state of tick k is applied from step k + d on (d = 0: lockstep). Prints, per d, when the robot fell (or
"no fall"). Deterministic (no wall clock): what `--sync realtime` must keep the command age under.

    python scripts/command_delay.py [--scenario src/biped_bringup/scenarios/walk_0p5.yaml] [--ages 0,4,6,8]

Run with the environment loaded (`source scripts/env.sh`) from the repository root.
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def fall_time(scenario_path: Path, age: int, seconds: float | None = None) -> float | None:
    """s of sim time at which the robot fell with every command applied `age` ticks late (None: no fall);
    zero torque until the first command arrives."""
    from biped_bringup.loop_runner import PlainLoop
    from biped_bringup.scenario import load_scenario
    from biped_core.ticks import tick_to_seconds

    sc = load_scenario(scenario_path)
    loop = PlainLoop(sc)
    pending: collections.deque[np.ndarray] = collections.deque()
    for k in range(round((seconds or sc.duration) * 1000)):
        t = tick_to_seconds(k)
        pending.append(loop.control(sc.command_at(t), sc.posture_at(t)).copy())
        if loop.advance(pending.popleft() if len(pending) > age else np.zeros(loop.sim.n)):
            return loop.t  # as biped loop reports a fall: the sim time after the step
    return None


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default=str(ROOT / "src/biped_bringup/scenarios/walk_0p5.yaml"))
    p.add_argument("--ages", default="0,2,4,6,8,10,13", help="command ages d to run, ticks (ms)")
    p.add_argument("--seconds", type=float, help="sim seconds (default: the scenario's duration)")
    a = p.parse_args(argv)
    for age in (int(x) for x in a.ages.split(",")):
        t = fall_time(Path(a.scenario), age, a.seconds)
        print(f"command age {age:3d} ticks: {'no fall' if t is None else f'fell at {t:.3f} s'}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
