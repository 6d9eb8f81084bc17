"""A late landing on random stairs with and without the late reach (lowlevel_node.late_extend_speed).

Runs random stairs seed SEED at 1.6 m/s in the plain loop twice (today's defaults, then with
late_extend_speed=SPEED) and plots, for each run, the trunk yaw, each foot's yaw and sole pitch (from the
simulator's toe and heel sites) and each foot's normal contact force over a time window, the scheduled
stance shaded. Usage (after `source scripts/env.sh`):

    python scripts/late_reach_plot.py --seed 2060 --t0 2.4 --t1 3.1 --out docs/late_reach_seed2060.png
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from biped_bringup.loop_runner import run_scenario_loop
from biped_bringup.scenario import random_stairs_walk
from biped_core.ticks import tick_to_seconds
from biped_mpc.state import quat_to_rot, rot_to_rpy

LEGS = ("left", "right")


def record(seed: int, speed: float) -> tuple[dict, dict[str, np.ndarray]]:
    """(metrics, series) of one run: t (n,) s, trunk yaw (n,) deg, foot yaw and pitch (n, 2) deg, normal
    force (n, 2) N, scheduled stance (n, 2) bool."""
    rows: dict[str, list] = {k: [] for k in ("t", "yaw", "fyaw", "fpitch", "fz", "stance")}

    def observe(tick: int, sim, ctl) -> None:  # noqa: ANN001 (run_scenario_loop's observer)
        t = tick_to_seconds(tick)
        rows["t"].append(t)
        rows["yaw"].append(math.degrees(rot_to_rpy(quat_to_rot(sim.ground_truth().quat))[2]))
        fy, fp = [], []
        for leg in LEGS:
            d = sim.site_pos(f"{leg}_toe") - sim.site_pos(f"{leg}_heel")
            fy.append(math.degrees(math.atan2(d[1], d[0])))
            fp.append(math.degrees(math.atan2(d[2], math.hypot(d[0], d[1]))))
        rows["fyaw"].append(fy)
        rows["fpitch"].append(fp)
        rows["fz"].append(sim.foot_contact_forces()[:, 2].tolist())
        rows["stance"].append((~ctl.plan.in_swing(t)).tolist())

    over = {"lowlevel_node": {"late_extend_speed": speed}} if speed > 0 else None
    m = run_scenario_loop(random_stairs_walk(seed, 1.6), overrides=over, observer=observe)
    return m, {k: np.array(v) for k, v in rows.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=2060)
    ap.add_argument("--speed", type=float, default=0.5, help="late_extend_speed of the second run, m/s")
    ap.add_argument("--t0", type=float, default=2.4)
    ap.add_argument("--t1", type=float, default=3.1)
    ap.add_argument("--out", default="late_reach.png")
    a = ap.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 2, figsize=(12, 8), sharex=True)
    for col, speed in enumerate((0.0, a.speed)):
        m, s = record(a.seed, speed)
        w = (s["t"] >= a.t0) & (s["t"] <= a.t1)
        t = s["t"][w]
        title = "today's defaults" if speed == 0 else f"late_extend_speed={speed} m/s"
        fell = f"falls at {m['fall_time_s']:.2f} s" if m["fell"] else "crosses"
        axes[0, col].set_title(f"seed {a.seed}, 1.6 m/s, {title}: {fell}")
        axes[0, col].plot(t, s["yaw"][w], "k", label="trunk")
        for i, leg in enumerate(LEGS):
            c = "tab:blue" if i == 0 else "tab:red"
            axes[0, col].plot(t, s["fyaw"][w, i], c, label=f"{leg} foot")
            axes[1, col].plot(t, s["fpitch"][w, i], c, label=f"{leg} foot")
            axes[2, col].plot(t, s["fz"][w, i], c, label=f"{leg} foot")
            for ax in axes[:, col]:
                ax.fill_between(t, 0, 1, where=s["stance"][w, i], color=c, alpha=0.07,
                                transform=ax.get_xaxis_transform())
        axes[0, col].set_ylabel("yaw [deg]")
        axes[1, col].set_ylabel("sole pitch [deg] (+: toe up)")
        axes[2, col].set_ylabel("normal force [N]")
        axes[2, col].set_xlabel("t [s] (shaded: scheduled stance)")
        axes[0, col].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=90)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
