"""The linear Kalman filter on sensor data recorded from a closed-loop run (plain loop: BipedController with
the MuJoCo simulator core), judged against the simulator's ground truth."""

from dataclasses import dataclass

import numpy as np
import pytest
from biped_mpc.controller import BipedController, ControllerConfig, estimator_contact
from biped_mpc.estimator import EstimatorConfig, StateEstimator
from biped_mpc.kinematics import BipedKinematics
from biped_mpc.planner import PlannerConfig
from biped_sim.simulator import Simulator

STAND_TICKS = 600  # stand 0.6 s, then walk in place 0.3 s, then walk forward at 0.3 m/s
FORWARD_TICK = 900
N_TICKS = 2500


@dataclass
class Recording:
    sensors: list  # SimState per tick
    contact: np.ndarray  # (n, 2) trust given to the estimator
    est_pos: np.ndarray  # (n, 3)
    est_vel: np.ndarray
    true_pos: np.ndarray
    true_vel: np.ndarray
    fallen: bool


@pytest.fixture(scope="module")
def recording() -> Recording:
    sim = Simulator()
    ctl = BipedController(ControllerConfig(planner=PlannerConfig(gait="stand")))
    sensors, contact, ep, ev, tp, tv = [], [], [], [], [], []
    for k in range(N_TICKS):
        s = sim.state()
        gt = sim.ground_truth()
        if k == STAND_TICKS:
            ctl.planner.request_gait("walk", k * 1e-3)
        cmd = (0.3, 0.0, 0.0) if k >= FORWARD_TICK else (0.0, 0.0, 0.0)
        contact.append(estimator_contact(ctl.plan, k * 1e-3))  # what estimate_state will use
        tau = ctl.step(k, s.q, s.dq, s.quat, s.gyro, s.accel, cmd, (0.0, 0.0))
        sensors.append(s)
        ep.append(ctl.estimate.position)
        ev.append(ctl.estimate.linear_velocity)
        tp.append(gt.pos)
        tv.append(gt.linvel)
        sim.step(tau)
    return Recording(sensors, np.array(contact), np.array(ep), np.array(ev), np.array(tp), np.array(tv),
                     sim.fallen)


def rms(err: np.ndarray) -> float:
    return float(np.sqrt((err**2).sum(axis=1).mean()))


def test_run_walked(recording):
    assert not recording.fallen
    assert recording.contact[STAND_TICKS + 200:].min() == 0.0  # feet did swing
    # it moved forward: the estimator is judged on a moving robot, not only at rest
    assert recording.true_pos[-1, 0] - recording.true_pos[FORWARD_TICK, 0] > 0.25


def test_velocity_rms_against_ground_truth(recording):
    err = recording.est_vel - recording.true_vel
    assert rms(err[:STAND_TICKS]) < 0.005  # standing: measured 0.0027 m/s
    assert rms(err[STAND_TICKS:]) < 0.05  # walking: measured 0.044 m/s
    assert rms(err[FORWARD_TICK:, :2]) < 0.05  # horizontal, walking forward: measured 0.044 m/s


def test_position_drift_bounded(recording):
    err = recording.est_pos - recording.true_pos
    assert np.abs(err[:STAND_TICKS]).max() < 1e-3
    assert np.abs(err[:, :2]).max() < 0.04  # m over 2.5 s, measured 0.029
    assert np.abs(err[:, 2]).max() < 0.035  # m, measured 0.028 (no height measurement)


def replay(rec: Recording, est: StateEstimator, ticks: range) -> tuple[np.ndarray, np.ndarray]:
    pos, vel = [], []
    for k in ticks:
        s = rec.sensors[k]
        out = est.update(k, s.q, s.dq, s.quat, s.gyro, s.accel, rec.contact[k])
        pos.append(out.position)
        vel.append(out.linear_velocity)
    return np.array(pos), np.array(vel)


def test_replay_reproduces_the_closed_loop_estimate(recording):
    est = StateEstimator(EstimatorConfig(), BipedKinematics())
    pos, vel = replay(recording, est, range(N_TICKS))
    np.testing.assert_allclose(pos, recording.est_pos, atol=1e-12)
    np.testing.assert_allclose(vel, recording.est_vel, atol=1e-12)


@pytest.mark.parametrize("start", [0, 1500])
def test_wrong_initial_velocity_converges(recording, start):
    """Started 0.62 m/s off (uncertain: P_v = 1 (m/s)^2), standing or mid-walk (tick 1500 is a moment with no
    trusted foot: nothing corrects it until a foot is anchored), the filter converges onto the well-started
    one: within 0.05 m/s 100 ticks after the first anchored foot, within 0.01 m/s after 300 ticks."""
    est = StateEstimator(EstimatorConfig(), BipedKinematics())
    rec = recording
    s = rec.sensors[start]
    legs = est.kin.update(np.zeros(3), s.quat, s.q)
    feet = np.array([legs[leg].foot_pos for leg in ("left", "right")]) + rec.true_pos[start]
    est.reset(rec.true_pos[start], feet)
    est.s[3:6] = rec.true_vel[start] + np.array([0.5, -0.3, 0.2])
    est.p[3:6, 3:6] = np.eye(3)
    n = 600
    window = slice(start, start + n)
    _, vel = replay(rec, est, range(start, start + n))
    to_ref = np.linalg.norm(vel - rec.est_vel[window], axis=1)
    anchored = int(np.flatnonzero(rec.contact[window].max(axis=1) >= 1.0)[0])
    assert anchored < 60
    if anchored > 0:
        assert to_ref[anchored - 1] > 0.5  # unanchored, the wrong velocity persists
    assert to_ref[anchored + 100] < 0.05
    assert np.all(to_ref[300:] < 0.01)
    truth = rec.true_vel[start + 300:start + n]
    assert rms(vel[300:] - truth) < rms(rec.est_vel[start + 300:start + n] - truth) + 0.005


def test_mahalanobis3_is_the_quadratic_form_of_the_inverse():
    """The slip gate's x^T (P + n I)^-1 x in Python floats equals numpy's solve to round-off, and a matrix
    that is not positive definite gives inf (the gate then rejects the foot)."""
    from biped_mpc.estimator import mahalanobis3

    rng = np.random.default_rng(7)
    for _ in range(200):
        a = rng.normal(size=(3, 3))
        p = a @ a.T * rng.uniform(1e-6, 1.0)
        noise = rng.uniform(0.0, 1e-2)
        x = rng.normal(size=3)
        ref = x @ np.linalg.solve(p + noise * np.eye(3), x)
        assert mahalanobis3(p.tolist(), noise, x.tolist()) == pytest.approx(ref, rel=1e-9)
    assert mahalanobis3([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]], 0.0, [1.0, 0.0, 0.0]) == np.inf
    assert mahalanobis3([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], 0.0, [1.0, 0.0, 0.0]) == np.inf


def test_skipped_ticks_are_predicted_over_their_time(recording):
    """A realtime graph that cannot keep up skips states: the filter updated on two ticks of three (the
    estimator_node's share in a loaded realtime run) predicts over the elapsed ticks, so its position keeps
    up with the trunk's (a one-tick predict per update integrated only two thirds of the walk: 0.11 m behind
    after 2.5 s, and the MPC walked 0.15 m/s too fast to catch up)."""
    est = StateEstimator(EstimatorConfig(), BipedKinematics())
    ticks = [k for k in range(N_TICKS) if k % 3 != 2]
    pos, vel = replay(recording, est, ticks)  # type: ignore[arg-type]
    err = pos - recording.true_pos[ticks]
    assert np.abs(err[:, :2]).max() < 0.04  # m, as the full-rate filter (test_position_drift_bounded)
    assert np.abs(pos[-1] - recording.est_pos[-1]).max() < 0.01  # m, next to the full-rate estimate
    assert rms((vel - recording.true_vel[ticks])[FORWARD_TICK * 2 // 3:, :2]) < 0.05


def test_a_tick_gap_is_capped_at_max_gap_ticks():
    """After a long silence the predict spans at most MAX_GAP_TICKS (no stale acceleration integrated over
    seconds): a gap of 5000 ticks gives the filter of a gap of MAX_GAP_TICKS, and that one differs from a
    one-tick step. The filter at rest sees 1 m/s^2 more forward (its accelerometer), no anchored foot."""
    from biped_mpc.estimator import MAX_GAP_TICKS

    s = Simulator().state()
    accel = s.accel + np.array([1.0, 0.0, 0.0])

    def after_gap(gap: int) -> np.ndarray:
        est = StateEstimator(EstimatorConfig(), BipedKinematics())
        est.update(0, s.q, s.dq, s.quat, s.gyro, accel, np.zeros(2))
        est.update(gap, s.q, s.dq, s.quat, s.gyro, accel, np.zeros(2))
        return est.s.copy()

    np.testing.assert_array_equal(after_gap(5000), after_gap(MAX_GAP_TICKS))
    assert after_gap(MAX_GAP_TICKS)[3] - after_gap(1)[3] > 0.5 * (MAX_GAP_TICKS - 1) * 1e-3  # m/s
