"""Headless MP4 rendering of a simulation, with a camera tracking the trunk.

Pure core (no rclpy). Needs an offscreen OpenGL: set ``MUJOCO_GL=egl`` before mujoco is imported (this module
sets it when unset, as does robot_model; see VideoRecorder for the frame time). Frames go
to ffmpeg through ``imageio-ffmpeg`` (a PyPI wheel that ships its own ffmpeg binary), H.264, yuv420p.

Usage::

    rec = VideoRecorder(sim.model, "out/run.mp4", fps=30)
    while ...:
        sim.step(tau)
        rec.maybe_capture(sim.data, sim.t)   # renders only when sim time reaches the next frame
    rec.close()
"""

from __future__ import annotations

import os

os.environ.setdefault(
    "MUJOCO_GL", "egl"
)  # only effective if mujoco is not imported yet (robot_model does it too)

from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402

DEFAULT_SIZE: tuple[int, int] = (640, 480)  # px (width, height) of `biped run --video`
MAX_SIZE: tuple[int, int] = (1920, 1080)  # px
MIN_SIDE: int = 16  # px


class RenderError(RuntimeError):
    """No offscreen OpenGL context, or no MP4 encoder."""


def check_size(width: int, height: int) -> None:
    """Raise ValueError unless width x height (px) is even (yuv420p) and within 16-1920 x 16-1080."""
    ok = (isinstance(width, int) and isinstance(height, int) and not width % 2 and not height % 2
          and MIN_SIDE <= width <= MAX_SIZE[0] and MIN_SIDE <= height <= MAX_SIZE[1])
    if not ok:
        raise ValueError(f"render size {width}x{height}: even numbers, {MIN_SIDE}-{MAX_SIZE[0]} x "
                         f"{MIN_SIDE}-{MAX_SIZE[1]} pixels")


def parse_size(text: str) -> tuple[int, int]:
    """'640x480' -> (640, 480) px, checked by :func:`check_size` (ValueError naming the format otherwise)."""
    w, sep, h = text.strip().lower().partition("x")
    if not sep or not w.isdigit() or not h.isdigit():
        raise ValueError(f"video size {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 640x480")
    check_size(int(w), int(h))
    return int(w), int(h)


def _use_egl_if_asked() -> None:
    """MuJoCo chooses its GL backend from MUJOCO_GL when ``mujoco`` is first imported; if that happened
    before MUJOCO_GL=egl was set (e.g. ``import mujoco`` ahead of this package), switch the offscreen
    renderer's context class to EGL now. Touches a module of mujoco's Python bindings (pinned 4.0.1);
    does nothing if that module moved."""
    if os.environ.get("MUJOCO_GL", "").strip().lower() != "egl":
        return
    try:
        from mujoco.egl import GLContext as EglContext
        from mujoco.rendering.classic import gl_context
    except ImportError:
        return
    if gl_context.GLContext is not EglContext:
        gl_context.GLContext = EglContext


class VideoRecorder:
    """Renders frames at ``fps`` of simulated time and streams them into an MP4 file.

    fps: frames per second of sim time (1..120); width, height: pixels (even, for yuv420p; default
    DEFAULT_SIZE); distance (m), azimuth / elevation (deg): the tracking camera around the trunk;
    shadows, reflections: off by default, they cost most of the frame time in software GL.
    Frame time (render + encode) with software EGL: see scripts/render_frame_time.py and the README.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        path: str | os.PathLike[str],
        fps: float = 30.0,
        width: int = DEFAULT_SIZE[0],
        height: int = DEFAULT_SIZE[1],
        track_body: str = "trunk",
        distance: float = 2.0,
        azimuth: float = 90.0,
        elevation: float = -15.0,
        shadows: bool = False,
        reflections: bool = False,
    ) -> None:
        if not (1.0 <= fps <= 120.0):
            raise ValueError(f"render fps = {fps!r}: allowed range [1, 120]")
        check_size(width, height)
        try:
            import imageio_ffmpeg
        except ImportError as e:
            raise RenderError(
                "MP4 rendering needs the 'imageio-ffmpeg' package (pip install imageio-ffmpeg)"
            ) from e
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fps = float(fps)
        self.period = 1.0 / self.fps  # s of sim time between frames
        self.next_t = 0.0
        self.frames = 0
        _use_egl_if_asked()
        try:
            self.renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception as e:  # mujoco raises plain Exceptions for GL context failures
            raise RenderError(
                f"cannot create an offscreen renderer (MUJOCO_GL={os.environ.get('MUJOCO_GL')};"
                f" it must be set"
                f" before mujoco is first imported): {e}"
            ) from e
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(shadows)
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = int(reflections)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, track_body)
        self.camera.distance = distance
        self.camera.azimuth = azimuth
        self.camera.elevation = elevation
        self._writer: Any = imageio_ffmpeg.write_frames(
            str(self.path),
            (width, height),
            fps=self.fps,
            codec="libx264",
            pix_fmt_out="yuv420p",
            macro_block_size=1,
            quality=6,
            ffmpeg_log_level="error",
        )
        self._writer.send(None)  # start the generator (spawns ffmpeg)
        self._closed = False

    def maybe_capture(self, data: mujoco.MjData, t: float) -> bool:
        """Render and write a frame if sim time ``t`` (s) reached the next frame time; True when it did."""
        if t + 1e-9 < self.next_t:
            return False
        self.capture(data)
        self.next_t += self.period
        return True

    def capture(self, data: mujoco.MjData) -> npt.NDArray[np.uint8]:
        """Render one frame of ``data`` now and write it; returns the (height, width, 3) uint8 image."""
        img = self.render(data)
        self.write(img)
        return img

    def render(self, data: mujoco.MjData) -> npt.NDArray[np.uint8]:
        """The (height, width, 3) uint8 image of ``data`` seen by the tracking camera (not written)."""
        self.renderer.update_scene(data, camera=self.camera)
        img: npt.NDArray[np.uint8] = self.renderer.render()
        return img

    def write(self, img: npt.NDArray[np.uint8]) -> None:
        """Send one (height, width, 3) uint8 frame to the encoder."""
        self._writer.send(np.ascontiguousarray(img))
        self.frames += 1

    def close(self) -> None:
        """Finish the MP4 file (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._writer.close()
        self.renderer.close()

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
