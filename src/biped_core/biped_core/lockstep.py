"""Lockstep gates: when may a node answer sim tick k? (docs/DESIGN.md, "Synchronisation").

Each node of the control loop answers tick k only once the inputs of tick k are there, so a lockstep run is
deterministic; every wait has a wall-clock timeout so a lost message costs a counted timeout, not a hang. The
four gates below hold that logic, ROS-free: a node *offers* them what arrived (the tick as an int and the
message as an opaque payload, never looked into) and acts on the answer. Nothing here reads a clock: `now`
is a float of monotonic wall seconds the node passes in (`time.monotonic()`), the timer callbacks call
`poll(now)` / `expired(now)`.

- `EstimatorGate` (estimator_node): joint states and IMU (and foot switches, ground truth) joined by tick;
  tick k >= 1 also
  waits for the /gait_state of MPC tick period * floor((k - 1) / period), the plan made before k.
- `PlanGate` (lowlevel_node): the plan of tick k is the FootWrenches + GaitState pair of tick k; in lockstep
  a state of an MPC tick waits for its own plan, in realtime only the first state waits.
- `CommandWaitGate` (mpc_node): with scripted commands, an MPC tick waits until the stamped commands cover
  it (10x longer at tick 0, where discovery takes time).
- `StepGate` (sim_node, lockstep): only the command of the awaited tick steps the simulation.
- `PlanningTicks` (estimator_node): which estimates also go on /state_estimate/mpc_ticks, the MPC's own
  stream (the MPC then wakes once per MPC period instead of at every tick).

The controller gates learn that a tick was answered from `answered(tick)` (a node may still drop a tick,
e.g. on a non-finite estimate, and then it counts as not answered); a later copy of the last answered tick
is a `Verdict.REPEAT`: the simulator re-publishes tick 0 while it waits for discovery, and each copy gets
the same answer again.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from typing import Any


class Verdict(Enum):
    """What a controller node does with an offered state of tick k."""

    ANSWER = "answer"  # compute and publish the answer of tick k now
    REPEAT = "repeat"  # k was answered already: publish the same answer again
    WAIT = "wait"  # held until its other inputs arrive or its timeout (released by a later call)
    SKIP = "skip"  # not a tick this node answers (mpc_node: not an MPC tick)


@dataclass(frozen=True)
class Held:
    """A state held by a gate and released: the tick and the payload it was offered with."""

    tick: int
    payload: Any


# ---------------------------------------------------------------------------------------------- estimator
@dataclass(frozen=True)
class SensorSet:
    """Released by EstimatorGate: answer tick `tick` with these payloads (ground_truth, foot_switches None
    unless used)."""

    tick: int
    joints: Any
    imu: Any
    ground_truth: Any = None
    foot_switches: Any = None


@dataclass(frozen=True)
class RepeatTick:
    """Released by EstimatorGate: tick `tick` came again and was answered: publish that answer again."""

    tick: int


EstimatorStep = SensorSet | RepeatTick


class EstimatorGate:
    """estimator_node's join of /joint_states, /imu (and /foot_switches, /ground_truth/odom) by tick, and its
    wait for the contact timing of the plan made before each tick.

    Every offer returns, in order, what the node must do now: `SensorSet` (estimate that tick and publish,
    then call `answered`) or `RepeatTick` (publish the last estimate again). Rules, oldest complete tick
    first:
    - a tick at or before the last answered one is dropped; the last answered one itself is a RepeatTick;
    - in lockstep, tick k >= 1 waits until a /gait_state of tick >= need(k) = period * floor((k - 1) /
      period) has been offered (the newest offered gait tick counts, even if it went backwards); tick 0
      never waits. Once a wait is older than `wait_timeout` s, `poll` counts one timeout and releases the
      tick without it, and no other tick waits for that same need(k) again (the plan never came);
    - answering tick k drops every buffered input older than k.
    In realtime (`lockstep` False) nothing waits.
    """

    def __init__(self, period: int, lockstep: bool, wait_timeout: float,
                 use_ground_truth: bool = False, use_foot_switches: bool = False) -> None:
        self.period = int(period)  # ticks per MPC period
        self.lockstep = bool(lockstep)
        self.wait_timeout = float(wait_timeout)  # s wall
        self.use_ground_truth = bool(use_ground_truth)
        self.use_foot_switches = bool(use_foot_switches)
        self.last_tick = -1  # last answered tick
        self.gait_tick = -1  # tick of the newest /gait_state offered
        self.timeouts = 0
        self._joints: dict[int, Any] = {}
        self._imu: dict[int, Any] = {}
        self._gt: dict[int, Any] = {}
        self._switches: dict[int, Any] = {}
        self._waiting_since: float | None = None  # s wall, the current wait started
        self._gave_up_need = -1  # MPC tick whose gait state timed out: waited for once only

    def need(self, tick: int) -> int:
        """MPC tick whose plan tick `tick` needs: period * floor((tick - 1) / period); -1 for tick 0."""
        return self.period * ((tick - 1) // self.period) if tick >= 1 else -1

    @property
    def waiting(self) -> bool:
        return self._waiting_since is not None

    def offer_joints(self, tick: int, payload: Any, now: float) -> list[EstimatorStep]:
        self._joints[tick] = payload
        return self._release(now)

    def offer_imu(self, tick: int, payload: Any, now: float) -> list[EstimatorStep]:
        self._imu[tick] = payload
        return self._release(now)

    def offer_ground_truth(self, tick: int, payload: Any, now: float) -> list[EstimatorStep]:
        self._gt[tick] = payload
        return self._release(now)

    def offer_foot_switches(self, tick: int, payload: Any, now: float) -> list[EstimatorStep]:
        self._switches[tick] = payload
        return self._release(now)

    def offer_gait(self, tick: int, now: float) -> list[EstimatorStep]:
        self.gait_tick = int(tick)
        return self._release(now)

    def poll(self, now: float) -> list[EstimatorStep]:
        """Timer: a wait older than `wait_timeout` counts one timeout and releases its tick."""
        if self._waiting_since is not None and now - self._waiting_since > self.wait_timeout:
            self.timeouts += 1
            return self._release(now, force=True)
        return []

    def answered(self, tick: int) -> None:
        self.last_tick = int(tick)

    def _release(self, now: float, force: bool = False) -> list[EstimatorStep]:
        steps: list[EstimatorStep] = []
        while True:
            ticks = sorted(set(self._joints) & set(self._imu))
            if self.use_ground_truth:
                ticks = [k for k in ticks if k in self._gt]
            if self.use_foot_switches:
                ticks = [k for k in ticks if k in self._switches]
            if not ticks:
                return steps
            k = ticks[0]
            if k <= self.last_tick:  # a re-published tick (sim waiting for discovery): answer it again
                if k == self.last_tick:
                    steps.append(RepeatTick(k))
                for buf in (self._joints, self._imu, self._gt, self._switches):
                    buf.pop(k, None)
                continue
            need = self.need(k)
            missing = need >= 0 and self.gait_tick < need and need != self._gave_up_need
            if self.lockstep and missing and not force:
                if self._waiting_since is None:
                    self._waiting_since = now
                return steps
            if force:  # the plan of this period never came: do not wait for it again on its other ticks
                self._gave_up_need = need
            force = False
            self._waiting_since = None
            steps.append(SensorSet(k, self._joints.pop(k), self._imu.pop(k), self._gt.pop(k, None),
                                   self._switches.pop(k, None)))
            for buf in (self._joints, self._imu, self._gt, self._switches):
                for old in [t for t in buf if t < k]:
                    del buf[old]


class PlanningTicks:
    """The estimate ticks the MPC plans from, as the estimator picks them for /state_estimate/mpc_ticks: the
    same rule as CommandWaitGate.is_planning_tick. Lockstep: every tick k % period == 0. Realtime
    (`newest_due`, a best-effort sensor stream may drop the very multiple): the first estimate at or after
    the next multiple of `period` past the last one taken (tick 0 or the first estimate to start). A copy of
    the last taken tick (the sim re-publishing tick 0) is taken again."""

    def __init__(self, period: int, newest_due: bool) -> None:
        self.period = int(period)
        self.newest_due = bool(newest_due)
        self.last = -1  # the last tick taken

    def take(self, tick: int) -> bool:
        """Does the estimate of `tick` go to the MPC? (Then it is the last taken.)"""
        if tick == self.last:
            return True
        if self.newest_due:
            due = self.last < 0 or tick >= self.period * (self.last // self.period + 1)
        else:
            due = tick % self.period == 0
        if due:
            self.last = int(tick)
        return due


# ---------------------------------------------------------------------------------------------- low level
@dataclass(frozen=True)
class PlanRelease:
    """What a FootWrenches or GaitState offer released: the newest complete plan (wrenches, gait) payload
    pair, if one completed, and the held state it unblocked, if any (answer it with that plan)."""

    plan: tuple[Any, Any] | None = None
    state: Held | None = None


class PlanGate:
    """lowlevel_node: the plan of tick j is the FootWrenches + GaitState pair of tick j; a state of tick k
    waits for a plan of tick >= k when it `needs` one.

    - A plan completes when both halves of one tick are there; the newest complete tick is taken (it becomes
      the current plan even if older than the current one) and every buffered half of that tick or older is
      dropped.
    - A state needs a plan when, in lockstep, k is an MPC tick (k % period == 0), or when there is no plan
      yet (realtime: only the first state waits; the sim holds at tick 0 until the first command, so the
      controller never starts in safe mode). It waits if there is no plan or the plan is older than k.
    - A held state is replaced (and its clock restarted) by the next state offered; a plan of tick >= the
      held tick releases it; `poll` releases it, counting a timeout, once it has waited `wait_timeout` s.
    - A copy of the last answered tick is a REPEAT.
    `state_silent` is the realtime watchdog: no state for `state_timeout` s after the first answer.
    """

    def __init__(self, period: int, lockstep: bool, wait_timeout: float, state_timeout: float,
                 now: float) -> None:
        self.period = int(period)  # ticks per MPC period
        self.lockstep = bool(lockstep)
        self.wait_timeout = float(wait_timeout)  # s wall, longest wait for a plan
        self.state_timeout = float(state_timeout)  # s wall, realtime state silence -> safe mode
        self.plan_tick: int | None = None  # tick of the current plan
        self.last_tick = -1  # last answered tick
        self.timeouts = 0
        self.last_state_time = float(now)  # s wall, the latest state offer
        self._wrenches: dict[int, Any] = {}
        self._gaits: dict[int, Any] = {}
        self._held: Held | None = None
        self._held_since = 0.0

    @property
    def held(self) -> Held | None:
        return self._held

    def offer_wrenches(self, tick: int, payload: Any) -> PlanRelease:
        self._wrenches[int(tick)] = payload
        return self._take_plan()

    def offer_gait(self, tick: int, payload: Any) -> PlanRelease:
        self._gaits[int(tick)] = payload
        return self._take_plan()

    def offer_state(self, tick: int, payload: Any, now: float) -> Verdict:
        """ANSWER (answer it with the current plan, then `answered`), REPEAT or WAIT (held)."""
        self.last_state_time = now
        if tick == self.last_tick:
            return Verdict.REPEAT
        needs_plan = (self.lockstep and tick % self.period == 0) or self.plan_tick is None
        if needs_plan and (self.plan_tick is None or self.plan_tick < tick):
            self._held, self._held_since = Held(tick, payload), now
            return Verdict.WAIT
        return Verdict.ANSWER

    def poll(self, now: float) -> Held | None:
        """Timer: the held state once it has waited longer than `wait_timeout` (one timeout counted)."""
        if self._held is not None and now - self._held_since > self.wait_timeout:
            self.timeouts += 1
            held, self._held = self._held, None
            return held
        return None

    def state_silent(self, now: float) -> bool:
        """Realtime only: no state offered for `state_timeout` s since the first answer."""
        return not self.lockstep and now - self.last_state_time > self.state_timeout and self.last_tick >= 0

    def answered(self, tick: int) -> None:
        self.last_tick = int(tick)

    def _take_plan(self) -> PlanRelease:
        ready = sorted(set(self._wrenches) & set(self._gaits))
        if not ready:
            return PlanRelease()
        k = ready[-1]
        plan = (self._wrenches[k], self._gaits[k])
        self.plan_tick = k
        for buf in (self._wrenches, self._gaits):
            for old in [t for t in buf if t <= k]:
                del buf[old]
        held = None
        if self._held is not None and k >= self._held.tick:
            held, self._held = self._held, None
        return PlanRelease(plan, held)


# ---------------------------------------------------------------------------------------------- mpc
class CommandWaitGate:
    """mpc_node: an MPC tick is answered once; with `wait_for_commands` (scripted lockstep runs) it first
    waits until `covers(tick)` says the stamped commands of that tick have arrived.

    - A tick that is not a multiple of `period` is a SKIP; a copy of the last answered tick a REPEAT.
      With `newest_due` (realtime, where a best-effort state stream may drop the very tick k % period == 0)
      the first state at or after the next due multiple of `period` is planned instead.
    - A tick not covered is held (WAIT); while one is held, a different tick replaces it but the wait's
      clock keeps running from the first (realtime: the state stream does not stop for the commands).
    - `commands_arrived` releases the held tick once it is covered (offer it again: ANSWER); `poll` releases
      it, counting a timeout, after `wait_timeout` s (10x that for tick 0, which also waits for the command
      publisher's discovery): offer it again with `wait=False`.
    """

    FIRST_TICK_FACTOR = 10.0

    def __init__(self, period: int, wait_for_commands: bool, wait_timeout: float,
                 covers: Callable[[int], bool], newest_due: bool = False) -> None:
        self.period = int(period)  # ticks per MPC period
        self.newest_due = bool(newest_due)
        self.wait_for_commands = bool(wait_for_commands)
        self.wait_timeout = float(wait_timeout)  # s wall
        self.covers = covers  # tick -> have the stamped commands of that tick arrived?
        self.last_tick = -1  # last answered tick
        self.timeouts = 0
        self._held: Held | None = None
        self._held_since = 0.0

    @property
    def held(self) -> Held | None:
        return self._held

    def is_planning_tick(self, tick: int) -> bool:
        if self.newest_due:
            return tick == self.last_tick or tick >= self.next_due
        return tick % self.period == 0

    @property
    def next_due(self) -> int:
        """The multiple of `period` after the last answered tick (0 before any)."""
        return 0 if self.last_tick < 0 else self.period * (self.last_tick // self.period + 1)

    def offer_state(self, tick: int, payload: Any, now: float, wait: bool = True) -> Verdict:
        """SKIP, REPEAT, WAIT (held) or ANSWER (plan it, then `answered`); `wait=False`: do not wait for
        the commands (a released timeout)."""
        if not self.is_planning_tick(tick):
            return Verdict.SKIP
        if tick == self.last_tick:
            return Verdict.REPEAT
        if self.wait_for_commands and wait and not self.covers(tick):
            if self._held is None:
                self._held, self._held_since = Held(tick, payload), now
            elif self._held.tick != tick:  # a newer tick while waiting: the wait's clock keeps running
                self._held = Held(tick, payload)
            return Verdict.WAIT
        return Verdict.ANSWER

    def commands_arrived(self) -> Held | None:
        """After a stamped command arrived: the held state if its tick is now covered."""
        if self._held is not None and self.covers(self._held.tick):
            held, self._held = self._held, None
            return held
        return None

    def poll(self, now: float) -> Held | None:
        """Timer: the held state once it has waited longer than its limit (one timeout counted)."""
        if self._held is None:
            return None
        limit = self.wait_timeout * (self.FIRST_TICK_FACTOR if self._held.tick == 0 else 1.0)
        if now - self._held_since > limit:
            self.timeouts += 1
            held, self._held = self._held, None
            return held
        return None

    def answered(self, tick: int) -> None:
        self.last_tick = int(tick)


# ---------------------------------------------------------------------------------------------- sim
class CommandVerdict(Enum):
    """What sim_node does with an offered /joint_command in lockstep."""

    STEP = "step"  # the command of the awaited tick: step the simulation with it
    REPEATED = "repeated"  # another answer to tick 0 after tick 0 was stepped (its re-published copies)
    STALE = "stale"  # any other tick than the awaited one: dropped


class StepGate:
    """sim_node: before the first step commands count only once `subscribers_ready` (discovery); in
    lockstep the command of tick k steps the sim from k (the awaited tick, `sim_tick`); `expired` counts a
    timeout when, after the first step, no step came for `timeout` s (then the sim steps on its own)."""

    def __init__(self, timeout: float, now: float) -> None:
        self.timeout = float(timeout)  # s wall
        self.started = False  # a first command was accepted
        self.repeated = 0
        self.stale = 0
        self.timeouts = 0
        self._last_step = float(now)  # s wall of the latest step (or of the start)

    def listening(self, subscribers_ready: Callable[[], bool]) -> bool:
        """Are commands taken at all? Once started always; before, only when the subscribers are there
        (`subscribers_ready` is only called before the start)."""
        return self.started or subscribers_ready()

    def start(self) -> None:
        """Realtime: the first valid command arrived."""
        self.started = True

    def offer_command(self, tick: int, sim_tick: int) -> CommandVerdict:
        if tick != sim_tick:
            if tick == 0 and sim_tick == 1:
                self.repeated += 1
                return CommandVerdict.REPEATED
            self.stale += 1
            return CommandVerdict.STALE
        self.started = True
        return CommandVerdict.STEP

    def stepped(self, now: float) -> None:
        self._last_step = now

    def expired(self, now: float) -> bool:
        """Timer: True (one timeout counted) when started and no step for more than `timeout` s; the caller
        steps, which calls `stepped` and restarts the wait."""
        if self.started and now - self._last_step > self.timeout:
            self.timeouts += 1
            return True
        return False
