"""Blind walking over random stairs within the paper's bounds, for several seeds, in the plain loop.

Usage: python scripts/random_stairs_sweep.py [VX=0.5] [SEEDS=10]   (after `source scripts/env.sh`)
Each seed: 2.4 m of stairs 0.020-0.075 m high, at most 0.055 m between neighbours (biped_sim.terrain
.random_stairs) from x = 1.0 m, walking ramped to VX m/s over 0.5-2.0 s; the run passes when it does not fall
and the trunk ends beyond the last stair (x > 3.4 m). Prints one line per seed and the pass count.
"""

import sys

from biped_bringup.loop_runner import run_scenario_loop
from biped_bringup.scenario import scenario_from_dict

vx = float(sys.argv[1]) if len(sys.argv) > 1 else 0.5
seeds = int(sys.argv[2]) if len(sys.argv) > 2 else 10
duration = 2.0 + 4.0 / vx  # s: long enough to end well past the last stair (x = 3.4 m)
passed = 0
for seed in range(seeds):
    sc = scenario_from_dict({
        "name": f"random_stairs_{seed}", "duration": round(duration, 1), "gait": "walk", "model": 3,
        "terrain": {"random_stairs": {"seed": seed, "start_x": 1.0}},
        "commands": [{"t": 0.0, "vx": 0.0}, {"t": 0.5, "vx": 0.0}, {"t": 2.0, "vx": vx}], "seed": seed})
    m = run_scenario_loop(sc)
    ok = not m["fell"] and m["distance_x_m"] > 3.4
    passed += ok
    verdict = "pass" if ok else "FAIL"
    tau = f"{m['max_abs_torque_nm']:.1f} N m ({m['torque_limit_violations']})"
    speed = f"{m['max_abs_joint_speed_radps']:.1f} rad/s ({m['joint_speed_limit_violations']})"
    print(f"seed {seed}: {verdict}  fell={m['fell']} ({m['fall_time_s']})  x={m['distance_x_m']:.2f} m"
          f"  max tau {tau}  max joint speed {speed}", flush=True)
print(f"{passed}/{seeds} seeds crossed at {vx} m/s")
