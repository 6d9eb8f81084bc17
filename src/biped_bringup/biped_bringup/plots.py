"""The paper's figures of one run, from the arrays of :class:`biped_bringup.bagdata.BagData` (matplotlib Agg,
PNG). No rclpy.

Figures written by :func:`write_plots` into ``out_dir``:
  velocity_tracking.png   commanded, ground truth (yaw frame; raw, 0.30 s mean), estimated vx, vy, wz
  com.png                 trunk CoM position and world velocity, ground truth and estimate
  orientation.png         roll, pitch, yaw (deg), ground truth and the posture command
  mpc_wrenches.png        MPC foot forces (N) and moments (N m), per foot, world frame
  joint_torques.png       commanded joint torques with the +-33.5 N m limits
  contact_schedule.png    scheduled stance (gait_state) and measured contact per foot
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from biped_bringup.metrics import TORQUE_LIMIT_NM, centred_window_mean, euler_zyx  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from biped_bringup.bagdata import BagData


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(d: BagData, out_dir: str | Path, title: str = "") -> list[Path]:
    """Draw every figure of the module docstring that the data allow; returns the PNG paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    t = d.t
    eul = euler_zyx(d.quat_wxyz) if len(t) else np.zeros((0, 3))
    yaw = np.unwrap(eul[:, 2]) if len(t) else np.zeros(0)
    c, s = np.cos(yaw), np.sin(yaw)
    v = d.vel_world
    vb = np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1],
                   d.yaw_rate], 1) if len(t) else np.zeros((0, 3))

    if len(t) >= 2:
        mean, _ = centred_window_mean(t, vb, 0.30)
        fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
        if len(d.est_t):
            ey = np.interp(d.est_t, t, yaw)
            ce, se = np.cos(ey), np.sin(ey)
            eb = [ce * d.est_vel[:, 0] + se * d.est_vel[:, 1], -se * d.est_vel[:, 0] + ce * d.est_vel[:, 1]]
        for i, (lab, unit) in enumerate((("vx", "m/s"), ("vy", "m/s"), ("wz", "rad/s"))):
            ax[i].plot(t, vb[:, i], color="0.75", lw=0.6, label="ground truth")
            ax[i].plot(t, mean[:, i], "b", lw=1.2, label="ground truth, 0.30 s mean")
            if len(d.est_t) and i < 2:
                ax[i].plot(d.est_t, eb[i], "g", lw=0.6, alpha=0.7, label="estimate")
            ax[i].plot(t, d.cmd[:, i], "r--", lw=1.2, label="command")
            ax[i].set_ylabel(f"{lab} [{unit}]")
        ax[0].legend(loc="best", fontsize=7)
        ax[0].set_title(f"{title} velocity tracking (body yaw frame)")
        ax[-1].set_xlabel("t [s]")
        paths.append(_save(fig, out / "velocity_tracking.png"))

        fig, ax = plt.subplots(2, 3, figsize=(11, 6), sharex=True)
        for i, lab in enumerate("xyz"):
            ax[0, i].plot(t, d.pos[:, i], "b", lw=1, label="ground truth")
            ax[1, i].plot(t, d.vel_world[:, i], "b", lw=0.8, label="ground truth")
            if len(d.est_t):
                ax[0, i].plot(d.est_t, d.est_pos[:, i], "g", lw=0.8, label="estimate")
                ax[1, i].plot(d.est_t, d.est_vel[:, i], "g", lw=0.6, alpha=0.7, label="estimate")
            ax[0, i].set_ylabel(f"{lab} [m]")
            ax[1, i].set_ylabel(f"v{lab} [m/s]")
            ax[1, i].set_xlabel("t [s]")
        ax[0, 0].legend(fontsize=7)
        fig.suptitle(f"{title} CoM position and velocity (world)")
        paths.append(_save(fig, out / "com.png"))

        fig, ax = plt.subplots(3, 1, figsize=(9, 6), sharex=True)
        ref = [np.degrees(d.posture[:, 0]), np.degrees(d.posture[:, 1]), None]
        for i, lab in enumerate(("roll", "pitch", "yaw")):
            ax[i].plot(t, np.degrees(eul[:, i] if i < 2 else yaw), "b", lw=1, label="ground truth")
            if ref[i] is not None:
                ax[i].plot(t, ref[i], "r--", lw=1, label="command")
            ax[i].set_ylabel(f"{lab} [deg]")
        ax[0].legend(fontsize=7)
        ax[0].set_title(f"{title} orientation")
        ax[-1].set_xlabel("t [s]")
        paths.append(_save(fig, out / "orientation.png"))

    if len(d.wrench_t):
        fig, ax = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
        for f, foot in enumerate(("left", "right")):
            for k, lab in enumerate("xyz"):
                ax[0, f].step(d.wrench_t, d.forces[:, f, k], where="post", lw=0.9, label=f"F{lab}")
                ax[1, f].step(d.wrench_t, d.moments[:, f, k], where="post", lw=0.9, label=f"M{lab}")
            ax[0, f].set_title(f"{foot} foot")
            ax[0, f].set_ylabel("force [N]")
            ax[1, f].set_ylabel("moment [N m]")
            ax[1, f].set_xlabel("t [s]")
            ax[0, f].legend(fontsize=7)
            ax[1, f].legend(fontsize=7)
        fig.suptitle(f"{title} MPC ground reaction wrenches (world frame)")
        paths.append(_save(fig, out / "mpc_wrenches.png"))

    if len(d.tau_t):
        fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True, sharey=True)
        n = d.tau.shape[1]
        for j in range(n):
            side = 0 if j < n // 2 else 1
            name = d.joint_names[j] if j < len(d.joint_names) else f"j{j}"
            ax[side].plot(d.tau_t, d.tau[:, j], lw=0.7, label=name)
        for a, leg in zip(ax, ("left", "right"), strict=True):
            a.axhline(TORQUE_LIMIT_NM, color="k", ls="--", lw=1)
            a.axhline(-TORQUE_LIMIT_NM, color="k", ls="--", lw=1)
            a.set_ylabel(f"{leg} leg torque [N m]")
            a.legend(fontsize=6, ncol=5, loc="upper right")
        ax[0].set_title(f"{title} joint torque commands (limits +-{TORQUE_LIMIT_NM} N m)")
        ax[-1].set_xlabel("t [s]")
        paths.append(_save(fig, out / "joint_torques.png"))

    if len(d.gait_t) or len(d.contact_t):
        fig, ax = plt.subplots(1, 1, figsize=(10, 2.8))
        for f in range(2):
            y0 = 2 * (1 - f)
            if len(d.gait_t):
                ax.fill_between(d.gait_t, y0 + 0.55, y0 + 0.55 + 0.4 * d.gait_contact[:, f], step="post",
                                color="tab:blue", alpha=0.8, lw=0)
            if len(d.contact_t):
                ax.fill_between(d.contact_t, y0, y0 + 0.4 * d.contact[:, f], step="post", color="tab:orange",
                                alpha=0.8, lw=0)
        ax.set_yticks([0.2, 0.75, 2.2, 2.75])
        ax.set_yticklabels(["right measured", "right scheduled", "left measured", "left scheduled"])
        ax.set_xlabel("t [s]")
        ax.set_title(f"{title} contact schedule (blue: gait scheduler, orange: {d.contact_source})")
        paths.append(_save(fig, out / "contact_schedule.png"))
    return paths
