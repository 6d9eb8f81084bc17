#!/usr/bin/env bash
# Run shipped scenarios on the real lockstep node graph and collect their metrics into one table.
# Usage: scripts/run_paper_scenarios.sh [OUT_DIR] [SCENARIO_NAME ...]   (default: the paper set below)
# Writes OUT_DIR/<scenario>/{metrics.json,bag,plots} and OUT_DIR/summary.md. Needs `make setup`.
# (no `set -u`: colcon's setup.bash reads unset variables)
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
source scripts/env.sh
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-77}  # its own DDS domain: never mix with another graph
out=${1:-out/paper}
shift || true
names=("$@")
if [ ${#names[@]} -eq 0 ]; then
    names=(stand pitch10_model3 roll10_model3 pitch10_model1 roll10_model1 pitch10_model2 roll10_model2
           walk_in_place walk_0p5 ramp_fig9 sideways_0p2 diagonal turn_0p5 turn_1p0_walk_0p5 hop_in_place
           hop_forward_0p4 hop_forward_0p5 run_1p5 run_2p5 push_recovery stairs_0p5 stairs_1p0 stairs_1p6
           walk_2p0)
fi
mkdir -p "$out"
for n in "${names[@]}"; do
    echo "=== $n"
    rm -rf "${out:?}/$n"  # a run refuses to overwrite an existing bag
    biped run "src/biped_bringup/scenarios/$n.yaml" --out "$out/$n" > "$out/$n.log" 2>&1 || echo "run failed: see $out/$n.log"
done
python - "$out" "${names[@]}" <<'PY'
import json, sys, pathlib
out = pathlib.Path(sys.argv[1])
rows = ["| scenario | fell (t s) | vx err max / rms [m/s] | vy err rms | yaw-rate err rms | dist x [m] | roll/pitch max [deg] | max tau [N m] (viol.) | max speed [rad/s] (viol.) | MPC solve p50/p99 [ms] | est. vel rms err [m/s] | flight frac. |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|"]
for n in sys.argv[2:]:
    f = out / n / "metrics.json"
    if not f.exists():
        rows.append(f"| {n} | run failed | | | | | | | | | | |")
        continue
    m = json.loads(f.read_text())
    s = m["mpc_solve_ms"]
    fell = f"yes ({m['fall_time_s']:.2f})" if m["fell"] else "no"
    rows.append(f"| {n} | {fell} | {m['vx_error_max_mps']:.3f} / {m['vx_error_rms_mps']:.3f} | {m['vy_error_rms_mps']:.3f} | "
                f"{m['yaw_rate_error_rms_radps']:.3f} | {m['distance_x_m']:.2f} | {m['roll_max_abs_deg']:.1f} / {m['pitch_max_abs_deg']:.1f} | "
                f"{m['max_abs_torque_nm']:.1f} ({m['torque_limit_violations']}) | {m['max_abs_joint_speed_radps']:.1f} ({m['joint_speed_limit_violations']}) | "
                f"{s['p50']:.2f} / {s['p99']:.2f} | {m['estimator_velocity_rms_error_mps']:.3f} | {m['flight_time_fraction']:.2f} |")
(out / "summary.md").write_text("\n".join(rows) + "\n")
print("\n".join(rows))
PY
