"""Headless MP4 rendering: frames at the requested rate of sim time, a readable H.264 file."""

import imageio_ffmpeg
import numpy as np
import pytest
from biped_sim.render import DEFAULT_SIZE, VideoRecorder, parse_size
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


def test_default_size_is_640x480(tmp_path):
    sim = Simulator()
    with VideoRecorder(sim.model, tmp_path / "d.mp4") as rec:
        img = rec.capture(sim.data)
    assert DEFAULT_SIZE == (640, 480) and img.shape == (480, 640, 3) and rec.frames == 1
    meta = next(imageio_ffmpeg.read_frames(str(tmp_path / "d.mp4")))
    assert tuple(meta["size"]) == (640, 480)


@pytest.mark.parametrize(("text", "size"), [("640x480", (640, 480)), (" 1280X720 ", (1280, 720)),
                                            ("16x16", (16, 16))])
def test_parse_size(text, size):
    assert parse_size(text) == size


@pytest.mark.parametrize(("text", "match"), [("640", "WIDTHxHEIGHT"), ("640x", "WIDTHxHEIGHT"),
                                             ("-640x480", "WIDTHxHEIGHT"), ("641x480", "even"),
                                             ("1920x1082", "even"), ("8x8", "16-1920")])
def test_parse_size_refuses(text, match):
    with pytest.raises(ValueError, match=match):
        parse_size(text)
