"""Where a plain-loop tick's CPU goes: thread CPU time per 1 ms tick of each core's part, one scenario.

    python scripts/loop_parts.py                       # walk_0p5, its whole 10 s
    python scripts/loop_parts.py --scenario stand --seconds 2

It wraps the estimator's, the low level's and the planner's update methods and the simulator's calls with
timers (time.thread_time: the CPU of this thread, so a loaded machine's waits are not counted), runs the
scenario as `biped loop` does, and prints the wall and CPU real-time factors, then each part in us per tick
and its share. Run with the environment loaded (`source scripts/env.sh`) from the repository root. To
compare two versions, run it alternately on each (the README's table: three rounds each).
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from biped_bringup.scenario import load_scenario

from biped_bringup import loop_runner
from biped_mpc import estimator, lowlevel, planner
from biped_sim import simulator

SCENARIOS = Path(__file__).resolve().parents[1] / "src" / "biped_bringup" / "scenarios"


def timed(acc: collections.Counter[str], cls: type, name: str, key: str) -> None:
    """Replace cls.name by a wrapper adding its thread CPU time (s) to acc[key]."""
    f: Callable[..., Any] = getattr(cls, name)

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t = time.thread_time()
        try:
            return f(*args, **kwargs)
        finally:
            acc[key] += time.thread_time() - t

    setattr(cls, name, wrapper)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="walk_0p5", help="a shipped scenario's name (default walk_0p5)")
    p.add_argument("--seconds", type=float, help="sim seconds (default: the scenario's duration)")
    a = p.parse_args()
    acc: collections.Counter[str] = collections.Counter()
    for cls, name, key in ((estimator.StateEstimator, "update", "estimator"),
                           (lowlevel.LowLevelController, "step", "low level"),
                           (planner.LocomotionPlanner, "update", "planner + MPC"),
                           (simulator.Simulator, "step", "MuJoCo step"),
                           (simulator.Simulator, "state", "sim sensors"),
                           (simulator.Simulator, "ground_truth", "sim ground truth"),
                           (simulator.Simulator, "foot_contact_forces", "sim contact forces")):
        timed(acc, cls, name, key)
    sc = load_scenario(SCENARIOS / f"{a.scenario}.yaml")
    if a.seconds is not None:
        sc = dataclasses.replace(sc, duration=a.seconds)
    cpu0 = time.thread_time()
    m = loop_runner.run_scenario_loop(sc)
    cpu = time.thread_time() - cpu0
    ticks = m["sim_time_s"] * 1000
    print(f"{a.scenario}: {m['sim_time_s']:.2f} s simulated, wall real-time factor "
          f"{m['real_time_factor']:.3f}, CPU real-time factor {m['sim_time_s'] / cpu:.3f}, "
          f"{cpu / ticks * 1e6:.0f} us CPU per tick")
    for key, v in acc.most_common():
        print(f"  {key:20s} {v / ticks * 1e6:7.1f} us/tick {100 * v / cpu:5.1f} %")
    print(f"  {'the loop itself':20s} {(cpu - sum(acc.values())) / ticks * 1e6:7.1f} us/tick")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
