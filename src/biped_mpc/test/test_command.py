"""The /cmd_vel conditioning: limits, acceleration limit, refusal of non-finite input, silence timeout."""

import math

import numpy as np
import pytest
from biped_mpc.command import CommandConfig, CommandFilter

CFG = CommandConfig(max_vx=2.0, max_vy=0.5, max_wz=1.5, max_accel=(1.5, 1.0, 3.0), timeout=1.0)
DT = 0.03


def run(f: CommandFilter, t0: float, t1: float) -> np.ndarray:
    out = None
    for t in np.arange(round(t0 / DT), round(t1 / DT) + 1) * DT:
        out = f.update(t)
    return out


def test_clamped_to_limits():
    f = CommandFilter(CFG)
    f.update(0.0)
    assert f.receive(0.0, 5.0, -3.0, 9.0)
    np.testing.assert_array_equal(f.target, [2.0, -0.5, 1.5])
    f.receive(0.0, -5.0, 3.0, -9.0)
    np.testing.assert_array_equal(f.target, [-2.0, 0.5, -1.5])
    f.receive(0.0, 5.0, -3.0, 9.0)
    out = None
    for k in range(1, 200):  # keep sending so no timeout
        f.receive(k * DT, 5.0, -3.0, 9.0)
        out = f.update(k * DT)
    np.testing.assert_allclose(out, [2.0, -0.5, 1.5])


def test_acceleration_limit():
    f = CommandFilter(CFG)
    f.update(0.0)
    f.receive(0.0, 1.0, 0.4, 1.0)
    prev = np.zeros(3)
    for k in range(1, 40):
        cur = f.update(k * DT)
        np.testing.assert_array_less(np.abs(cur - prev), np.array(CFG.max_accel) * DT + 1e-12)
        prev = cur
    # vx ramps at 1.5 m/s^2: 1.0 m/s after 0.667 s; at 0.3 s it is 0.45 m/s
    g = CommandFilter(CFG)
    g.update(0.0)
    g.receive(0.0, 1.0, 0.4, 1.0)
    np.testing.assert_allclose(run(g, DT, 0.3), [0.45, 0.3, 0.9], atol=1e-12)
    np.testing.assert_allclose(run(g, 0.33, 0.9), [1.0, 0.4, 1.0], atol=1e-12)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_refused_keeping_last(bad):
    f = CommandFilter(CFG)
    f.update(0.0)
    assert f.receive(0.0, 0.3, 0.1, 0.2)
    assert not f.receive(0.1, bad, 0.0, 0.0)
    assert not f.receive(0.2, 0.0, 0.0, bad)
    assert f.refused == 2
    np.testing.assert_array_equal(f.target, [0.3, 0.1, 0.2])
    assert f.last_msg_time == 0.0  # a refused message does not refresh the timeout
    out = run(f, DT, 0.6)
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(out, [0.3, 0.1, 0.2], atol=1e-12)


def test_silence_brings_command_to_zero():
    f = CommandFilter(CFG)
    f.update(0.0)
    f.receive(0.0, 0.9, 0.0, 0.0)
    np.testing.assert_allclose(run(f, DT, 0.99), [0.9, 0, 0], atol=1e-12)  # held while within the timeout
    out = run(f, 1.02, 1.32)  # timeout at 1.0 s: decays at the acceleration limit (0.9 / 1.5 = 0.6 s)
    assert out[0] == pytest.approx(0.9 - 1.5 * (1.32 - 1.0), abs=1.5 * DT + 1e-9)
    np.testing.assert_allclose(run(f, 1.35, 2.0), 0.0, atol=1e-12)
    f.receive(2.0, 0.3, 0.0, 0.0)  # a new message revives it
    np.testing.assert_allclose(run(f, 2.01, 3.0), [0.3, 0, 0], atol=1e-12)


def test_no_message_ever_is_zero():
    f = CommandFilter(CFG)
    np.testing.assert_array_equal(run(f, 0.0, 3.0), 0.0)


def test_bad_config_refused():
    with pytest.raises(ValueError):
        CommandConfig(timeout=0.0)


def test_stamped_commands_apply_in_stamp_order_up_to_t():
    from biped_mpc.command import StampedCommands

    sc = StampedCommands()
    assert sc.latest_stamp == -math.inf and not sc.covers(0.0)
    for t, v in ((0.00, 0.0), (0.01, 0.1), (0.02, 0.2), (0.03, 0.3), (0.04, 0.4)):
        assert sc.add(t, (v, 0.0, 0.0))
    assert sc.latest_stamp == 0.04 and sc.covers(0.03) and sc.covers(0.04) and not sc.covers(0.05)
    due = sc.pop_due(0.03)
    assert [s for s, _ in due] == [0.0, 0.01, 0.02, 0.03]
    assert due[-1][1] == (0.3, 0.0, 0.0)
    assert sc.pop_due(0.03) == []  # consumed
    assert [s for s, _ in sc.pop_due(1.0)] == [0.04]


def test_stamped_commands_refuse_non_finite_and_sort_late_samples():
    from biped_mpc.command import StampedCommands

    sc = StampedCommands()
    assert not sc.add(float("nan"), (0.0,)) and not sc.add(0.0, (float("inf"),))
    assert sc.refused == 2 and sc.latest_stamp == -math.inf
    sc.add(0.02, (2.0,))
    sc.add(0.01, (1.0,))
    assert [v for _, v in sc.pop_due(0.02)] == [(1.0,), (2.0,)]
    assert sc.latest_stamp == 0.02


def test_stamped_commands_refuse_stamps_far_ahead_of_now():
    from biped_mpc.command import StampedCommands

    sc = StampedCommands(max_lead=10.0)
    assert sc.add(12.0, (1.0,), now=2.5)  # within the lead
    assert not sc.add(12.6, (1.0,), now=2.5)  # would make covers() true until t = 12.6 s
    assert sc.refused == 1 and sc.latest_stamp == 12.0 and not sc.covers(12.5)
    with pytest.raises(ValueError):
        StampedCommands(max_lead=0.0)
