"""The MJCF against the paper's Tables I and II; 10 s under random torques without MuJoCo warnings."""

import mujoco
import numpy as np
import pytest
from biped_sim.robot_model import SPEED_LIMIT, TORQUE_LIMIT, RobotModel
from biped_sim.simulator import SimConfig, Simulator

from biped_sim import robot_model

JOINTS = tuple(
    f"{side}_{j}" for side in ("left", "right") for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle")
)


@pytest.fixture(scope="module")
def loaded():
    return robot_model.load()


def test_joint_order_and_named_indices(loaded):
    model, data, r = loaded
    assert r.joint_names == JOINTS
    for i, name in enumerate(JOINTS):
        j = model.joint(name)
        assert r.qpos_idx[i] == j.qposadr[0]
        assert r.qvel_idx[i] == j.dofadr[0]
        assert model.actuator(int(r.actuator_idx[i])).trnid[0] == j.id
    assert r.actuator_names == JOINTS


def test_constants_match_actuators(loaded):
    model, _, _ = loaded
    assert TORQUE_LIMIT == 33.5 and SPEED_LIMIT == 21.0
    np.testing.assert_allclose(model.actuator_ctrlrange, np.tile([-TORQUE_LIMIT, TORQUE_LIMIT], (10, 1)))


def test_masses_and_trunk_inertia(loaded):
    model, _, r = loaded
    assert r.total_mass() == pytest.approx(11.84, abs=1e-9)
    trunk = model.body("trunk")
    assert trunk.mass[0] == pytest.approx(9.84)
    np.testing.assert_allclose(trunk.inertia, [0.0443, 0.0535, 0.0214], atol=1e-9)
    box = [g for g in range(model.ngeom) if model.geom_bodyid[g] == trunk.id and model.geom_type[g] == 6]
    assert len(box) == 2  # the visual box and the collision box (it stops the trunk in a fall)
    for g in box:
        np.testing.assert_allclose(2 * model.geom_size[g], [0.114, 0.194, 0.247], atol=1e-9)


@pytest.mark.parametrize("side", ["left", "right"])
def test_leg_lengths(loaded, side):
    model, data, _ = loaded
    d = mujoco.MjData(model)
    d.qpos[:] = model.qpos0
    mujoco.mj_forward(model, d)  # straight legs, trunk upright
    hip = d.xanchor[model.joint(f"{side}_hip_pitch").id]
    knee = d.xanchor[model.joint(f"{side}_knee").id]
    ankle = d.xanchor[model.joint(f"{side}_ankle").id]
    assert np.linalg.norm(knee - hip) == pytest.approx(0.2, abs=1e-9)  # thigh
    assert np.linalg.norm(ankle - knee) == pytest.approx(0.2, abs=1e-9)  # calf
    toe, heel = d.site(f"{side}_toe").xpos, d.site(f"{side}_heel").xpos
    assert toe[0] - ankle[0] == pytest.approx(0.09, abs=1e-9)
    assert ankle[0] - heel[0] == pytest.approx(0.05, abs=1e-9)


def test_home_keyframe_stands_on_the_floor(loaded):
    model, _, r = loaded
    d = mujoco.MjData(model)
    r.reset_home(d)
    assert d.qpos[r.root_pos][2] == pytest.approx(0.5)
    for s in robot_model.FOOT_SITES:
        assert abs(d.site(s).xpos[2]) < 1e-3, s  # sole points on the floor (z = 0)
    # and the feet touch it: contacts between the floor and each foot geom
    mujoco.mj_forward(model, d)
    floor = model.geom("floor").id
    touching = {
        int(d.contact.geom[i][1 - list(d.contact.geom[i]).index(floor)])
        for i in range(d.ncon)
        if floor in d.contact.geom[i]
    }
    assert {model.geom("left_foot").id, model.geom("right_foot").id} <= touching


def test_model_error_on_missing_name():
    spec = mujoco.MjSpec.from_file(str(robot_model.SCENE_XML))
    spec.delete(spec.key("home"))
    with pytest.raises(robot_model.ModelError, match="home"):
        RobotModel(spec.compile())


def test_ten_seconds_of_random_torques_without_warnings():
    """Smoothed random torques within the limits for 10 s (10 000 steps): no MuJoCo warning, finite state.

    Simulator.step raises SimulationDiverged on any new MuJoCo warning; the warning counters are checked too.
    """
    sim = Simulator(SimConfig())
    rng = np.random.default_rng(1)
    tau = np.zeros(10)
    for _ in range(10_000):
        tau = 0.98 * tau + 0.02 * rng.uniform(-TORQUE_LIMIT, TORQUE_LIMIT, 10)  # ~50 ms low-pass
        sim.step(tau)
    assert sim.tick == 10_000
    assert int(sim.data.warning.number.sum()) == 0
    assert np.all(np.isfinite(sim.data.qpos)) and np.all(np.isfinite(sim.data.qvel))
    assert sim.counters.saturated == 0


def test_robot_constants_are_read_from_the_mjcf() -> None:
    """The controller's physical constants (paper Tables I-II) come from biped.xml, not from literals."""
    from biped_sim.robot_model import robot_constants

    c = robot_constants()
    assert c.mass == 11.84 and c.trunk_inertia == (0.0443, 0.0535, 0.0214)
    assert c.torque_limit == 33.5 and c.speed_limit == 21.0 and (c.l_toe, c.l_heel) == (0.09, 0.05)


def test_robot_constants_refuse_an_incomplete_model() -> None:
    import mujoco
    import pytest
    from biped_sim.robot_model import ROBOT_XML, ModelError, robot_constants_of

    spec = mujoco.MjSpec.from_file(str(ROBOT_XML))
    spec.delete(spec.numeric("joint_speed_limit"))
    with pytest.raises(ModelError, match="joint_speed_limit"):
        robot_constants_of(spec.compile())
    spec = mujoco.MjSpec.from_file(str(ROBOT_XML))
    spec.actuators[3].ctrlrange = [-20.0, 20.0]
    with pytest.raises(ModelError, match="ctrlrange"):
        robot_constants_of(spec.compile())
