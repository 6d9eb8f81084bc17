#!/usr/bin/env python3
"""A picture of the live 3-D view, drawn from what a Foxglove client receives.

Connects to a running foxglove_node (e.g. `biped run ... --foxglove`) as a plain WebSocket client
(biped_bringup.foxglove_client), subscribes to the /viz channels, and at the first transform stamped at or
after --at s of sim time draws the newest SceneUpdates (robot, terrain, wrenches, footholds, predicted CoM
path) with matplotlib 3-D: cubes as boxes, cylinders as thick segments along their axis, spheres as dots,
arrows as arrows. The same entities the Foxglove 3D panel draws, rendered without it.

    flock /tmp/biped_dds.lock biped run src/biped_bringup/scenarios/stairs_0p5.yaml --out /tmp/fox \\
        --foxglove &
    python scripts/foxglove_snapshot.py --at 6.0 --out docs/foxglove_view.png
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from biped_bringup.foxglove_client import FoxgloveClient  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

SCENES = ("/viz/terrain", "/viz/robot", "/viz/footholds", "/viz/wrenches", "/viz/com_path")


def rot(q) -> np.ndarray:
    """(3, 3) of a protobuf Quaternion (x, y, z, w)."""
    x, y, z, w = q.x, q.y, q.z, q.w
    n = x * x + y * y + z * z + w * w
    if n == 0.0:
        return np.eye(3)
    s = 2.0 / n
    return np.array([[1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
                     [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
                     [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)]])


def pose(p) -> tuple[np.ndarray, np.ndarray]:
    return np.array([p.position.x, p.position.y, p.position.z]), rot(p.orientation)


def rgba(c) -> tuple[float, float, float, float]:
    return (c.r, c.g, c.b, c.a)


def draw(ax, frames: dict[str, tuple[np.ndarray, np.ndarray]], scenes: dict, lo: np.ndarray,
         hi: np.ndarray) -> None:
    """The entities of ``scenes`` in world coordinates; boxes clipped to the view box [lo, hi] (matplotlib
    does not clip 3-D polygons: the 20 m floor would cover the picture)."""
    ax.computed_zorder = False  # painter's order by layer: floor, stairs, robot, then forces and paths
    for topic, update in scenes.items():
        z = {"/viz/terrain": 1, "/viz/robot": 3}.get(topic, 5)
        for e in update.entities:
            fp, fr = frames.get(e.frame_id, (np.zeros(3), np.eye(3)))
            for c in e.cubes:
                p, r = pose(c.pose)
                half = np.array([c.size.x, c.size.y, c.size.z]) / 2
                corners = np.array(list(itertools.product(*[(-1, 1)] * 3))) * half
                pts = np.clip((fp[:, None] + fr @ (p[:, None] + r @ corners.T)).T, lo, hi)  # (8, 3) world
                faces = [[pts[i] for i in f] for f in ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6),
                                                         (0, 2, 6, 4), (1, 3, 7, 5))]
                col = rgba(c.color)
                big = c.size.x > 5.0  # the floor
                ax.add_collection3d(Poly3DCollection(faces, facecolor=col, edgecolor=(0, 0, 0, 0.15),
                                                     linewidths=0.3, zorder=0 if big else z))
            for cy in e.cylinders:
                p, r = pose(cy.pose)
                axis = r @ np.array([0, 0, cy.size.z / 2])
                a, b = fp + fr @ (p - axis), fp + fr @ (p + axis)
                ax.plot(*np.array([a, b]).T, color=rgba(cy.color), linewidth=max(1.0, 220 * cy.size.x),
                        solid_capstyle="round", zorder=z)
            for s in e.spheres:
                p, _ = pose(s.pose)
                q = fp + fr @ p
                ax.scatter(*q, color=rgba(s.color), s=max(4.0, (600 * s.size.x) ** 2 / 8), depthshade=False,
                           zorder=z)
            for a in e.arrows:
                p, r = pose(a.pose)
                d = r @ np.array([a.shaft_length + a.head_length, 0, 0])
                o, d = fp + fr @ p, fr @ d
                ax.quiver(*o, *d, color=rgba(a.color), linewidth=2.5, arrow_length_ratio=0.2, zorder=z)
            for ln in e.lines:
                p, r = pose(ln.pose)
                pts = np.array([[q.x, q.y, q.z] for q in ln.points])
                if len(pts):
                    w = (fp[:, None] + fr @ (p[:, None] + r @ pts.T)).T
                    ax.plot(*w.T, color=rgba(ln.color), linewidth=2.0, zorder=z)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--url", default="ws://127.0.0.1:8765")
    ap.add_argument("--at", type=float, default=3.0, help="s of sim time of the picture")
    ap.add_argument("--out", default="docs/foxglove_view.png")
    ap.add_argument("--timeout", type=float, default=600.0, help="s wall")
    a = ap.parse_args(argv)
    with FoxgloveClient(a.url, timeout=a.timeout) as client:
        topics = ["/viz/transforms", *SCENES]
        if not client.wait_advertised(topics, 60.0):
            print(f"not advertised: {sorted(set(topics) - set(client.channels))}", file=sys.stderr)
            return 1
        client.subscribe(topics)
        newest: dict = {}
        end = time.monotonic() + a.timeout
        while time.monotonic() < end:
            m = client.receive(1.0)
            if m is None:
                continue
            newest[m.topic] = client.decode(m)
            if m.topic == "/viz/transforms" and m.log_time >= a.at * 1e9 and set(SCENES) <= set(newest):
                t = m.log_time * 1e-9
                break
        else:
            print("no transform at the requested time", file=sys.stderr)
            return 1
    frames = {tf.child_frame_id: (np.array([tf.translation.x, tf.translation.y, tf.translation.z]),
                                  rot(tf.rotation)) for tf in newest["/viz/transforms"].transforms}
    fig = plt.figure(figsize=(9, 6), dpi=110)
    ax = fig.add_subplot(projection="3d")
    c = frames["trunk"][0]
    lo, hi = np.array([c[0] - 0.6, c[1] - 0.6, -0.01]), np.array([c[0] + 0.8, c[1] + 0.6, 0.9])
    draw(ax, frames, {k: newest[k] for k in SCENES}, lo, hi)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect((1.4, 1.2, 0.9))
    ax.view_init(elev=18, azim=-60)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"live view at sim t = {t:.2f} s: measured (green) and commanded (orange) foot forces, "
                 "planned footholds (blue), predicted CoM path (magenta)", fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out)
    print(f"wrote {a.out} (sim t = {t:.3f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
