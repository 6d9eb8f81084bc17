"""Blind walking over random stairs within the paper's bounds, for several seeds, in the plain loop.

Usage (after `source scripts/env.sh`):
    python scripts/random_stairs_sweep.py [VX=0.5] [SEEDS=10] [--first N] [--set NODE.PARAM=VALUE ...]
                                          [--touchdowns]
Each seed: 2.4 m of stairs 0.020-0.075 m high, at most 0.055 m between neighbours (biped_sim.terrain
.random_stairs) from x = 1.0 m, walking ramped to VX m/s over 0.5-2.0 s; the run passes when it does not fall
and the trunk ends beyond the last stair (x > 3.4 m). Prints one line per seed and the pass count.
--set overrides a controller parameter of config/<NODE>.yaml for every seed (value parsed as YAML, e.g.
--set mpc_node.attitude_int_limit=0.1). --touchdowns classifies every landing on the stairs from ground
truth (biped_bringup.touchdowns) and prints the counts, those in the 0.6 s before each fall, and the swing
feet touching the ground mid-swing in the 0.1 s before it.
"""

import argparse
import collections

from biped_bringup.loop_runner import parse_overrides, run_scenario_loop
from biped_bringup.scenario import RANDOM_STAIRS_END_X, random_stairs_walk
from biped_bringup.touchdowns import TouchdownLog
from biped_sim.terrain import terrain_from_dict

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("vx", nargs="?", type=float, default=0.5, help="m/s, walking speed")
ap.add_argument("seeds", nargs="?", type=int, default=10, help="number of seeds")
ap.add_argument("--first", type=int, default=0, help="first seed")
ap.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE")
ap.add_argument("--touchdowns", action="store_true", help="classify the landings (ground truth)")
args = ap.parse_args()
try:
    overrides = parse_overrides(args.set)
except ValueError as e:
    ap.error(str(e))

passed = falls = falls_scuffed = scuff_count = 0
all_kinds: collections.Counter = collections.Counter()
fall_kinds: collections.Counter = collections.Counter()
for seed in range(args.first, args.first + args.seeds):
    sc = random_stairs_walk(seed, args.vx)
    log = TouchdownLog(terrain_from_dict(dict(sc.terrain))) if args.touchdowns else None
    try:
        m = run_scenario_loop(sc, overrides=overrides, observer=log)
    except ValueError as e:  # an unknown --set parameter
        ap.error(str(e))
    ok = not m["fell"] and m["distance_x_m"] > RANDOM_STAIRS_END_X
    passed += ok
    verdict = "pass" if ok else "FAIL"
    tau = f"{m['max_abs_torque_nm']:.1f} N m ({m['torque_limit_violations']})"
    speed = f"{m['max_abs_joint_speed_radps']:.1f} rad/s ({m['joint_speed_limit_violations']})"
    line = (f"seed {seed}: {verdict}  fell={m['fell']} ({m['fall_time_s']})  x={m['distance_x_m']:.2f} m"
            f"  max tau {tau}  max joint speed {speed}")
    if log is not None:
        all_kinds.update(td.kind for td in log.touchdowns)
        if m["fell"]:
            before = [td.kind for td in log.before(m["fall_time_s"])]
            fall_kinds.update(before)
            line += f"  landings before the fall: {', '.join(before) or 'none'}"
            scuffs = log.scuffs_before(m["fall_time_s"])
            falls += 1
            falls_scuffed += bool(scuffs)
            line += "; mid-swing contacts in the last 0.1 s: " + (
                ", ".join(f"{sc.leg} at {sc.t:.3f} s (phase {sc.phase:.2f})" for sc in scuffs) or "none")
        scuff_count += len(log.scuffs)
    print(line, flush=True)
print(f"{passed}/{args.seeds} seeds crossed at {args.vx} m/s")
if args.touchdowns:
    total = sum(all_kinds.values())
    print(f"landings on the stairs ({total}):",
          ", ".join(f"{k} {n} ({100 * n / total:.0f} %)" for k, n in all_kinds.most_common()))
    print("in the 0.6 s before a fall:", ", ".join(f"{k} {n}" for k, n in fall_kinds.most_common()) or "none")
    print(f"mid-swing contacts (scuffs): {scuff_count} in all; {falls_scuffed} of the {falls} falls had one "
          "in the 0.1 s before the fall")
