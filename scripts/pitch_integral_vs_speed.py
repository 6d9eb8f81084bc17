"""The pitch moment the single rigid body does not model, measured by the planner's attitude integral.

Usage (after `source scripts/env.sh`):
    python scripts/pitch_integral_vs_speed.py [SPEEDS=0.5,1.0,1.6,2.0] [--set NODE.PARAM=VALUE ...]
For each speed: a flat-ground walk in the plain loop, ramped to it over 0.5-3.0 s and held to 6 s; prints the
planner's pitch reference shift (`LocomotionPlanner.attitude_int[1]`, rad, mean and most negative over
4-6 s), whether it sits on its clamp (`mpc_node.attitude_int_limit`), and the trunk's mean pitch over the
run's second half (ground truth, deg, + nose down). Add `--set mpc_node.attitude_int_limit=0.5` to see the
shift each speed needs without the clamp.
"""

import argparse

import numpy as np
from biped_bringup.loop_runner import parse_overrides, run_scenario_loop
from biped_bringup.scenario import scenario_from_dict

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("speeds", nargs="?", default="0.5,1.0,1.6,2.0", help="m/s, comma-separated")
ap.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE")
args = ap.parse_args()
try:
    overrides = parse_overrides(args.set)
    speeds = [float(v) for v in args.speeds.split(",")]
except ValueError as e:
    ap.error(str(e))

for vx in speeds:
    scenario = scenario_from_dict({"name": f"walk_{vx}", "duration": 6.0, "gait": "walk", "model": 3,
                                   "commands": [{"t": 0.0}, {"t": 0.5}, {"t": 3.0, "vx": vx}]})
    shifts, limit = [], []

    def observe(tick, sim, ctl, shifts=shifts, limit=limit):
        if tick >= 4000 and tick % ctl.n_period == 0:
            shifts.append(ctl.planner.attitude_int[1])
            limit.append(ctl.planner.cfg.attitude_int_limit)

    m = run_scenario_loop(scenario, overrides=overrides, observer=observe)
    if not shifts:
        print(f"{vx:.2f} m/s: FELL at {m['fall_time_s']} s, before the measured window (4-6 s)", flush=True)
        continue
    s = np.array(shifts)
    on_clamp = np.mean(np.abs(s) >= np.array(limit) - 1e-9)
    print(f"{vx:.2f} m/s: pitch shift mean {s.mean():+.3f} rad, most negative {s.min():+.3f} "
          f"({100 * on_clamp:.0f} % of MPC ticks on the clamp), "
          f"trunk pitch mean {m['pitch_mean_deg']:+.1f} deg{', FELL' if m['fell'] else ''}", flush=True)
