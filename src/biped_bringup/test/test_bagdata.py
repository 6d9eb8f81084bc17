"""bagdata: the foot-contact sources of a bag, on small synthetic bags built from real message types.

A bag ``biped run`` records has /ground_truth/foot_contact; one recorded with fewer topics (the recorder's
``topics`` parameter) falls back to forward kinematics of the ground-truth pose and joint angles, and one
without /joint_states to the estimator's assumed contact. The kinematic case uses the robot's ``home``
keyframe (both soles on the floor) and the same joints with the trunk 0.1 m higher (both soles in the air),
on flat ground and on a 0.1 m step under the feet.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from biped_bringup.bagdata import CONTACT_HEIGHT_M, bag_data
from biped_bringup.bagio import make_typestore
from biped_bringup.scenario import scenario_from_dict

TS = make_typestore()
T = TS.types
N = 10  # ticks: 0-4 standing at home, 5-9 the same joints with the trunk raised by LIFT
LIFT = 0.1  # m
STEP = {"type": "stairs",
        "stairs": {"start_x": -1.0, "width": 2.0, "steps": [{"length": 2.0, "height": LIFT}]}}


def _header(k: int) -> Any:
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=k * 1_000_000),
                                    frame_id="odom")


def _v3(x: float, y: float, z: float) -> Any:
    return T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)


@pytest.fixture(scope="module")
def home() -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """(joint names, trunk position (3,), quaternion wxyz (4,), joint angles (10,)) of the home keyframe."""
    pytest.importorskip("mujoco")
    from biped_sim import robot_model

    _, data, rm = robot_model.load()
    return (list(rm.joint_names), data.qpos[rm.root_pos].copy(), data.qpos[rm.root_quat].copy(),
            data.qpos[rm.qpos_idx].copy())


def synthetic_bag(home: tuple, z_offset: float = 0.0, joint_states: bool = True,
                  force_contact: bool = False) -> dict[str, list[tuple[float, Any]]]:
    """``bagio.read_bag``-shaped dict: odom (trunk at home + z_offset, + LIFT from tick 5), joint states,
    the estimator's contact [left down, right up], and optionally the simulator's contact [up, up]."""
    names, pos, quat, q = home
    bag: dict[str, list[tuple[float, Any]]] = {k: [] for k in ("/ground_truth/odom", "/state_estimate")}
    if joint_states:
        bag["/joint_states"] = []
    if force_contact:
        bag["/ground_truth/foot_contact"] = []
    for k in range(N):
        z = pos[2] + z_offset + (LIFT if k >= N // 2 else 0.0)
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=pos[0], y=pos[1], z=z),
            orientation=T["geometry_msgs/msg/Quaternion"](w=quat[0], x=quat[1], y=quat[2], z=quat[3]))
        odom = T["nav_msgs/msg/Odometry"](
            header=_header(k), child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](linear=_v3(0, 0, 0), angular=_v3(0, 0, 0)),
                covariance=np.zeros(36)))
        bag["/ground_truth/odom"].append((k * 1e-3, odom))
        if joint_states:
            js = T["sensor_msgs/msg/JointState"](header=_header(k), name=names, position=q.copy(),
                                                 velocity=np.zeros(len(q)), effort=np.zeros(len(q)))
            bag["/joint_states"].append((k * 1e-3, js))
        est = T["biped_msgs/msg/BipedState"](
            header=_header(k), tick=k, source="kf", pose=pose, linear_velocity=_v3(0, 0, 0),
            angular_velocity=_v3(0, 0, 0), name=names, position=q.copy(), velocity=np.zeros(len(q)),
            foot_contact=np.array([True, False]), foot_switch=np.array([], dtype=bool), auth="")
        bag["/state_estimate"].append((k * 1e-3, est))
        if force_contact:
            fc = T["biped_msgs/msg/FootContacts"](
                header=_header(k), tick=k, in_contact=np.array([False, False]),
                force=[_v3(0, 0, 0), _v3(0, 0, 0)], contact_threshold=1.0)
            bag["/ground_truth/foot_contact"].append((k * 1e-3, fc))
    return bag


def test_home_keyframe_soles_within_the_contact_height(home) -> None:
    from biped_sim import robot_model

    _, data, rm = robot_model.load()
    z = [data.site_xpos[rm.site_ids[f]][2] for f in ("left_foot", "right_foot")]
    assert all(abs(h) < CONTACT_HEIGHT_M for h in z), z  # the premise of the kinematic cases below


def test_kinematic_contact_on_flat_ground(home) -> None:
    d = bag_data(synthetic_bag(home), None)
    assert d.contact_source == "ground_truth_kinematics"
    np.testing.assert_array_equal(d.contact_t, np.arange(N) * 1e-3)
    expected = np.repeat([[True, True], [False, False]], N // 2, axis=0)
    np.testing.assert_array_equal(d.contact, expected)


def test_kinematic_contact_uses_the_scenario_terrain(home) -> None:
    scen = scenario_from_dict({"name": "step", "duration": 1.0, "gait": "stand", "model": 3,
                               "commands": [{"t": 0.0}], "terrain": STEP})
    # the trunk LIFT higher, on a LIFT step: standing on the step at ticks 0-4, in the air at 5-9
    d = bag_data(synthetic_bag(home, z_offset=LIFT), scen)
    assert d.contact_source == "ground_truth_kinematics"
    np.testing.assert_array_equal(d.contact, np.repeat([[True, True], [False, False]], N // 2, axis=0))
    # the same bag measured without the step: never in contact
    d_flat = bag_data(synthetic_bag(home, z_offset=LIFT), None)
    assert not d_flat.contact.any()


def test_estimator_contact_without_joint_states(home) -> None:
    d = bag_data(synthetic_bag(home, joint_states=False), None)
    assert d.contact_source == "estimator"
    np.testing.assert_array_equal(d.contact, np.tile([True, False], (N, 1)))
    np.testing.assert_array_equal(d.contact_t, d.est_t)


def test_simulator_contact_forces_win(home) -> None:
    d = bag_data(synthetic_bag(home, force_contact=True), None)
    assert d.contact_source == "ground_truth_contact_forces"
    assert not d.contact.any()  # the force topic's [False, False], not the kinematics' True at ticks 0-4


def test_odometry_twist_is_read_in_the_child_frame(home) -> None:
    """nav_msgs/Odometry: the twist is in child_frame_id (base_link). A trunk yawed by 90 deg moving along
    its own x axis at 1 m/s moves along the world's y axis; its body yaw rate is the world one."""
    bag = synthetic_bag(home)
    yaw90 = T["geometry_msgs/msg/Quaternion"](w=np.sqrt(0.5), x=0.0, y=0.0, z=np.sqrt(0.5))
    for _, odom in bag["/ground_truth/odom"]:
        odom.pose.pose.orientation = yaw90
        odom.twist.twist.linear = _v3(1.0, 0.0, 0.0)
        odom.twist.twist.angular = _v3(0.0, 0.0, 0.3)
    d = bag_data(bag, None)
    np.testing.assert_allclose(d.vel_world, np.tile([0.0, 1.0, 0.0], (N, 1)), atol=1e-12)
    np.testing.assert_allclose(d.yaw_rate, 0.3, atol=1e-12)


def test_a_republished_tick_counts_once(home) -> None:
    """The sim re-publishes tick 0 until its subscribers match (and the controller answers each copy): the
    series hold each stamp once, the first copy received, whatever the number of copies."""
    bag = synthetic_bag(home, force_contact=True)
    ref = bag_data(bag, None)
    for topic in ("/ground_truth/odom", "/joint_states", "/state_estimate", "/ground_truth/foot_contact"):
        first = bag[topic][0]
        bag[topic] = [first, first, *bag[topic][1:], first]  # two more copies of tick 0, one arriving late
    d = bag_data(bag, None)
    assert len(d.t) == len(ref.t) == N and np.array_equal(d.t, ref.t) and np.array_equal(d.pos, ref.pos)
    assert np.array_equal(d.js_t, ref.js_t) and np.array_equal(d.est_t, ref.est_t)
    assert np.array_equal(d.contact_t, ref.contact_t)
