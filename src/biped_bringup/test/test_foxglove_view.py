"""The live view's core without ROS: the scene is the simulator's model (stairs included, poses from qpos),
the arrows point along their forces, and a real WebSocket client (biped_bringup.foxglove_client, not
foxglove-sdk) receives what LiveView logs, decoded with the advertised protobuf schemas."""

import mujoco
import numpy as np
import pytest
from biped_bringup.foxglove_client import FoxgloveClient
from biped_bringup.foxglove_scene import SceneModel, quat_x_to
from biped_bringup.foxglove_view import (
    FORWARD_TOPICS,
    FoxgloveNodeConfig,
    Frame,
    LiveView,
    RawForward,
    forward_types,
)
from biped_sim.simulator import SimConfig, Simulator
from biped_sim.terrain import paper_stairs


@pytest.fixture(scope="module")
def stairs_scene():
    return SceneModel(paper_stairs())


def test_terrain_is_the_floor_and_each_stair(stairs_scene):
    terrain = paper_stairs()
    cubes = [s for s in stairs_scene.terrain if s.geom.startswith("terrain_step_")]
    assert len(cubes) == len(terrain.steps)
    for s, (centre, half) in zip(cubes, terrain.boxes(), strict=True):
        np.testing.assert_allclose(s.pos, centre)
        np.testing.assert_allclose(s.size, 2 * half)
    assert [s.geom for s in stairs_scene.terrain if s.geom == "floor"] == ["floor"]


def test_robot_shapes_cover_every_visual_geom(stairs_scene):
    m = stairs_scene.model
    capsules = sum(1 for g in range(m.ngeom) if m.geom_bodyid[g] and m.geom_group[g] == 2
                   and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE)
    boxes = sum(1 for g in range(m.ngeom) if m.geom_bodyid[g] and m.geom_group[g] == 2
                and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX)
    shapes = [s for b in stairs_scene.bodies.values() for s in b]
    assert len(shapes) == 3 * capsules + boxes  # a capsule is a cylinder and two spheres
    assert "trunk" in stairs_scene.bodies and "left_foot" in stairs_scene.bodies


def test_poses_are_the_simulators(stairs_scene):
    """After 200 ticks of zero torque on the stairs model, set_state from the ground truth and the joint
    angles reproduces the simulator's body and site positions."""
    sim = Simulator(SimConfig(terrain=paper_stairs()))
    for _ in range(200):
        sim.step(np.zeros(sim.n))
    gt, st = sim.ground_truth(), sim.state()
    stairs_scene.set_state(gt.pos, gt.quat, st.q)
    poses = stairs_scene.body_poses()
    np.testing.assert_allclose(poses["trunk"][0], gt.pos, atol=1e-12)
    np.testing.assert_allclose(poses["trunk"][1], gt.quat, atol=1e-12)
    for leg in ("left", "right"):
        np.testing.assert_allclose(stairs_scene.site_pos(f"{leg}_foot"), sim.site_pos(f"{leg}_foot"),
                                   atol=1e-12)
        bid = sim.model.body(f"{leg}_foot").id
        np.testing.assert_allclose(poses[f"{leg}_foot"][0], sim.data.xpos[bid], atol=1e-12)


@pytest.mark.parametrize("v", [[1, 0, 0], [0, 2, 0], [0, 0, -3], [-1, 0, 0], [0.3, -0.4, 1.2]])
def test_arrow_points_along_the_force(v):
    v = np.array(v, float)
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.array([1.0, 0.0, 0.0]), quat_x_to(v))
    np.testing.assert_allclose(out, v / np.linalg.norm(v), atol=1e-12)


def test_config_checks_topics():
    assert forward_types(["/joint_states", "/x:std_msgs/msg/String"]) == {
        "/joint_states": FORWARD_TOPICS["/joint_states"], "/x": "std_msgs/msg/String"}
    with pytest.raises(ValueError, match="forward_topics"):
        FoxgloveNodeConfig(forward_topics=("/unknown",))
    with pytest.raises(ValueError, match="port"):
        FoxgloveNodeConfig(port=70000)


def test_websocket_client_receives_what_the_view_logs():
    """Nothing is built without a subscriber; once a client subscribes, the trunk transform it decodes is the
    frame's pose and the log time its stamp; a forwarded CDR channel arrives byte for byte."""
    import foxglove
    from biped_bringup.bagio import make_typestore

    ctx = foxglove.Context()
    server = foxglove.start_server(port=0, context=ctx)
    try:
        scene = SceneModel()
        view = LiveView(scene, context=ctx)
        store = make_typestore()
        fwd = RawForward("/clock", "rosgraph_msgs/msg/Clock",
                         store.generate_msgdef("rosgraph_msgs/msg/Clock", ros_version=2)[0], context=ctx)
        rng = np.random.default_rng(0)
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        frame = Frame(stamp_ns=1_234_000_000, pos=np.array([0.3, -0.1, 0.48]), quat=quat,
                      q=rng.normal(scale=0.2, size=10), measured=np.array([[1.0, 0, 60], [0, 0, 0]]),
                      commanded=np.array([[0.0, 2, 55], [0, 0, 0]]), touchdown=np.zeros((2, 3)),
                      swinging=np.array([False, True]), com_path=np.array([[0.3, 0, 0.5], [0.32, 0, 0.5]]))
        assert not view.publish(frame, 0.0) and view.frames == 0  # no client: nothing built
        client = FoxgloveClient(f"ws://127.0.0.1:{server.port}", timeout=10.0)
        topics = ["/viz/transforms", "/viz/robot", "/viz/terrain", "/viz/wrenches", "/viz/footholds",
                  "/viz/com_path", "/clock"]
        assert client.wait_advertised(topics, 10.0), sorted(client.channels)
        assert client.channels["/clock"]["encoding"] == "cdr"
        client.subscribe(topics)
        for _ in range(50):
            if view.active() and fwd.wanted():
                break
            client.receive(0.05)
        assert view.publish(frame, 0.0)
        clock = store.serialize_cdr(store.types["rosgraph_msgs/msg/Clock"](
            clock=store.types["builtin_interfaces/msg/Time"](sec=1, nanosec=234_000_000)),
            "rosgraph_msgs/msg/Clock")
        fwd.log(bytes(clock), 1_234_000_000)
        got = {}
        while len(got) < len(topics):
            m = client.receive(5.0)
            assert m is not None, f"only {sorted(got)} arrived"
            got[m.topic] = m
        tf = client.decode(got["/viz/transforms"])
        trunk = next(t for t in tf.transforms if t.child_frame_id == "trunk")
        assert trunk.parent_frame_id == "odom"
        np.testing.assert_allclose([trunk.translation.x, trunk.translation.y, trunk.translation.z], frame.pos)
        r = trunk.rotation
        np.testing.assert_allclose([r.w, r.x, r.y, r.z], quat, atol=1e-15)
        assert got["/viz/transforms"].log_time == frame.stamp_ns
        robot = client.decode(got["/viz/robot"])
        assert {e.frame_id for e in robot.entities} == set(scene.bodies)
        wrenches = client.decode(got["/viz/wrenches"])
        assert [len(e.arrows) for e in wrenches.entities] == [1, 1]  # a zero force draws no arrow
        assert len(client.decode(got["/viz/com_path"]).entities[0].lines[0].points) == 2
        assert got["/clock"].data == bytes(clock)
        assert client.decode(got["/clock"]).clock.nanosec == 234_000_000
        client.close()
    finally:
        server.stop()


def test_shipped_layout_is_the_generated_one():
    """config/foxglove_layout.json is foxglove_view.layout_json() (regenerate it with
    `python -c "from biped_bringup.foxglove_view import layout_json; print(layout_json(), end='')"`), and its
    plots name fields the forwarded topics' message types have."""
    import json
    from pathlib import Path

    from biped_bringup.foxglove_view import layout_json

    path = Path(__file__).resolve().parents[1] / "config" / "foxglove_layout.json"
    assert path.read_text() == layout_json()
    text = json.dumps(json.loads(path.read_text()))
    for topic in ("/ground_truth/odom", "/cmd_vel_stamped", "/foot_wrenches", "/ground_truth/foot_contact"):
        assert f'"{topic}.' in text and topic in FORWARD_TOPICS
