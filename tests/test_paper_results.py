"""Regression tests of the paper's results (issue 5's fast subset), judged from ground truth.

They run the shipped scenarios in the plain loop (`biped_bringup.loop_runner`: the graph's cores and timing
without DDS, ~5x faster than the graph) and fail if a result regresses beyond the figure
`biped loop <scenario>` gives today (quoted in each docstring as "loop: ...") by the margin stated at each
bound; the README's table has the same scenarios on the node graph (the same runs: commands are stamped).
No torque-limit (33.5 N m) and no joint-speed (21 rad/s) violation in any of them: on stairs too, where a foot
landing on a stair edge pivots (the low level's stance speed brake keeps its ankle under the limit).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from biped_bringup.loop_runner import run_scenario_loop
from biped_bringup.scenario import RANDOM_STAIRS_END_X, load_scenario, random_stairs_walk

SCENARIOS = Path(__file__).resolve().parents[1] / "src" / "biped_bringup" / "scenarios"


def run(name: str) -> dict:
    m = run_scenario_loop(load_scenario(SCENARIOS / f"{name}.yaml"))
    assert m["estimator"] == "kf" and m["sync"] == "plain_loop"
    return m


def test_ramp_fig9_velocity_tracking():
    """Fig. 9 ramp: loop: 0.020 m/s largest deviation (the graph the same, paper 0.076); bound 0.05 m/s
    (issue 5's aim)."""
    m = run("ramp_fig9")
    assert not m["fell"]
    assert m["vx_error_max_mps"] < 0.05
    assert m["vx_error_rms_mps"] < 0.02  # loop: 0.008, + 0.01
    assert m["joint_speed_limit_violations"] == 0
    assert m["torque_limit_violations"] == 0


def test_walk_0p5_tracks_and_respects_limits():
    """10 s at 0.5 m/s: loop: rms 0.005 m/s; bound 0.02. No torque or joint-speed violations."""
    m = run("walk_0p5")
    assert not m["fell"]
    assert m["vx_error_rms_mps"] < 0.02
    assert m["distance_x_m"] > 4.0  # 0.5 m/s for ~8.5 s after the ramp
    assert m["torque_limit_violations"] == 0
    assert m["joint_speed_limit_violations"] == 0
    assert m["estimator_velocity_rms_error_mps"] < 0.05  # loop: 0.01-0.02, + 0.03


def test_hop_in_place_has_flight_phases():
    """Hopping (Fig. 13): loop: flight fraction 0.23 (no contact force on either foot; the schedule's flight
    is 0.25); bound 0.15."""
    m = run("hop_in_place")
    assert not m["fell"]
    assert m["contact_source"] == "ground_truth_contact_forces"
    assert m["flight_time_fraction"] > 0.15
    assert m["torque_limit_violations"] == 0
    assert m["joint_speed_limit_violations"] == 0


def test_run_1p5_has_flight_phases_and_tracks():
    """Running at 1.5 m/s: loop: flight fraction 0.23 (schedule 0.30), largest deviation 0.039 m/s, trunk
    pitch at most 7.8 deg (8.7 before the MPC's flight inertia, planner flight_inertia), no limit violated;
    bounds: flight > 0.15, deviation < 0.08, pitch < 9 deg (with the attitude integral clamped at 0.10 rad
    instead of 0.2 it was 11.8)."""
    m = run("run_1p5")
    assert not m["fell"]
    assert m["flight_time_fraction"] > 0.15
    assert m["vx_error_max_mps"] < 0.08
    assert m["pitch_max_abs_deg"] < 9.0
    assert m["torque_limit_violations"] == 0
    assert m["joint_speed_limit_violations"] == 0


def test_run_2p5_has_flight_phases():
    """Running at 2.5 m/s on flat ground (beyond the paper; /cmd_vel's clamp max_vx is 2.5): loop: no fall,
    flight fraction 0.31 (schedule 0.30), largest deviation 0.146 m/s, rms 0.080, trunk pitch at most 17.5
    deg (17.2 before the flight steps' attitude increments and the flight speed limit), max 19.1 rad/s, no
    limit violated; bounds: flight > 0.25, deviation < 0.2, rms < 0.1, pitch < 19 deg, no torque or
    joint-speed violation."""
    m = run("run_2p5")
    assert not m["fell"]
    assert m["flight_time_fraction"] > 0.25
    assert m["vx_error_max_mps"] < 0.2
    assert m["vx_error_rms_mps"] < 0.1
    assert m["pitch_max_abs_deg"] < 19.0
    assert m["torque_limit_violations"] == 0
    assert m["joint_speed_limit_violations"] == 0


def test_hop_forward_0p4_pitch():
    """Forward hopping at 0.4 m/s: loop: trunk pitch at most 6.7 deg, mean -0.1 (16.8 and 2.4 before the
    lift-off step's stance share, the flight steps' attitude increments and the flight speed limit; 27.5 and
    9.5 before the MPC's flight inertia); bounds: pitch max < 8.5, mean < 2 deg, flight > 0.15, no limit
    violated."""
    m = run("hop_forward_0p4")
    assert not m["fell"]
    assert m["pitch_max_abs_deg"] < 8.5
    assert abs(m["pitch_mean_deg"]) < 2.0
    assert m["flight_time_fraction"] > 0.15
    assert m["torque_limit_violations"] == 0
    assert m["joint_speed_limit_violations"] == 0


def test_hop_forward_0p5_pitch():
    """Forward hopping at 0.5 m/s, the paper's test: loop: no fall, trunk pitch at most 9.56 deg (during the
    ramp, 1.2-1.8 s; -6.3 to +6.5 deg after it), max 19.0 rad/s, 32.1 N m (it fell at 2.70 s pitching 59 deg
    before mpc_node fractional_contact, leg_momentum_substeps and lowlevel_node flight_soft_speed_limit;
    with two of the three 12.7 to 23.8 deg); bound: the issue's aim, pitch max <= 10 deg (a margin of only
    0.44 deg), flight > 0.15, no limit violated."""
    m = run("hop_forward_0p5")
    assert not m["fell"]
    assert m["pitch_max_abs_deg"] <= 10.0
    assert m["flight_time_fraction"] > 0.15
    assert m["torque_limit_violations"] == 0
    assert m["joint_speed_limit_violations"] == 0


def test_walk_2p0_beyond_the_paper():
    """2.0 m/s on flat ground: loop: no fall, largest deviation 0.068 m/s, max 17.6 rad/s, trunk pitch at
    most 9.1 deg; bounds: deviation < 0.1, pitch < 11.5 deg (with the attitude integral clamped at 0.10 rad
    the trunk pitched 13.4 deg nose-down), no torque or joint-speed violation."""
    m = run("walk_2p0")
    assert not m["fell"]
    assert m["vx_error_max_mps"] < 0.1
    assert m["pitch_max_abs_deg"] < 11.5
    assert m["torque_limit_violations"] == 0
    assert m["joint_speed_limit_violations"] == 0


def test_random_stairs_at_1p6_pass_rate():
    """Blind at the paper's 1.6 m/s over random stairs within the paper's bounds, seeds 0-9 (the figure of
    `biped sweep src/biped_bringup/scenarios/sweeps/random_stairs_1p6.yaml --seeds 0-9`), with the defaults:
    the feet's contact switches and the late reach (`lowlevel_node.late_extend_speed` 1.0 m/s: a foot still
    in the air at its scheduled touch-down reaches down for the lower stair instead of taking the stance
    wrench): loop: 10/10 cross, no sample above 21 rad/s or 33.5 N m (seeds 0-59: 57/60, 2000-2199: 198/200;
    README Results); bounds: at least 9 cross, none of the crossing runs above either limit."""
    passed = 0
    for seed in range(10):
        m = run_scenario_loop(random_stairs_walk(seed, 1.6))
        crossed = (not m["fell"]) and m["distance_x_m"] > RANDOM_STAIRS_END_X
        passed += crossed
        if crossed:
            assert m["joint_speed_limit_violations"] == 0 and m["torque_limit_violations"] == 0
        assert m["torque_limit_violations"] == 0
    assert passed >= 9


def test_random_stairs_at_1p6_without_the_late_reach():
    """The same seeds 0-9 without the late reach (`late_extend_speed=0`, the defaults before session 10):
    loop: 8/10 cross, the crossing runs with no sample above 21 rad/s; bounds: at least 6 cross, together
    fewer than 10 samples above 21 rad/s. Over 60 seeds 56 cross (49 before the swing force cap and the
    stumble reflex; README Results)."""
    passed, fast = 0, 0
    for seed in range(10):
        m = run_scenario_loop(random_stairs_walk(seed, 1.6), overrides={"lowlevel_node":
                                                                        {"late_extend_speed": 0.0}})
        crossed = (not m["fell"]) and m["distance_x_m"] > RANDOM_STAIRS_END_X
        passed += crossed
        fast += m["joint_speed_limit_violations"] if crossed else 0
        assert m["torque_limit_violations"] == 0
    assert passed >= 6
    assert fast < 10


def test_paper_stairs_crossed_blind_at_1p6():
    """The paper's headline: its 2.4 m of stairs (config/terrain_paper_stairs.yaml), blind, at 1.6 m/s: loop:
    crosses, max joint speed 18.3 rad/s, largest forward-velocity deviation 0.152 m/s (0.172 without the
    late reach), trunk pitch at most 19.8 deg (19.4 without it; 32.1 before the swing force cap and the
    stumble reflex); bounds: no fall, past
    the last stair (x > 3.4 m), no torque or joint-speed violation. One terrain is decided by a few landings
    (it fell before the stance speed brake), hence also the pass rate above."""
    m = run("stairs_1p6")
    assert not m["fell"]
    assert m["distance_x_m"] > 3.4
    assert m["torque_limit_violations"] == 0
    assert m["joint_speed_limit_violations"] == 0


def test_turn_1p0_walk_0p5_keeps_the_forward_speed():
    """Turning at 1 rad/s while walking 0.5 m/s: loop: largest forward deviation 0.027 m/s, rms 0.014, lateral
    rms 0.016, and over the steady part (t >= 2.5 s) a mean forward error of -0.011 m/s (`python
    scripts/forward_lag.py`; before the placement's centrifugal term: 0.104 / 0.069 / 0.061, mean +0.086);
    bounds: largest forward deviation < 0.05 m/s (issue 15's lag aim), rms < 0.025, lateral rms < 0.03, no
    limit violated. The largest centred-window deviation bounds the steady mean error too."""
    m = run("turn_1p0_walk_0p5")
    assert not m["fell"]
    assert m["vx_error_max_mps"] < 0.05
    assert m["vx_error_rms_mps"] < 0.025
    assert m["vy_error_rms_mps"] < 0.03
    assert m["torque_limit_violations"] == 0
    assert m["joint_speed_limit_violations"] == 0


def test_push_recovery():
    """A lateral 30 N push for 0.1 s at 3 s while walking at 0.5 m/s: no fall (loop: max 15.6 rad/s)."""
    m = run("push_recovery")
    assert not m["fell"]
    assert m["torque_limit_violations"] == 0
    assert m["joint_speed_limit_violations"] == 0


def test_push_90n_from_every_direction():
    """90 N for 0.1 s (9 N s: ~0.76 m/s on 11.84 kg) at 3 s while walking 0.5 m/s, from the 8 directions
    (the figure of `biped sweep src/biped_bringup/scenarios/push_recovery.yaml --grid push.magnitude=90
    --grid push.direction_deg=0,45,90,135,180,225,270,315`): loop: 8/8 recovered (6/8 before the lateral
    swing force cap was lifted after pushes, `lowlevel_node.swing_force_limit_axes`; the 4 onsets 3.0-3.225 s:
    31/32, before 25/32; the late reach, off while the trunk moves sideways faster than 0.3 m/s, keeps both:
    without that limit 26/32 at 3 s over 60-105 N and 28/32 over the onsets); bound: at least 7 of 8, no
    torque-limit violation."""
    import yaml
    from biped_bringup.sweep_variants import Variant, variant_scenario

    raw = yaml.safe_load((SCENARIOS / "push_recovery.yaml").read_text())
    recovered = 0
    for i, direction in enumerate(range(0, 360, 45)):
        variant = Variant(i, None, ("push.magnitude=90", f"push.direction_deg={direction}"))
        scenario, overrides = variant_scenario(raw, variant)
        m = run_scenario_loop(scenario, overrides=overrides)
        recovered += not m["fell"]
        assert m["torque_limit_violations"] == 0
    assert recovered >= 7


@pytest.mark.parametrize("name", ["pitch10_model3", "roll10_model3"])
def test_model3_posture(name):
    """Model 3 reaches a 10 deg pitch / roll target and holds it (loop: peak 11.0 deg; overshoot bound
    1.5)."""
    m = run(name)
    assert not m["fell"]
    key = "pitch_max_abs_deg" if "pitch" in name else "roll_max_abs_deg"
    assert 9.0 < m[key] < 11.5


def test_paper_stairs_crossed_blind_at_0p5():
    """The paper's 2.4 m of stairs, blind, at 0.5 m/s: loop: crosses, max joint speed 16.2 rad/s; bounds: no
    fall, past the last stair (x > 3.4 m), no torque or joint-speed violation."""
    m = run("stairs_0p5")
    assert not m["fell"]
    assert m["distance_x_m"] > 3.4
    assert m["torque_limit_violations"] == 0
    assert m["joint_speed_limit_violations"] == 0
