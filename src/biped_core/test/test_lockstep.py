"""biped_core.lockstep: every ordering, duplicate, gap and timeout of the four gates, with exact outputs."""

from __future__ import annotations

from biped_core.lockstep import (
    CommandVerdict,
    CommandWaitGate,
    EstimatorGate,
    Held,
    PlanGate,
    PlanningTicks,
    PlanRelease,
    RepeatTick,
    SensorSet,
    StepGate,
    Verdict,
)

P = 30  # ticks per MPC period, as in the shipped config


# ---------------------------------------------------------------------------------------------- estimator
def _est(lockstep: bool = True, gt: bool = False, timeout: float = 0.5) -> EstimatorGate:
    return EstimatorGate(P, lockstep, timeout, use_ground_truth=gt)


def _sensors(g: EstimatorGate, k: int, now: float = 0.0, joints_first: bool = True) -> list:
    """Offer joints and imu of tick k (payloads 'j{k}', 'i{k}'); the steps of the second offer."""
    if joints_first:
        assert g.offer_joints(k, f"j{k}", now) == []
        return g.offer_imu(k, f"i{k}", now)
    assert g.offer_imu(k, f"i{k}", now) == []
    return g.offer_joints(k, f"j{k}", now)


def _answer(g: EstimatorGate, steps: list) -> list:
    for s in steps:
        if isinstance(s, SensorSet):
            g.answered(s.tick)
    return steps


def test_need_is_the_mpc_tick_before() -> None:
    g = _est()
    assert [g.need(k) for k in (0, 1, 29, 30, 31, 60, 61)] == [-1, 0, 0, 0, 30, 30, 60]


def test_estimator_tick0_answers_without_gait_in_either_order() -> None:
    for joints_first in (True, False):
        g = _est()
        assert _sensors(g, 0, joints_first=joints_first) == [SensorSet(0, "j0", "i0")]


def test_estimator_waits_for_the_gait_of_the_previous_mpc_tick() -> None:
    g = _est()
    _answer(g, _sensors(g, 0))
    assert _sensors(g, 1, now=1.0) == []  # needs the plan of tick 0
    assert g.waiting
    assert _answer(g, g.offer_gait(0, now=1.1)) == [SensorSet(1, "j1", "i1")]
    assert not g.waiting
    for k in range(2, 31):  # ticks 2..30 need the plan of 0 too
        assert _answer(g, _sensors(g, k)) == [SensorSet(k, f"j{k}", f"i{k}")]
    assert _sensors(g, 31) == []  # needs the plan of 30
    assert g.offer_gait(29, 0.0) == []  # an older gait tick does not do
    assert _answer(g, g.offer_gait(30, 0.0)) == [SensorSet(31, "j31", "i31")]


def test_estimator_gait_before_the_sensors() -> None:
    g = _est()
    _answer(g, _sensors(g, 0))
    assert g.offer_gait(0, 0.0) == []
    assert _sensors(g, 1) == [SensorSet(1, "j1", "i1")]


def test_estimator_releases_a_backlog_in_tick_order() -> None:
    g = _est()
    _answer(g, _sensors(g, 0))
    assert _sensors(g, 2) == []
    assert g.offer_imu(1, "i1", 0.0) == []  # 2 complete, 1 half: the oldest complete one (2) waits
    assert g.offer_joints(1, "j1", 0.0) == []
    assert _answer(g, g.offer_gait(0, 0.0)) == [SensorSet(1, "j1", "i1"), SensorSet(2, "j2", "i2")]


def test_estimator_skipped_tick_drops_older_halves() -> None:
    g = _est(lockstep=False)
    assert g.offer_joints(1, "j1", 0.0) == []  # tick 1's imu never comes
    assert _answer(g, _sensors(g, 2)) == [SensorSet(2, "j2", "i2")]
    assert g.offer_imu(1, "i1", 0.0) == []  # too late: older than the answered tick, and j1 was dropped
    assert g.offer_joints(1, "j1", 0.0) == []  # a complete tick 1 now is older than 2: dropped, no answer
    assert _answer(g, _sensors(g, 3)) == [SensorSet(3, "j3", "i3")]


def test_estimator_repeated_tick_is_answered_again_and_older_copies_dropped() -> None:
    g = _est()
    _answer(g, _sensors(g, 0))
    assert _sensors(g, 0) == [RepeatTick(0)]
    assert _sensors(g, 0, joints_first=False) == [RepeatTick(0)]
    g.offer_gait(0, 0.0)
    _answer(g, _sensors(g, 1))
    _answer(g, _sensors(g, 2))
    assert _sensors(g, 1) == []  # older than the last answered (2): dropped silently
    assert _sensors(g, 2) == [RepeatTick(2)]


def test_estimator_unanswered_tick_is_not_repeated() -> None:
    g = _est()
    assert _sensors(g, 0) == [SensorSet(0, "j0", "i0")]  # the node dropped it (no `answered`)
    assert _sensors(g, 0) == [SensorSet(0, "j0", "i0")]  # offered again: answered, not repeated


def test_estimator_duplicate_half_keeps_the_latest_payload() -> None:
    g = _est()
    assert g.offer_joints(0, "old", 0.0) == []
    assert g.offer_joints(0, "new", 0.0) == []
    assert g.offer_imu(0, "i0", 0.0) == [SensorSet(0, "new", "i0")]


def test_estimator_ground_truth_is_joined_too() -> None:
    g = _est(gt=True)
    assert _sensors(g, 0) == []
    assert g.offer_ground_truth(0, "g0", 0.0) == [SensorSet(0, "j0", "i0", "g0")]
    g2 = _est(gt=False)  # without use_ground_truth a ground truth of the tick is passed along if there
    assert g2.offer_ground_truth(0, "g0", 0.0) == []
    assert _sensors(g2, 0) == [SensorSet(0, "j0", "i0", "g0")]


def test_estimator_foot_switches_are_joined_when_used() -> None:
    g = EstimatorGate(P, True, 0.5, use_foot_switches=True)
    assert _sensors(g, 0) == []  # joints and imu of tick 0 wait for its switches
    assert g.offer_foot_switches(1, "s1", 0.0) == []  # another tick's do not release it
    assert g.offer_foot_switches(0, "s0", 0.0) == [SensorSet(0, "j0", "i0", None, "s0")]
    g.answered(0)
    g.offer_gait(0, 0.0)
    assert _sensors(g, 1) == [SensorSet(1, "j1", "i1", None, "s1")]  # the one offered early
    g2 = _est()  # without use_foot_switches they are passed along if there, never waited for
    assert _sensors(g2, 0) == [SensorSet(0, "j0", "i0")]


def test_estimator_realtime_never_waits() -> None:
    g = _est(lockstep=False)
    _answer(g, _sensors(g, 0))
    assert _answer(g, _sensors(g, 1)) == [SensorSet(1, "j1", "i1")]
    assert _answer(g, _sensors(g, 31)) == [SensorSet(31, "j31", "i31")]
    assert not g.waiting and g.poll(100.0) == [] and g.timeouts == 0


def test_estimator_timeout_fires_once_and_is_not_waited_for_again() -> None:
    g = _est(timeout=0.5)
    _answer(g, _sensors(g, 0))
    assert _sensors(g, 1, now=10.0) == []
    assert _sensors(g, 2, now=10.3) == []  # the wait's clock runs from the first tick held
    assert g.poll(10.5) == [] and g.timeouts == 0  # not yet (> 0.5 s)
    assert _answer(g, g.poll(10.51)) == [SensorSet(1, "j1", "i1"), SensorSet(2, "j2", "i2")]
    assert g.timeouts == 1 and not g.waiting
    assert g.poll(20.0) == [] and g.timeouts == 1  # fires once
    assert _answer(g, _sensors(g, 3, now=20.0)) == [SensorSet(3, "j3", "i3")]  # need 0 was given up
    assert _sensors(g, 31, now=21.0) == []  # the next period waits again
    assert g.poll(21.6) == [SensorSet(31, "j31", "i31")] and g.timeouts == 2


def test_estimator_gait_arriving_ends_the_wait() -> None:
    g = _est(timeout=0.5)
    _answer(g, _sensors(g, 0))
    assert _sensors(g, 1, now=0.0) == []
    _answer(g, g.offer_gait(0, 0.2))
    assert g.poll(5.0) == [] and g.timeouts == 0


def test_estimator_forced_release_skips_repeats_first() -> None:
    g = _est(timeout=0.5)
    _answer(g, _sensors(g, 0))
    assert _sensors(g, 1, now=0.0) == []
    assert _sensors(g, 0, now=0.1) == [RepeatTick(0)]  # a copy of 0 is repeated while 1 waits
    assert g.poll(1.0) == [SensorSet(1, "j1", "i1")]


# ---------------------------------------------------------------------------------------------- low level
def _plan(g: PlanGate, k: int, gait_first: bool = False) -> PlanRelease:
    if gait_first:
        assert g.offer_gait(k, f"g{k}") == PlanRelease()
        return g.offer_wrenches(k, f"w{k}")
    assert g.offer_wrenches(k, f"w{k}") == PlanRelease()
    return g.offer_gait(k, f"g{k}")


def _ll(lockstep: bool = True, now: float = 0.0) -> PlanGate:
    return PlanGate(P, lockstep, wait_timeout=0.5, state_timeout=0.05, now=now)


def test_plan_of_a_tick_is_its_wrenches_and_gait_in_either_order() -> None:
    for gait_first in (False, True):
        g = _ll()
        assert _plan(g, 0, gait_first) == PlanRelease(("w0", "g0"), None)
        assert g.plan_tick == 0


def test_plan_halves_of_different_ticks_do_not_pair() -> None:
    g = _ll()
    assert g.offer_wrenches(0, "w0") == PlanRelease()
    assert g.offer_gait(30, "g30") == PlanRelease()
    assert g.plan_tick is None
    assert g.offer_wrenches(30, "w30") == PlanRelease(("w30", "g30"))
    assert g.offer_gait(0, "g0") == PlanRelease()  # w0 was dropped with everything <= 30


def test_plan_newest_complete_tick_is_taken_and_older_dropped() -> None:
    g = _ll()
    assert g.offer_wrenches(0, "w0") == PlanRelease()
    assert g.offer_wrenches(30, "w30") == PlanRelease()
    assert g.offer_gait(30, "g30") == PlanRelease(("w30", "g30"))
    assert g.offer_gait(0, "g0") == PlanRelease()  # w0 is gone
    # a late complete plan older than the current one still replaces it (as the node always did)
    assert g.offer_wrenches(0, "w0") == PlanRelease(("w0", "g0"))
    assert g.plan_tick == 0


def test_first_state_waits_for_a_plan_in_both_modes() -> None:
    for lockstep in (True, False):
        g = _ll(lockstep)
        assert g.offer_state(0, "s0", 1.0) is Verdict.WAIT
        assert g.held == Held(0, "s0")
        assert _plan(g, 0) == PlanRelease(("w0", "g0"), Held(0, "s0"))
        assert g.held is None


def test_lockstep_mpc_tick_waits_for_its_own_plan() -> None:
    g = _ll()
    _plan(g, 0)
    for k in range(0, 30):
        assert g.offer_state(k, f"s{k}", 0.0) is Verdict.ANSWER
        g.answered(k)
    assert g.offer_state(30, "s30", 0.0) is Verdict.WAIT  # the plan of 0 is older than 30
    assert _plan(g, 30) == PlanRelease(("w30", "g30"), Held(30, "s30"))
    g.answered(30)
    assert g.offer_state(31, "s31", 0.0) is Verdict.ANSWER


def test_lockstep_plan_before_its_state_answers_at_once() -> None:
    g = _ll()
    _plan(g, 0)
    assert _plan(g, 30) == PlanRelease(("w30", "g30"), None)
    assert g.offer_state(30, "s30", 0.0) is Verdict.ANSWER


def test_lockstep_older_plan_does_not_release_a_held_state() -> None:
    g = _ll()
    assert g.offer_state(30, "s30", 0.0) is Verdict.WAIT
    assert _plan(g, 0) == PlanRelease(("w0", "g0"), None)
    assert g.held == Held(30, "s30")
    assert _plan(g, 60) == PlanRelease(("w60", "g60"), Held(30, "s30"))  # a newer plan does


def test_realtime_mpc_ticks_do_not_wait_once_a_plan_exists() -> None:
    g = _ll(lockstep=False)
    _plan(g, 0)
    assert g.offer_state(30, "s30", 0.0) is Verdict.ANSWER
    assert g.offer_state(90, "s90", 0.0) is Verdict.ANSWER


def test_repeated_state_is_a_repeat_only_once_answered() -> None:
    g = _ll()
    _plan(g, 0)
    assert g.offer_state(0, "s0", 0.0) is Verdict.ANSWER
    assert g.offer_state(0, "s0", 0.0) is Verdict.ANSWER  # not answered yet
    g.answered(0)
    assert g.offer_state(0, "s0", 0.0) is Verdict.REPEAT
    assert g.offer_state(1, "s1", 0.0) is Verdict.ANSWER


def test_newer_state_replaces_the_held_one_and_restarts_its_clock() -> None:
    g = _ll()
    assert g.offer_state(0, "s0", 1.0) is Verdict.WAIT
    assert g.offer_state(1, "s1", 1.4) is Verdict.WAIT
    assert g.held == Held(1, "s1")
    assert g.poll(1.6) is None  # 0.2 s since the replacement
    assert g.poll(1.91) == Held(1, "s1") and g.timeouts == 1


def test_plan_wait_timeout_fires_once() -> None:
    g = _ll()
    assert g.offer_state(0, "s0", 1.0) is Verdict.WAIT
    assert g.poll(1.5) is None and g.timeouts == 0
    assert g.poll(1.51) == Held(0, "s0") and g.timeouts == 1
    assert g.poll(9.0) is None and g.timeouts == 1
    assert _plan(g, 0) == PlanRelease(("w0", "g0"), None)  # nothing held any more


def test_state_silence_watchdog_is_realtime_only_after_the_first_answer() -> None:
    g = _ll(lockstep=False, now=0.0)
    assert not g.state_silent(10.0)  # nothing answered yet
    _plan(g, 0)
    g.offer_state(0, "s0", 10.0)
    g.answered(0)
    assert not g.state_silent(10.04)
    assert g.state_silent(10.06)
    g.offer_state(1, "s1", 10.06)  # any state offer resets it, a repeat too
    assert not g.state_silent(10.1)
    assert g.offer_state(0, "s0", 10.2) is Verdict.REPEAT
    assert not g.state_silent(10.24)
    assert g.state_silent(10.26)
    lock = _ll(lockstep=True)
    _plan(lock, 0)
    lock.offer_state(0, "s0", 0.0)
    lock.answered(0)
    assert not lock.state_silent(100.0)


# ---------------------------------------------------------------------------------------------- mpc
class Coverage:
    """Stamped commands covering every tick <= upto."""

    def __init__(self) -> None:
        self.upto = -1
        self.asked: list[int] = []

    def __call__(self, tick: int) -> bool:
        self.asked.append(tick)
        return tick <= self.upto


def _mpc(scripted: bool = True, timeout: float = 0.2) -> tuple[CommandWaitGate, Coverage]:
    cov = Coverage()
    return CommandWaitGate(P, scripted, timeout, cov), cov


def test_mpc_skips_non_planning_ticks() -> None:
    g, cov = _mpc()
    assert [g.offer_state(k, None, 0.0) for k in (1, 29, 31)] == [Verdict.SKIP] * 3
    assert cov.asked == [] and g.held is None
    assert [g.is_planning_tick(k) for k in (0, 1, 30, 59, 60)] == [True, False, True, False, True]


def test_mpc_without_scripted_commands_never_waits() -> None:
    g, cov = _mpc(scripted=False)
    assert g.offer_state(0, "s0", 0.0) is Verdict.ANSWER
    assert cov.asked == []


def test_mpc_covered_tick_answers_then_repeats() -> None:
    g, cov = _mpc()
    cov.upto = 30
    assert g.offer_state(0, "s0", 0.0) is Verdict.ANSWER
    g.answered(0)
    assert g.offer_state(0, "s0", 0.0) is Verdict.REPEAT
    assert g.offer_state(30, "s30", 0.0) is Verdict.ANSWER
    assert g.offer_state(30, "s30", 0.0) is Verdict.ANSWER  # not answered (e.g. a non-finite estimate)


def test_mpc_waits_for_commands_then_resumes() -> None:
    g, cov = _mpc()
    assert g.offer_state(0, "s0", 5.0) is Verdict.WAIT
    assert g.commands_arrived() is None  # a command that does not cover tick 0 yet
    cov.upto = 0
    assert g.commands_arrived() == Held(0, "s0")
    assert g.held is None and g.commands_arrived() is None
    assert g.offer_state(0, "s0", 5.1) is Verdict.ANSWER


def test_mpc_commands_before_the_state() -> None:
    g, cov = _mpc()
    cov.upto = 60
    assert g.commands_arrived() is None
    assert g.offer_state(30, "s30", 0.0) is Verdict.ANSWER


def test_mpc_newer_tick_replaces_held_but_the_clock_keeps_running() -> None:
    g, cov = _mpc(timeout=0.2)
    assert g.offer_state(30, "s30", 1.0) is Verdict.WAIT
    assert g.offer_state(30, "s30b", 1.1) is Verdict.WAIT  # a copy of the same tick: the first is kept
    assert g.held == Held(30, "s30")
    assert g.offer_state(60, "s60", 1.15) is Verdict.WAIT
    assert g.held == Held(60, "s60")
    assert g.poll(1.2) is None
    assert g.poll(1.21) == Held(60, "s60") and g.timeouts == 1  # 0.21 s after the first hold
    assert g.offer_state(60, "s60", 1.21, wait=False) is Verdict.ANSWER


def test_mpc_timeout_is_ten_times_longer_at_tick_0_and_fires_once() -> None:
    g, cov = _mpc(timeout=0.2)
    assert g.offer_state(0, "s0", 0.0) is Verdict.WAIT
    assert g.poll(1.9) is None
    assert g.poll(2.01) == Held(0, "s0") and g.timeouts == 1
    assert g.poll(10.0) is None and g.timeouts == 1
    g.answered(0)
    assert g.offer_state(30, "s30", 10.0) is Verdict.WAIT
    assert g.poll(10.2) is None
    assert g.poll(10.21) == Held(30, "s30") and g.timeouts == 2


def test_mpc_covered_newer_tick_answers_while_an_older_is_held() -> None:
    g, cov = _mpc()
    assert g.offer_state(30, "s30", 0.0) is Verdict.WAIT
    cov.upto = 30  # coverage grew without a command callback in between (not possible in the node)
    assert g.offer_state(60, "s60", 0.0) is Verdict.WAIT
    assert g.held == Held(60, "s60")
    cov.upto = 90
    assert g.offer_state(90, "s90", 0.0) is Verdict.ANSWER
    assert g.held == Held(60, "s60")  # still held, released by the next command or its timeout


# ---------------------------------------------------------------------------------------------- sim
def test_sim_commands_before_discovery_are_ignored() -> None:
    g = StepGate(timeout=1.0, now=0.0)
    calls: list[int] = []

    def ready() -> bool:
        calls.append(1)
        return False

    assert not g.listening(ready) and calls == [1]
    assert g.listening(lambda: True)
    assert g.offer_command(0, 0) is CommandVerdict.STEP and g.started
    assert g.listening(ready) and calls == [1]  # not asked once started


def test_sim_command_of_the_awaited_tick_steps() -> None:
    g = StepGate(timeout=1.0, now=0.0)
    assert [g.offer_command(k, k) for k in range(3)] == [CommandVerdict.STEP] * 3
    assert (g.repeated, g.stale) == (0, 0)


def test_sim_repeated_answers_to_tick_0_vs_stale_commands() -> None:
    g = StepGate(timeout=1.0, now=0.0)
    assert g.offer_command(0, 0) is CommandVerdict.STEP
    assert g.offer_command(0, 1) is CommandVerdict.REPEATED  # answers to the re-published tick 0
    assert g.offer_command(0, 1) is CommandVerdict.REPEATED
    assert g.offer_command(2, 1) is CommandVerdict.STALE  # from the future (a skipped tick)
    assert g.offer_command(1, 1) is CommandVerdict.STEP
    assert g.offer_command(0, 2) is CommandVerdict.STALE  # tick 0 again later is stale
    assert g.offer_command(1, 2) is CommandVerdict.STALE  # a duplicate of a stepped tick
    assert (g.repeated, g.stale) == (2, 3)


def test_sim_stale_before_the_first_step_does_not_start() -> None:
    g = StepGate(timeout=1.0, now=0.0)
    assert g.offer_command(5, 0) is CommandVerdict.STALE
    assert not g.started and not g.expired(100.0) and g.timeouts == 0


def test_sim_timeout_only_after_start_and_once_per_wait() -> None:
    g = StepGate(timeout=1.0, now=0.0)
    assert not g.expired(5.0)  # not started: the sim holds at tick 0 without timeouts
    g.offer_command(0, 0)
    g.stepped(5.0)
    assert not g.expired(6.0)
    assert g.expired(6.01) and g.timeouts == 1
    g.stepped(6.01)  # the sim stepped on its own
    assert not g.expired(6.5) and g.timeouts == 1
    assert g.expired(7.02) and g.timeouts == 2


def test_sim_realtime_start() -> None:
    g = StepGate(timeout=1.0, now=0.0)
    g.start()
    assert g.started and g.listening(lambda: False)



def test_command_wait_gate_newest_due_plans_the_first_state_of_each_period() -> None:
    """Realtime: the tick k % 30 == 0 may be dropped (best effort, depth 1); the first state at or after
    each due multiple of the period is planned, once, and the grid does not drift."""
    gate = CommandWaitGate(30, False, 0.2, lambda _t: True, newest_due=True)
    planned = []
    for tick in (0, 1, 2, 29, 31, 32, 45, 61, 62, 90, 95, 150, 151):
        v = gate.offer_state(tick, None, 0.0)
        if v is Verdict.ANSWER:
            gate.answered(tick)
            planned.append(tick)
        elif tick == gate.last_tick:
            assert v is Verdict.REPEAT
    assert planned == [0, 31, 61, 90, 150]
    assert gate.offer_state(150, None, 0.0) is Verdict.REPEAT
    lockstep = CommandWaitGate(30, False, 0.2, lambda _t: True)
    assert [t for t in (0, 31, 60) if lockstep.offer_state(t, None, 0.0) is Verdict.ANSWER] == [0, 60]


# ---------------------------------------------------------------------------------------- PlanningTicks
def test_planning_ticks_lockstep_are_the_multiples_and_their_copies() -> None:
    p = PlanningTicks(30, newest_due=False)
    taken = [k for k in [0, 0, 1, 29, 30, 31, 59, 60, 60, 90] if p.take(k)]
    assert taken == [0, 0, 30, 60, 60, 90]


def test_planning_ticks_realtime_take_the_first_at_or_past_each_multiple() -> None:
    p = PlanningTicks(30, newest_due=True)
    # a best-effort stream: 30 and 60 dropped; 95 jumps past 90: planned, then the next due is 120
    taken = [k for k in [3, 3, 10, 29, 31, 32, 61, 95, 100, 119, 120] if p.take(k)]
    assert taken == [3, 3, 31, 61, 95, 120]
