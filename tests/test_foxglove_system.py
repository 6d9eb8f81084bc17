"""System test: `biped run --foxglove` serves the running graph on a Foxglove WebSocket.

A real WebSocket client (biped_bringup.foxglove_client: `websockets` + `protobuf`, subprotocols
foxglove.sdk.v1 and foxglove.websocket.v1; not foxglove-sdk) connects while a 1 s walk in place on a stairs
terrain runs in lockstep, sees the advertised channels, subscribes and decodes what arrives with the
advertised schemas (protobuf descriptor sets, ros2msg for the forwarded topics). Every trunk transform is
the ground truth of its stamp to 1 mm (orientation to 1e-6): at least half of them checked against the run's
own bag, the rest (the bag may miss the first ticks) against the forwarded /ground_truth/odom. The terrain
has the floor and every stair, the robot an entity per body, the wrenches carry commanded and measured
arrows, the predicted CoM path the MPC's horizon (10 points).

Takes ~27 s of wall time on a loaded 2-core machine. Run it under the shared DDS lock.
"""

from __future__ import annotations

import socket
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml
from installed import INSTALL, requires_install

pytestmark = requires_install(INSTALL / "biped_bringup/lib/biped_bringup/foxglove_node")

ROOT = Path(__file__).resolve().parents[1]
SCENE = ["/viz/transforms", "/viz/robot", "/viz/terrain", "/viz/wrenches", "/viz/footholds", "/viz/com_path"]
FORWARDED = ["/ground_truth/odom", "/joint_states", "/cmd_vel_stamped", "/mpc/predicted_com"]
STEPS = [{"length": 0.3, "height": 0.04}, {"length": 0.3, "height": 0.07}]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _collect(port: int, stop: threading.Event, out: dict) -> None:
    from biped_bringup.foxglove_client import FoxgloveClient

    try:
        with FoxgloveClient(f"ws://127.0.0.1:{port}", timeout=120.0) as client:
            out["advertised"] = client.wait_advertised(SCENE + FORWARDED, 30.0)
            out["channels"] = dict(client.channels)
            client.subscribe([t for t in SCENE + FORWARDED if t in client.channels])
            msgs = []
            while not stop.is_set() and not client.closed:
                m = client.receive(0.2)
                if m is not None:
                    msgs.append((m, client.decode(m)))
            out["messages"] = msgs
    except Exception as e:  # noqa: BLE001 (reported by the test)
        out["error"] = repr(e)


def test_live_view_matches_the_run(ros_domain, tmp_path):
    from biped_bringup.bagio import read_bag
    from biped_bringup.cli import RosRunClient
    from biped_bringup.runner import run

    scen = yaml.safe_load((ROOT / "tests/scenarios/walk_in_place_1p5.yaml").read_text())
    scen.update(name="foxglove_walk_stairs", duration=1.0,
                terrain={"stairs": {"start_x": 0.6, "steps": STEPS}})
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(scen))
    port = _free_port()
    stop, got = threading.Event(), {}
    thread = threading.Thread(target=_collect, args=(port, stop, got), daemon=True)
    thread.start()
    lines: list[str] = []
    code = run(path, tmp_path / "run", RosRunClient(), echo=lines.append, plots=False, timeout_s=300.0,
               foxglove_port=port)
    stop.set()
    thread.join(timeout=30.0)
    assert code == 0, "\n".join(lines)
    assert "error" not in got, got.get("error")
    assert got["advertised"], sorted(got["channels"])
    for topic in SCENE:
        assert got["channels"][topic]["schemaName"] in ("foxglove.SceneUpdate", "foxglove.FrameTransforms")
        assert got["channels"][topic]["encoding"] == "protobuf"
    assert got["channels"]["/ground_truth/odom"]["encoding"] == "cdr"
    by_topic: dict[str, list] = {}
    for m, decoded in got["messages"]:
        by_topic.setdefault(m.topic, []).append((m, decoded))
    assert set(SCENE) <= set(by_topic), sorted(by_topic)

    bag = read_bag(tmp_path / "run/bag", topics=["/ground_truth/odom"])["/ground_truth/odom"]
    truth = {msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec: msg.pose.pose for _, msg in bag}
    recorded = set(truth)
    # the bag may miss the first ticks (the recorder matched late): there the sim's messages forwarded to the
    # same client stand in (decoded from the same CDR bytes the node drew from)
    for m, odom in by_topic.get("/ground_truth/odom", []):
        truth.setdefault(m.log_time, odom.pose.pose)
    transforms = by_topic["/viz/transforms"]
    assert len(transforms) >= 5
    matched = 0
    for m, tf in transforms:
        trunk = next(t for t in tf.transforms if t.child_frame_id == "trunk")
        assert trunk.parent_frame_id == "odom"
        ts = trunk.timestamp.seconds * 1_000_000_000 + trunk.timestamp.nanos
        assert ts == m.log_time
        pose = truth[ts]  # a stamp the run recorded
        p, q = pose.position, pose.orientation
        tr = trunk.translation
        err = np.linalg.norm([tr.x - p.x, tr.y - p.y, tr.z - p.z])
        assert err < 1e-3, (ts, err)
        r = trunk.rotation
        np.testing.assert_allclose([r.w, r.x, r.y, r.z], [q.w, q.x, q.y, q.z], atol=1e-6)
        matched += 1
    assert matched == len(transforms)
    in_bag = sum(1 for m, _ in transforms if m.log_time in recorded)
    assert in_bag >= len(transforms) // 2, (in_bag, len(transforms))  # mostly checked against the bag
    assert len({m.log_time for m, _ in transforms}) > 1  # the view follows the run
    forwarded = by_topic.get("/ground_truth/odom", [])
    assert forwarded, "the forwarded odometry never arrived"
    for m, odom in forwarded:  # the recorded message of its stamp
        assert m.log_time in truth
        assert odom.pose.pose.position.x == truth[m.log_time].position.x

    terrain = by_topic["/viz/terrain"][-1][1].entities[0]
    assert len(terrain.cubes) == 1 + len(STEPS)  # the floor and every stair
    heights = sorted(round(c.size.z, 4) for c in terrain.cubes)[1:]
    assert heights == sorted(s["height"] for s in STEPS)
    robot = by_topic["/viz/robot"][-1][1]
    assert {"trunk", "left_foot", "right_foot"} <= {e.frame_id for e in robot.entities}
    kinds = {e.id: len(e.arrows) for _, w in by_topic["/viz/wrenches"] for e in w.entities}
    assert kinds.get("wrench/commanded", 0) >= 1 and kinds.get("wrench/measured", 0) >= 1
    paths = [len(e.lines[0].points) for _, s in by_topic["/viz/com_path"] for e in s.entities]
    assert paths and set(paths) == {10}  # the MPC's horizon
    assert by_topic["/viz/footholds"][-1][1].entities[0].cylinders


if __name__ == "__main__":
    pytest.main([__file__, "-q"])
