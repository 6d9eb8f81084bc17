"""Wall time per video frame of `biped run --video` (biped_sim.render.VideoRecorder), at several sizes.

    MUJOCO_GL=egl python scripts/render_frame_time.py                    # 320x240 and 640x480, 60 frames
    MUJOCO_GL=egl python scripts/render_frame_time.py --sizes 1280x720 --frames 30

For each size: the robot standing on the paper's stairs, the tracking camera of the run, `--frames` frames
rendered and encoded to an MP4 in a temporary directory; prints the median and mean ms per frame of the
render (update_scene + render, software EGL here) and of the encode (the frame sent to ffmpeg, H.264), and
what a frame adds per second of sim time at 30 fps. The first 5 frames (context warm-up) are not counted.
A benchmark: it measures, it asserts nothing. Run with the environment loaded (`source scripts/env.sh`).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

WARMUP = 5  # frames not counted


def measure(width: int, height: int, frames: int) -> tuple[list[float], list[float]]:
    """(render ms, encode ms) per counted frame at width x height px."""
    import numpy as np
    from biped_sim.render import VideoRecorder
    from biped_sim.simulator import SimConfig, Simulator
    from biped_sim.terrain import paper_stairs

    sim = Simulator(SimConfig(terrain=paper_stairs()))
    render_ms: list[float] = []
    encode_ms: list[float] = []
    with tempfile.TemporaryDirectory() as d:
        rec = VideoRecorder(sim.model, Path(d) / "v.mp4", width=width, height=height)
        try:
            for i in range(frames + WARMUP):
                sim.step(np.zeros(len(sim.joint_names)))
                t0 = time.perf_counter()
                img = rec.render(sim.data)
                t1 = time.perf_counter()
                rec.write(img)
                t2 = time.perf_counter()
                if i >= WARMUP:
                    render_ms.append(1e3 * (t1 - t0))
                    encode_ms.append(1e3 * (t2 - t1))
        finally:
            rec.close()
    return render_ms, encode_ms


def main(argv: list[str] | None = None) -> int:
    from biped_sim.render import parse_size

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", nargs="+", default=["320x240", "640x480"], metavar="WxH")
    ap.add_argument("--frames", type=int, default=60)
    a = ap.parse_args(argv)
    print(f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '')}  frames per size: {a.frames} (+{WARMUP} warm-up)")
    print(f"{'size':>10} {'render ms':>20} {'encode ms':>20} {'total ms':>9} {'s wall/s sim @30fps':>20}")
    for text in a.sizes:
        w, h = parse_size(text)
        r, e = measure(w, h, a.frames)
        tot = [x + y for x, y in zip(r, e, strict=True)]
        print(f"{text:>10} {statistics.median(r):9.1f} (mean {statistics.fmean(r):5.1f})"
              f" {statistics.median(e):9.1f} (mean {statistics.fmean(e):5.1f})"
              f" {statistics.median(tot):9.1f} {30 * statistics.median(tot) / 1e3:20.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
