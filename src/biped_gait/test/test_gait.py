"""Timing invariants of the gait scheduler, sampled at the 1 ms ticks the controller uses."""

import numpy as np
import pytest
from biped_gait.gait import GAITS, GaitScheduler, make_pattern

T = 0.30  # s, gait cycle
TICKS = np.arange(0, 3000) * 1e-3  # 10 cycles


def table(name: str) -> np.ndarray:
    g = GaitScheduler(make_pattern(name, T), 0.0)
    return np.array([g.contact(t) for t in TICKS])


@pytest.mark.parametrize("name, fraction", [("stand", 1.0), ("walk", 0.5), ("hop", 0.75), ("run", 0.35)])
def test_stance_fractions(name, fraction):
    c = table(name)
    np.testing.assert_allclose(c.mean(axis=0), fraction, atol=1e-12)


def test_walk_alternates_and_never_both_swing():
    c = table("walk")
    assert np.all(c.sum(axis=1) == 1)  # exactly one stance foot at every tick
    phase = (TICKS / T) % 1.0
    np.testing.assert_array_equal(c[:, 0], phase < 0.5 - 1e-9)
    # each leg's stance lasts 150 ticks, then the other leg's
    changes = np.flatnonzero(np.diff(c[:, 0].astype(int)))
    np.testing.assert_array_equal(np.diff(changes), 150)


def test_hop_flight_in_last_quarter():
    c = table("hop")
    phase = np.round((TICKS / T) % 1.0, 9)
    flight = ~c.any(axis=1)
    np.testing.assert_array_equal(flight, phase >= 0.75)
    np.testing.assert_array_equal(c[:, 0], c[:, 1])  # both feet together


def test_run_has_flight_phases_between_single_stances():
    c = table("run")
    phase = np.round((TICKS / T) % 1.0, 9)
    assert not np.any(c.all(axis=1))  # never double support
    flight = ~c.any(axis=1)
    expected = ((phase >= 0.35) & (phase < 0.5)) | (phase >= 0.85)
    np.testing.assert_array_equal(flight, expected)
    np.testing.assert_array_equal(c[:, 0], phase < 0.35)
    np.testing.assert_array_equal(c[:, 1], (phase >= 0.5) & (phase < 0.85))


@pytest.mark.parametrize("name", GAITS)
def test_horizon_contacts_consistent_with_contact(name):
    g = GaitScheduler(make_pattern(name, T), 0.0)
    for t in (0.0, 0.013, 0.149, 0.15, 0.271, 0.6):
        h = g.horizon_contacts(t, 0.03, 10)
        assert h.shape == (10, 2)
        np.testing.assert_array_equal(h, [g.contact(t + i * 0.03) for i in range(10)])


@pytest.mark.parametrize("name", GAITS)
def test_stance_fractions_match_a_fine_sampling(name):
    """Each step's stance share equals the share of 1 ms samples in stance, for legs in stance at the step's
    start; steps starting in swing are 0 (their touch-down is planned from the next step)."""
    g = GaitScheduler(make_pattern(name, T), 0.0)
    for t in (0.0, 0.21, 0.09, 0.6):
        frac = g.stance_fractions(t, 0.03, 10)
        contact = g.horizon_contacts(t, 0.03, 10)
        assert frac.shape == (10, 2)
        np.testing.assert_array_equal(frac > 0, contact)
        for i in range(10):
            fine = np.array([g.contact(t + i * 0.03 + j * 0.001) for j in range(30)])
            for leg in range(2):
                if contact[i, leg]:
                    # the stance samples up to the first swing sample: a lift-off within the step
                    share = np.argmin(fine[:, leg]) / 30 if not fine[:, leg].all() else 1.0
                    assert frac[i, leg] == pytest.approx(share, abs=1e-6), (t, i, leg)


def test_hop_liftoff_step_is_half_stance():
    """Hop: stance [0, 0.225) s of each 0.30 s cycle, so the MPC step from 0.21 s is half stance."""
    g = GaitScheduler(make_pattern("hop", T), 0.0)
    frac = g.stance_fractions(0.21, 0.03, 4)
    np.testing.assert_allclose(frac, [[0.5, 0.5], [0, 0], [0, 0], [1, 1]], atol=1e-6)


@pytest.mark.parametrize("name", ["walk", "hop", "run"])
def test_swing_info_consistent_and_monotone(name):
    g = GaitScheduler(make_pattern(name, T), 0.0)
    pattern = make_pattern(name, T)
    for leg in range(2):
        last_phase, last_start = -1.0, None
        for t in TICKS:
            info = g.swing_info(t, leg)
            assert info.in_swing == (not g.contact(t)[leg]), (t, leg)
            assert info.duration == pytest.approx((1 - pattern.stance_fraction[leg]) * T, abs=1e-12)
            assert 0.0 <= info.phase <= 1.0
            if info.in_swing:
                assert info.start <= t + 1e-9 < info.start + info.duration
                assert info.phase == pytest.approx((t - info.start) / info.duration, abs=1e-9)
                if info.start == last_start:
                    assert info.phase > last_phase  # strictly increasing within one swing
                last_phase, last_start = info.phase, info.start
            else:
                assert info.phase == 0.0 and info.start > t  # the next swing lies ahead
                assert g.time_to_touchdown(t, leg) == 0.0


def test_stand_never_swings():
    g = GaitScheduler(make_pattern("stand", T), 0.0)
    info = g.swing_info(1.234, 0)
    assert not info.in_swing and info.duration == 0.0


@pytest.mark.parametrize("t_request, t_switch", [(0.41, 0.6), (0.6, 0.6), (0.0, 0.0), (0.299, 0.3)])
def test_gait_change_only_at_cycle_boundary(t_request, t_switch):
    g = GaitScheduler(make_pattern("walk", T), 0.0)
    ref_walk = GaitScheduler(make_pattern("walk", T), 0.0)
    g.request("stand", t_request)
    for t in np.arange(round(t_request * 1000), 1200) * 1e-3:
        if t < t_switch - 1e-9:
            np.testing.assert_array_equal(g.contact(t), ref_walk.contact(t))
            assert g.phase(t) == pytest.approx(ref_walk.phase(t), abs=1e-9)
        else:
            np.testing.assert_array_equal(g.contact(t), [True, True])
    g.phase(1.2)  # contact() reads the schedule without changing it; phase() applies the pending change
    assert g.pattern.name == "stand" and g.start_time == pytest.approx(t_switch)


def test_stand_to_walk_then_run_keeps_swings_whole():
    """Changing gait while walking: every swing that starts is completed with its full duration."""
    g = GaitScheduler(make_pattern("stand", T), 0.0)
    g.request("walk", 0.05)
    c = []
    for k in range(2400):
        t = k * 1e-3
        if k == 1000:
            g.request("run", t)
        c.append(g.contact(t))
        g.phase(t)
    c = np.array(c)
    for leg in range(2):
        swing = (~c[:, leg]).astype(int)
        edges = np.flatnonzero(np.diff(swing))
        starts, ends = edges[swing[edges + 1] == 1], edges[swing[edges + 1] == 0]
        ends = ends[ends > starts[0]]
        lengths = ends[:len(starts)] - starts[:len(ends)]
        assert set(lengths.tolist()) <= {150, 195}, lengths  # walk swing 0.15 s, run swing 0.195 s
    assert np.all(c[:300].all(axis=1))  # the first cycle of stand is finished before walking
    assert not np.any((~c[300:1200]).all(axis=1))  # walking: never both feet in the air


def test_bad_gait_name_refused():
    with pytest.raises(ValueError, match="stand|walk|hop|run"):
        make_pattern("gallop")


def test_pending_gait_names_the_requested_change_until_it_starts():
    g = GaitScheduler(make_pattern("walk"), 0.0)
    assert g.pending_gait is None
    g.request("stand", 0.10)  # starts at the next cycle boundary, 0.30 s
    assert g.pending_gait == "stand"
    g.phase(0.29)
    assert g.pending_gait == "stand"
    g.phase(0.30)
    assert g.pending_gait is None and g.pattern.name == "stand"
