"""Headless MP4 rendering: frames at the requested rate of sim time, a readable H.264 file."""

import imageio_ffmpeg
import numpy as np
import pytest
from biped_sim.render import VideoRecorder
from biped_sim.simulator import Simulator


def test_mp4_written_at_sim_rate(tmp_path):
    sim = Simulator()
    path = tmp_path / "run.mp4"
    with VideoRecorder(sim.model, path, fps=50, width=160, height=120) as rec:
        img = None
        for _ in range(100):  # 0.1 s of sim time at 50 fps: frames at t = 0, 0.02, ..., 0.1
            sim.step(np.zeros(10))
            if rec.maybe_capture(sim.data, sim.t):
                img = rec.renderer.render()
    assert rec.frames == 6
    assert img.shape == (120, 160, 3) and img.std() > 1.0  # not a blank image
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    assert tuple(meta["size"]) == (160, 120) and meta["fps"] == pytest.approx(50)
    assert sum(1 for _ in reader) == 6


def test_bad_render_settings_refused():
    sim = Simulator()
    with pytest.raises(ValueError, match="fps"):
        VideoRecorder(sim.model, "/tmp/x.mp4", fps=0)
    with pytest.raises(ValueError, match="size"):
        VideoRecorder(sim.model, "/tmp/x.mp4", width=161)
