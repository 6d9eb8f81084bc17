"""Mean forward and lateral velocity error of a scenario over its steady part, from ground truth.

    python scripts/forward_lag.py src/biped_bringup/scenarios/turn_1p0_walk_0p5.yaml --from 2.5

Runs the scenario in the plain loop (`biped loop`'s run) and averages, over the ticks with t >= FROM s (after
the command's ramp), e = v_yaw - v_cmd: the trunk's ground-truth velocity rotated into its yaw frame (m/s)
minus the command at that tick. A negative mean forward error is a lag behind the command. Run with the
environment loaded (`source scripts/env.sh`).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def steady_velocity_error(scenario_path: str, t_from: float) -> tuple[float, float, dict]:
    """(mean forward error, mean lateral error) m/s over t >= t_from s, and the run's metrics.json dict."""
    from biped_bringup.loop_runner import run_scenario_loop
    from biped_bringup.scenario import load_scenario
    from biped_mpc.state import quat_to_rot, rot_to_rpy

    scenario = load_scenario(scenario_path)
    errors: list[tuple[float, float]] = []

    def observe(tick: int, sim, _ctl) -> None:
        t = tick * 1e-3
        if t < t_from:
            return
        gt = sim.ground_truth()
        yaw = rot_to_rpy(quat_to_rot(gt.quat))[2]
        c, s = np.cos(yaw), np.sin(yaw)
        cmd = scenario.command_at(t)
        v = gt.linvel
        errors.append((c * v[0] + s * v[1] - cmd[0], -s * v[0] + c * v[1] - cmd[1]))

    metrics = run_scenario_loop(scenario, observer=observe)
    e = np.array(errors)
    return float(e[:, 0].mean()), float(e[:, 1].mean()), metrics


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--from", dest="t_from", type=float, default=2.5, help="s, start of the steady part")
    a = ap.parse_args(argv)
    fwd, lat, m = steady_velocity_error(a.scenario, a.t_from)
    print(f"{m['scenario']}: over t >= {a.t_from} s mean forward error {fwd:+.3f} m/s, lateral {lat:+.3f} "
          f"m/s (fell: {m['fell']}; vx_error_max_mps {m['vx_error_max_mps']:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
