"""biped teleop's core: keys step (vx, vy, wz) within mpc_node's limits, stop, gaits, quit; and the shell
refuses to start without a terminal (exit 2, one sentence, before ROS)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from biped_bringup.teleop import GAIT_KEYS, QUIT, Teleop, TeleopConfig, help_text
from biped_mpc.command import CommandConfig
from hypothesis import given
from hypothesis import strategies as st


def test_keys_step_each_axis() -> None:
    t = Teleop()
    assert t.press("w").twist == pytest.approx((0.1, 0.0, 0.0))
    assert t.press("W").twist == pytest.approx((0.2, 0.0, 0.0))  # case-insensitive
    assert t.press("a").twist == pytest.approx((0.2, 0.05, 0.0))
    assert t.press("e").twist == pytest.approx((0.2, 0.05, -0.1))
    assert t.press("s").twist == pytest.approx((0.1, 0.05, -0.1))
    assert t.press("d").twist == pytest.approx((0.1, 0.0, -0.1))
    assert t.press("q").twist == pytest.approx((0.1, 0.0, 0.0))
    assert t.press(" ").twist == (0.0, 0.0, 0.0)


def test_repeated_presses_stay_on_the_step_grid_and_clamp_at_the_limit() -> None:
    t = Teleop(limits=CommandConfig(max_vx=0.35))
    for _ in range(3):
        t.press("w")
    assert t.twist()[0] == 0.3  # exactly, not 0.30000000000000004
    a = t.press("w")
    assert a.twist == (0.35, 0.0, 0.0) and "limit 0.35" in a.note
    assert t.press("w").twist == (0.35, 0.0, 0.0)
    for _ in range(10):
        t.press("s")
    assert t.twist()[0] == -0.35


def test_stop_gait_quit_and_unknown_keys() -> None:
    t = Teleop()
    t.press("w")
    assert t.press("k").twist == (0.0, 0.0, 0.0)
    assert [t.press(k).gait for k in "1234"] == ["stand", "walk", "hop", "run"] == list(GAIT_KEYS.values())
    assert t.press("2").twist is None  # a gait key leaves the velocity alone
    assert t.press(QUIT).quit
    a = t.press("z")
    assert (a.twist, a.gait, a.quit) == (None, None, False) and "does nothing" in a.note


@given(st.lists(st.sampled_from(list("wsadqe k1234xz")), max_size=200))
def test_any_key_sequence_stays_within_the_mpc_limits(keys) -> None:
    lim = CommandConfig()
    t = Teleop(limits=lim)
    for k in keys:
        a = t.press(k)
        if a.twist is not None:
            assert abs(a.twist[0]) <= lim.max_vx and abs(a.twist[1]) <= lim.max_vy
            assert abs(a.twist[2]) <= lim.max_wz


def test_help_shows_the_limits_mpc_node_enforces() -> None:
    text = help_text(Teleop(limits=CommandConfig(max_vx=1.25, max_vy=0.4, max_wz=0.9)))
    assert "+-1.25 m/s" in text and "+-0.4 m/s" in text and "+-0.9 rad/s" in text
    assert "/cmd_vel" in text and "/gait_cmd" in text


def test_bad_steps_refused() -> None:
    with pytest.raises(ValueError, match="steps"):
        TeleopConfig(step_vx=0.0)


def test_refuses_without_a_terminal() -> None:
    r = subprocess.run([sys.executable, "-c", "import sys; from biped_bringup.cli import main; "
                        "sys.exit(main(['teleop']))"], stdin=subprocess.DEVNULL, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "needs an interactive terminal" in r.stderr
    assert r.stdout == ""
