"""The simulator core: command checks, saturation, fall, determinism, pushes, divergence."""

import math

import numpy as np
import pytest
from biped_sim.robot_model import TORQUE_LIMIT
from biped_sim.simulator import (
    CommandStatus,
    ImuNoise,
    Push,
    SimConfig,
    SimulationDiverged,
    Simulator,
    pushes_from_list,
)


def hold_pose_torques(sim: Simulator, kp: float = 60.0, kd: float = 2.0) -> np.ndarray:
    """A joint PD towards the home pose (keeps the robot up for a short while)."""
    s = sim.state()
    return kp * (sim._home_q - s.q) - kd * s.dq


@pytest.fixture
def sim():
    s = Simulator(SimConfig())
    s._home_q = s.state().q.copy()
    return s


def test_tick_and_state_shapes(sim):
    st = sim.state()
    assert st.tick == 0 and st.q.shape == st.dq.shape == st.tau.shape == (10,)
    assert st.quat.shape == (4,) and st.gyro.shape == st.accel.shape == (3,)
    np.testing.assert_allclose(st.quat, [1, 0, 0, 0], atol=1e-12)
    for _ in range(5):
        assert sim.step(np.zeros(10)) is CommandStatus.OK
    assert sim.tick == 5 and sim.t == pytest.approx(0.005)
    gt = sim.ground_truth()
    assert gt.pos.shape == gt.linvel.shape == gt.angvel.shape == (3,) and gt.tick == 5


def test_accelerometer_reads_specific_force_when_held(sim):
    """Standing under a holding PD the accelerometer reads ~ +g on the body z axis (specific force)."""
    for _ in range(300):
        sim.step(hold_pose_torques(sim))
    assert sim.state().accel[2] == pytest.approx(9.81, abs=1.0)


@pytest.mark.parametrize(
    ("bad", "status"),
    [
        ([np.nan] + [0.0] * 9, CommandStatus.REFUSED_NONFINITE),
        ([np.inf] * 10, CommandStatus.REFUSED_NONFINITE),
        ([0.0] * 9, CommandStatus.REFUSED_LENGTH),
        ([0.0] * 11, CommandStatus.REFUSED_LENGTH),
        ("abc", CommandStatus.REFUSED_NONFINITE),
    ],
)
def test_bad_commands_refused_counted_and_last_valid_held(sim, bad, status):
    good = np.full(10, 1.5)
    assert sim.step(good) is CommandStatus.OK
    assert sim.step(bad) is status
    assert sim.counters.refused_commands == 1
    assert sim.tick == 2  # the simulation advanced anyway
    np.testing.assert_allclose(sim.state().tau, good)  # the last valid command applied
    assert sim.step(np.zeros(10)) is CommandStatus.OK and sim.tick == 3


def test_refused_command_applies_zero_when_configured():
    sim = Simulator(SimConfig(hold_last_valid=False))
    sim.step(np.full(10, 2.0))
    sim.step([np.nan] * 10)
    np.testing.assert_allclose(sim.state().tau, 0.0)


def test_names_permutation_reordered_unknown_refused(sim):
    names = list(sim.joint_names)
    rev = names[::-1]
    tau = np.arange(10.0)
    assert sim.step(tau[::-1], names=rev) is CommandStatus.OK
    np.testing.assert_allclose(sim.state().tau, tau)  # back in model order
    assert sim.step(tau, names=names[:-1] + ["left_elbow"]) is CommandStatus.REFUSED_NAMES
    assert sim.step(tau, names=names[:-1] + [names[0]]) is CommandStatus.REFUSED_NAMES
    assert sim.step(tau, names=names[:9]) is CommandStatus.REFUSED_NAMES
    assert sim.counters.refused_commands == 3


def test_saturation(sim):
    cmd = np.array([100.0, -100.0, 33.5, -33.4, 0, 0, 0, 0, 0, 50.0])
    sim.step(cmd)
    tau = sim.state().tau
    assert tau.max() == TORQUE_LIMIT and tau.min() == -TORQUE_LIMIT
    assert tau[3] == -33.4 and tau[9] == TORQUE_LIMIT
    assert sim.counters.saturated == 3
    np.testing.assert_allclose(sim.data.actuator_force[sim.robot.actuator_idx], tau)


def test_fall_detected_with_zero_torque(sim):
    for _ in range(3000):
        sim.step(np.zeros(10))
        if sim.fallen:
            break
    assert sim.fallen
    ev = sim.pop_events()
    falls = [e for e in ev if e["event"] == "fall"]
    assert len(falls) == 1 and falls[0]["tick"] == sim.counters.fall_tick > 0
    assert falls[0]["height"] < 0.25 or falls[0]["tilt_deg"] > 60.0
    for _ in range(100):
        sim.step(np.zeros(10))
    assert not [e for e in sim.pop_events() if e["event"] == "fall"]  # reported once


def test_no_fall_while_held(sim):
    for _ in range(500):
        sim.step(hold_pose_torques(sim))
    assert not sim.fallen and sim.counters.fall_tick == -1


def run(config: SimConfig, n: int, seed: int = 7) -> np.ndarray:
    sim = Simulator(config)
    rng = np.random.default_rng(seed)
    out = np.empty((n, 10 + 10 + 3))
    for k in range(n):
        sim.step(rng.uniform(-10, 10, 10))
        s = sim.state()
        out[k] = np.concatenate([s.q, s.dq, s.gyro])
    return out


def test_determinism_same_torques_same_trajectory():
    cfg = SimConfig(imu_noise=ImuNoise(gyro=0.01, accel=0.1, orientation=0.01), seed=3)
    a, b = run(cfg, 800), run(cfg, 800)
    assert np.array_equal(a, b)
    c = run(SimConfig(imu_noise=ImuNoise(gyro=0.01, accel=0.1, orientation=0.01), seed=4), 800)
    assert not np.array_equal(a[:, 20:], c[:, 20:])  # the noise seed matters
    np.testing.assert_array_equal(a[:, :20], c[:, :20])  # but not the physics


def test_push_moves_the_trunk():
    def trunk_y_after(pushes):
        sim = Simulator(SimConfig(pushes=pushes))
        sim._home_q = sim.state().q.copy()
        for _ in range(300):
            sim.step(hold_pose_torques(sim))
        return sim.ground_truth(), sim.pop_events()

    calm, ev0 = trunk_y_after(())
    pushed, ev1 = trunk_y_after((Push(t=0.05, force=(0.0, 60.0, 0.0), duration=0.1),))
    assert pushed.linvel[1] - calm.linvel[1] > 0.1 or pushed.pos[1] - calm.pos[1] > 0.02
    assert [e for e in ev1 if e["event"] == "push"] == [
        {"event": "push", "t": pytest.approx(0.05), "tick": 50, "force": [0.0, 60.0, 0.0], "duration": 0.1}
    ]
    assert not [e for e in ev0 if e["event"] == "push"]


def test_push_parsing_and_validation():
    p = pushes_from_list([{"t": 1.0, "force": [0, 10, 0], "duration": 0.1}, [2.0, [5, 0, 0], 0.2]])
    assert p == (Push(1.0, (0.0, 10.0, 0.0), 0.1), Push(2.0, (5.0, 0.0, 0.0), 0.2))
    with pytest.raises(ValueError, match="duration"):
        pushes_from_list([{"t": 1.0, "force": [0, 10, 0], "duration": -1}])
    with pytest.raises(ValueError, match="unknown key"):
        pushes_from_list([{"t": 1.0, "force": [0, 10, 0], "duration": 1, "torque": 3}])
    with pytest.raises(ValueError, match="force"):
        pushes_from_list([{"t": 1.0, "force": [0, 10], "duration": 1}])


def test_config_validation():
    with pytest.raises(ValueError, match="fall_height"):
        SimConfig(fall_height=-1)
    with pytest.raises(ValueError, match="fall_tilt_deg"):
        SimConfig(fall_tilt_deg=math.nan)
    with pytest.raises(ValueError, match="gyro"):
        ImuNoise(gyro=-0.1)


def test_divergence_raises_instead_of_silent_reset(sim, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warnings to ./MUJOCO_LOG.TXT
    sim.step(np.zeros(10))
    sim.data.qvel[sim.robot.qvel_idx[3]] = 1e12  # a blow-up MuJoCo would otherwise auto-reset
    with pytest.raises(SimulationDiverged, match="tick"):
        sim.step(np.zeros(10))
    assert [e["event"] for e in sim.pop_events()] == ["divergence"]


def test_speed_violations_counted(sim):
    sim.data.qvel[sim.robot.qvel_idx[0]] = 30.0
    sim.step(np.zeros(10))
    assert sim.counters.speed_violations >= 1


def test_foot_contact_forces_carry_the_weight_and_vanish_in_the_air(sim):
    """Held in its home pose for 0.3 s the robot stands on both feet: the terrain's forces on the feet sum to
    the weight (the trunk does not touch) and point up; lifted 0.2 m, no foot has a contact force."""
    from biped_sim.simulator import CONTACT_FORCE_N

    for _ in range(300):
        sim.step(hold_pose_torques(sim))
    f = sim.foot_contact_forces()
    weight = float(sim.model.body_mass.sum()) * 9.81
    assert f.shape == (2, 3)
    assert np.all(f[:, 2] > CONTACT_FORCE_N)
    assert f[:, 2].sum() == pytest.approx(weight, rel=0.03)
    assert np.abs(f[:, :2]).max() < 0.1 * weight
    sim.data.qpos[sim.robot.root_pos.start + 2] += 0.2
    import mujoco

    mujoco.mj_forward(sim.model, sim.data)
    assert np.all(sim.foot_contact_forces() == 0.0)


def test_step_after_forward_is_mj_step_bit_for_bit():
    """The step skips the position and velocity stages its last mj_forward computed (mj_step2): the same
    trajectory, bit for bit, as a full mj_step every tick (which a state changed from outside takes)."""
    fast, full = Simulator(), Simulator()
    fast._home_q = full._home_q = fast.state().q.copy()
    for k in range(400):
        full._forwarded = b""  # as if changed from outside: mj_step
        tau = hold_pose_torques(fast) + 3.0 * np.sin(0.01 * k + np.arange(10))
        fast.step(tau)
        full.step(tau)
        assert fast.data.qpos.tobytes() == full.data.qpos.tobytes()
        assert fast.data.sensordata.tobytes() == full.data.sensordata.tobytes()
