"""Where a lockstep tick's wall time goes, from a bag alone: the gaps between the publishes of one tick.

    biped bench graph --floor-ticks 0 --seconds 6 --out OUT      # or any lockstep `biped run`'s bag
    python scripts/lockstep_timeline.py OUT/bag

Each message's MCAP publish time is its DDS source timestamp (the wall time its publisher wrote it, the
same clock in every process of this machine; read by biped_bringup.bench_graph.tick_publish_times). Per
tick k (header stamp; /clock by its time), the gap from the low level's /joint_command k to the sim's first
publish of state k + 1 (command delivery, the sim's take, check and step), then between the sim's publishes
of that state in their order, then from the last
estimator input (/imu) to the next /joint_command (delivery, the estimator, the low level: the controller's
part) and to /state_estimate (published after the command when the low level is in the estimator's
process). MPC ticks (k % 30 == 0) and the first second are left out. Prints p50 / p90 / mean in us.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from biped_bringup.bench_graph import tick_publish_times

TOPICS = ("/foot_switches", "/joint_states", "/imu", "/clock", "/ground_truth/odom",
          "/ground_truth/foot_contact", "/state_estimate", "/joint_command")
# (label, topic a, tick offset of a, topic b, tick offset of b): the gap t_b - t_a per tick k
GAPS = (
    ("/joint_command k -> /foot_switches k+1 (sim: take, step)", "/joint_command", 0, "/foot_switches", 1),
    ("/foot_switches -> /joint_states", "/foot_switches", 1, "/joint_states", 1),
    ("/joint_states -> /imu", "/joint_states", 1, "/imu", 1),
    ("/imu -> /clock", "/imu", 1, "/clock", 1),
    ("/clock -> /ground_truth/odom", "/clock", 1, "/ground_truth/odom", 1),
    ("/ground_truth/odom -> /ground_truth/foot_contact", "/ground_truth/odom", 1,
     "/ground_truth/foot_contact", 1),
    ("/imu k+1 -> /joint_command k+1 (controller)", "/imu", 1, "/joint_command", 1),
    ("/imu k+1 -> /state_estimate k+1", "/imu", 1, "/state_estimate", 1),
    ("/joint_command k -> /joint_command k+1 (one tick)", "/joint_command", 0, "/joint_command", 1),
)


def main(argv: list[str]) -> int:
    if len(argv) != 1 or not Path(argv[0]).is_dir():
        print(__doc__, file=sys.stderr)
        return 2
    # s of the wall clock (no offset: only differences are used) -> us
    t = {tp: {k: v * 1e6 for k, v in by_tick.items()}
         for tp, by_tick in tick_publish_times(Path(argv[0]), TOPICS, clock_offset_ns=0).items()}
    ticks = [k for k in sorted(t["/joint_command"]) if k >= 1000 and k % 30 and (k + 1) % 30]
    print(f"{len(ticks)} ticks (MPC ticks and the first second left out); gaps in us")
    for label, a, ka, b, kb in GAPS:
        gaps = np.array([t[b][k + kb] - t[a][k + ka] for k in ticks if k + ka in t[a] and k + kb in t[b]])
        if gaps.size == 0:
            print(f"  {label:58s} (no such messages in the bag)")
            continue
        print(f"  {label:58s} p50 {np.percentile(gaps, 50):7.1f}  p90 {np.percentile(gaps, 90):7.1f}  "
              f"mean {gaps.mean():7.1f}  (n {gaps.size})")
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main(sys.argv[1:]))
    except BrokenPipeError:  # piped into head
        sys.stderr.close()
