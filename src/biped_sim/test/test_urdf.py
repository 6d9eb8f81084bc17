"""The generated URDF against MuJoCo, link by link: masses, inertias, joint axes and limits, and forward
kinematics of every link and site frame (Pinocchio reading the URDF text, floating base included) at random
configurations of the scene the sim runs."""

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from biped_sim.robot_model import SPEED_LIMIT, TORQUE_LIMIT, load_model
from biped_sim.urdf import BASE_LINK, KinematicTree, load_robot_model, quat_mul, robot_urdf, urdf_of


@pytest.fixture(scope="module")
def urdf_text():
    return robot_urdf()


@pytest.fixture(scope="module")
def pin_model(urdf_text):
    return pin.buildModelFromXML(urdf_text, pin.JointModelFreeFlyer())


def _rot(quat_wxyz):
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(quat_wxyz, dtype=float))
    return m.reshape(3, 3)


def test_links_and_joints_named_like_the_mjcf(urdf_text):
    root = ET.fromstring(urdf_text)
    links = [el.get("name") for el in root.findall("link")]
    model = load_robot_model()
    bodies = [model.body(b).name for b in range(2, model.nbody)]
    assert links[0] == BASE_LINK and links[1:1 + len(bodies)] == bodies
    assert {"imu", "left_foot_site", "left_toe", "right_heel"} <= set(links)
    revolute = [el for el in root.findall("joint") if el.get("type") == "revolute"]
    assert [el.get("name") for el in revolute] == [model.joint(j).name for j in range(1, model.njnt)]
    for el in revolute:
        j = model.joint(el.get("name"))
        np.testing.assert_allclose([float(v) for v in el.find("axis").get("xyz").split()], j.axis)
        lim = el.find("limit")
        assert (float(lim.get("lower")), float(lim.get("upper"))) == pytest.approx(tuple(j.range))
        assert float(lim.get("effort")) == TORQUE_LIMIT and float(lim.get("velocity")) == SPEED_LIMIT
        assert float(el.find("dynamics").get("damping")) == pytest.approx(float(j.damping[0]))


def test_masses_and_inertias_match_mujoco(pin_model):
    model = load_robot_model()
    assert sum(i.mass for i in pin_model.inertias) == pytest.approx(float(np.sum(model.body_mass)), abs=1e-12)
    for b in range(1, model.nbody):
        name = BASE_LINK if b == 1 else model.body(b).name
        frame = pin_model.frames[pin_model.getFrameId(name)]
        # Pinocchio lumps a body into its parent joint's inertia: in this tree each joint carries one body
        inertia = pin_model.inertias[frame.parentJoint]
        assert inertia.mass == pytest.approx(float(model.body_mass[b]), abs=1e-12)
        np.testing.assert_allclose(inertia.lever, model.body_ipos[b], atol=1e-12)
        r = _rot(model.body_iquat[b])
        np.testing.assert_allclose(inertia.inertia, r @ np.diag(model.body_inertia[b]) @ r.T, atol=1e-12)


def test_joint_limits_match_pinocchio(pin_model):
    model = load_robot_model()
    for j in range(1, model.njnt):
        jid = pin_model.getJointId(model.joint(j).name)
        iq, iv = pin_model.idx_qs[jid], pin_model.idx_vs[jid]
        assert pin_model.lowerPositionLimit[iq] == pytest.approx(model.jnt_range[j, 0])
        assert pin_model.upperPositionLimit[iq] == pytest.approx(model.jnt_range[j, 1])
        assert pin_model.effortLimit[iv] == TORQUE_LIMIT and pin_model.velocityLimit[iv] == SPEED_LIMIT


def _random_qpos(model, rng):
    q = model.qpos0.copy()
    q[:3] = rng.uniform(-2.0, 2.0, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    for j in range(1, model.njnt):
        lo, hi = model.jnt_range[j]
        q[model.jnt_qposadr[j]] = rng.uniform(lo, hi)
    return q


def _pin_q(pin_model, model, qpos):
    q = np.zeros(pin_model.nq)
    q[:3] = qpos[:3]
    q[3:7] = qpos[[4, 5, 6, 3]]  # Pinocchio's free flyer: x, y, z, w
    for j in range(1, model.njnt):
        q[pin_model.idx_qs[pin_model.getJointId(model.joint(j).name)]] = qpos[model.jnt_qposadr[j]]
    return q


def test_forward_kinematics_of_every_link_and_site(pin_model):
    """Pinocchio on the URDF and MuJoCo on the sim's scene put every body and site at the same pose."""
    model = load_model()  # the scene the sim runs: floor + robot
    data = mujoco.MjData(model)
    tree = KinematicTree(model)
    pdata = pin_model.createData()
    rng = np.random.default_rng(7)
    for _ in range(5):
        data.qpos[:] = _random_qpos(model, rng)
        mujoco.mj_kinematics(model, data)
        pin.framesForwardKinematics(pin_model, pdata, _pin_q(pin_model, model, data.qpos))
        for b, link in tree.link_of_body.items():
            pose = pdata.oMf[pin_model.getFrameId(link)]
            np.testing.assert_allclose(pose.translation, data.xpos[b], atol=1e-9)
            np.testing.assert_allclose(pose.rotation, data.xmat[b].reshape(3, 3), atol=1e-9)
        for s, link in tree.site_links.items():
            pose = pdata.oMf[pin_model.getFrameId(link)]
            np.testing.assert_allclose(pose.translation, data.site_xpos[s], atol=1e-9)
            np.testing.assert_allclose(pose.rotation, data.site_xmat[s].reshape(3, 3), atol=1e-9)


def test_kinematic_tree_transforms_compose_to_mujoco():
    """KinematicTree.transforms (what /tf carries) composed from the trunk pose gives MuJoCo's body poses."""
    model = load_model()
    data = mujoco.MjData(model)
    tree = KinematicTree(model)
    rng = np.random.default_rng(3)
    data.qpos[:] = _random_qpos(model, rng)
    mujoco.mj_kinematics(model, data)
    xyz, quat = tree.transforms(data.qpos)
    world = {BASE_LINK: (data.xpos[tree.root_body], data.xquat[tree.root_body])}
    for j, p, q in zip(tree.revolute, xyz, quat, strict=True):
        pp, pq = world[j.parent]
        world[j.child] = (pp + _rot(pq) @ p, quat_mul(pq, q))
    for b, link in tree.link_of_body.items():
        np.testing.assert_allclose(world[link][0], data.xpos[b], atol=1e-12)
        np.testing.assert_allclose(_rot(world[link][1]), data.xmat[b].reshape(3, 3), atol=1e-12)


def test_unsupported_geometry_is_refused():
    spec = mujoco.MjSpec.from_string(
        '<mujoco><worldbody><body name="b"><freejoint name="root"/>'
        '<geom type="ellipsoid" size="0.1 0.2 0.3"/></body></worldbody>'
        '<custom><numeric name="joint_speed_limit" data="1"/></custom></mujoco>')
    with pytest.raises(Exception, match="ELLIPSOID"):
        urdf_of(spec.compile())
