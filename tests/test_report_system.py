"""System test: a short real `biped run` (the whole node graph, lockstep; the shared ``graph_run`` fixture of
conftest.py), then `biped report` on its bag.

- the run exits 0 and writes metrics.json, bag/, plots/*.png;
- the bag reads back with rosbags with every required topic at its expected rate in simulated time;
- `biped report BAG` alone reproduces the runner's metrics.json;
- with --video (--video-size 320x240), video.mp4 is an H.264 MP4 of that size whose frames (30 fps of sim
  time) span the run and show the robot.

Skipped ONLY when the controller/simulator executables are not installed (make setup not run).
Takes ~30 s of wall time on a loaded 2-core machine (1 s of sim time at a real-time factor of ~0.07).
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from installed import BIPED, requires_install

pytestmark = requires_install()

# topic -> expected rate in Hz of sim time
RATES = {"/clock": 1000.0, "/joint_states": 1000.0, "/imu": 1000.0, "/ground_truth/odom": 1000.0,
         "/ground_truth/foot_contact": 1000.0,
         "/state_estimate": 1000.0, "/joint_command": 1000.0, "/foot_wrenches": 1000.0 / 30,
         "/gait_state": 1000.0 / 30, "/mpc/diagnostics": 1000.0 / 30}
STAMPED = ("/cmd_vel_stamped", "/posture_cmd_stamped")  # the runner's commands: a sample every 10 ms of sim
# time, stamped with the time it applies from and published ahead of /clock


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory, graph_run) -> Path:
    out = tmp_path_factory.mktemp("run")
    scen = out / "stand_short.yaml"
    scen.write_text("name: stand_short\nduration: 1.0\ngait: stand\nmodel: 3\ncommands:\n  - {t: 0.0}\n")
    r = graph_run(scen, out / "r", video=True, plots=True, timeout_s=600.0, video_size=(320, 240))
    assert r.code == 0, r.output[-3000:]
    assert "real-time factor" in r.output  # progress was shown
    return r.out


def test_run_writes_everything(run_dir: Path) -> None:
    m = json.loads((run_dir / "metrics.json").read_text())
    for k in ("scenario", "model", "gait", "sync", "estimator", "sim_time_s", "wall_time_s",
              "real_time_factor",
              "fell", "fall_time_s", "vx_error_max_mps", "vx_error_rms_mps", "vy_error_max_mps",
              "vy_error_rms_mps", "yaw_rate_error_rms_radps", "distance_x_m", "height_mean_m", "height_min_m",
              "roll_max_abs_deg", "pitch_max_abs_deg", "max_abs_torque_nm", "torque_limit_violations",
              "max_abs_joint_speed_radps", "joint_speed_limit_violations", "mpc_solve_ms", "mpc_updates",
              "mpc_failures", "estimator_velocity_rms_error_mps", "flight_time_fraction"):
        assert k in m, k
    assert (m["scenario"], m["model"], m["gait"], m["sync"], m["estimator"]) == ("stand_short", 3, "stand",
                                                                                   "lockstep", "kf")
    assert m["sim_time_s"] == pytest.approx(1.0, abs=0.01)
    assert m["fell"] is False and m["mpc_updates"] >= 20
    assert m["flight_time_fraction"] == 0.0  # standing: both feet down all the time
    assert m["contact_source"] == "ground_truth_contact_forces"  # the simulator's contact forces
    pngs = {p.name for p in (run_dir / "plots").glob("*.png")}
    assert {"velocity_tracking.png", "com.png", "orientation.png", "mpc_wrenches.png", "joint_torques.png",
            "contact_schedule.png"} <= pngs


def test_bag_has_every_topic_at_its_rate(run_dir: Path) -> None:
    from biped_bringup.bagio import read_bag
    from rosbags.rosbag2 import Reader

    with Reader(run_dir / "bag") as r:
        topics = {c.topic for c in r.connections}
    assert set(RATES) | {"/diagnostics", "/sim/events"} <= topics
    d = read_bag(run_dir / "bag", topics=list(RATES) + ["/diagnostics"])
    for topic, hz in RATES.items():
        t = np.array([x[0] for x in d[topic]])
        t = t[(t > 0.0) & (t <= 1.0)]
        # the recorder discovers the controller's publishers while the sim already steps (nobody in the
        # lockstep chain waits for the recorder), so a topic may start late: at most 0.3 s here; from its
        # first message on, nothing is missing
        assert len(t) and t[0] <= 0.3, (topic, t[:1])
        span = 1.0 - t[0] + 1.0 / hz
        assert abs(len(t) - hz * span) <= max(2, 0.03 * hz * span), (topic, len(t), hz, span)
    # /diagnostics: each node's status once per 0.1 s of sim time, stamped at the first tick of the window
    # it processed (the sim, estimator and low level see every tick here: 400, 500, ...; the MPC sees only
    # its own ticks, every 30th: the first of them in each window, 420, 510, 600, 720, ...); heartbeats only
    # when no tick comes; all OK in this quiet stand
    stamps: dict[str, list[int]] = {}
    for _, arr in d["/diagnostics"]:
        k = arr.header.stamp.sec * 1000 + arr.header.stamp.nanosec // 1_000_000
        for st in arr.status:
            if 300 < k <= 1000 and "no sim tick" not in st.message:
                stamps.setdefault(st.name, []).append(k)
                level = int(st.level if isinstance(st.level, int) else st.level[0])
                assert level == 0 and st.message == "ok", (st.name, k, level, st.message)
    assert set(stamps) == {"sim_node: simulator", "estimator_node", "mpc_node", "lowlevel_node"}, stamps
    for name, ks in stamps.items():
        every = 30 if name == "mpc_node" else 1  # the ticks the node sees
        first = [every * -(-w // every) for w in range(400, 1001, 100)]  # first tick seen in each window
        assert set(first[:-1]) <= set(ks) <= set(first), (name, ks)
        assert len(ks) <= len(set(ks)) + (name == "sim_node: simulator"), (name, ks)  # + the sim's "done"
    from biped_bringup.runner import CMD_STEP_MS

    stamped = read_bag(run_dir / "bag", topics=list(STAMPED))
    for topic in STAMPED:
        ticks = [m.header.stamp.sec * 1000 + m.header.stamp.nanosec // 1_000_000 for _, m in stamped[topic]]
        first_second = sorted(k for k in ticks if k <= 1000)
        assert first_second == list(range(0, 1001, CMD_STEP_MS)), (topic, first_second[:5], len(first_second))


def test_report_reproduces_runner_metrics(run_dir: Path, tmp_path: Path) -> None:
    p = subprocess.run([str(BIPED), "report", str(run_dir / "bag"), "--out", str(tmp_path / "rep"),
                        "--no-plots"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    a = json.loads((run_dir / "metrics.json").read_text())
    b = json.loads((tmp_path / "rep" / "metrics.json").read_text())
    assert a == b


def test_video_is_an_mp4_of_the_run(run_dir: Path) -> None:
    import imageio_ffmpeg

    path = run_dir / "video.mp4"
    assert path.is_file() and path.read_bytes()[4:8] == b"ftyp"  # an ISO base media (MP4) file
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    assert (w, h) == (320, 240)  # --video-size reached sim_node (the default is 640x480)
    frames = [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in gen]
    assert meta["codec"] == "h264" and meta["fps"] == pytest.approx(30.0)
    assert 28 <= len(frames) <= 32  # 1 s of sim time at 30 fps (t = 0 included)
    assert all(f.std() > 5.0 for f in frames)  # not blank: floor, sky and robot
