"""The lean spin loop every node of the graph runs (`spin`), and `spin_node`, the main() body of
STYLE.md around it.

`rclpy.spin` runs `SingleThreadedExecutor.spin_once` per callback: every call gathers the node's entities,
builds a new wait set in Python, waits, wraps the one callback it runs in a Task and throws the rest of the
generator away. At 1 kHz in lockstep that executor overhead (not the nodes' work) was most of a node's CPU
time. `spin` below keeps one wait set for the node (or the nodes of one process), and after each wait runs
every ready timer, then takes *every* queued message of every ready subscription (in the node's creation
order) and calls its callback, then services, guard conditions and waitables (QoS event handlers). Same
callbacks, same arguments, same single thread; callbacks may not be coroutines (none of ours is). The
entity lists are refreshed whenever a wait times out (`timeout_sec` of silence), so entities created later
are picked up then.

Shutdown is what `rclpy.spin` does: the loop ends when the context is shut down (rclpy's SIGINT/SIGTERM
handler does that, and a signal guard condition wakes the wait), raising ExternalShutdownException as the
executor does (or returning when the context is found shut down between waits, as `rclpy.spin` does);
KeyboardInterrupt and exceptions of callbacks propagate (the nodes wrap theirs in
biped_ros.refusals.RefusalCounter.guard). A message that cannot be taken (its CDR does not deserialize) is
a "cdr" refusal of the node's `refusals` counter when it has one (logged otherwise), not an exception.

Several nodes in one process (`spin([a, b])`, biped_mpc.container: a composed controller) share one wait set
and this loop: a message one of them publishes to another is delivered inside the process by Fast DDS, and
the next wait returns at once, so a hop between them costs no process wake-up.

Two ways to wake less (a wake-up of this loop costs some 50-100 us of Python on this machine, more than most
callbacks), both opt-in per call of `spin`:
- `polled={topic: period_s}`: those subscriptions are not waited on; after a wake-up, each one whose
  period has passed (wall time) is drained: every queued message taken and its callback called. For streams a
  node only needs now and then (every node's subscription of that topic): the controller nodes' /clock
  (rclpy's TimeSource sets the node's ROS time from it; nothing of the control reads that clock, their ticks
  come from the stamps) is polled every 10 ms
  instead of waking the node 1000 times per second of sim time. Its QoS-event handlers are not waited on
  either (Fast DDS reports them ready as long as samples are unread), so those events are not handled.
- `pause_s`, `on_batch`: after each round of callbacks `on_batch()` is called, then the loop sleeps `pause_s`
  before the next wait, so a node that only stores what it takes (the recorder) takes its messages in
  batches of several ticks instead of one wake-up per message. Its subscriptions' depth must hold
  `pause_s` of every topic.
- `self_taken={topic, ...}`: those subscriptions are neither waited on nor taken by the loop: the node
  takes them itself with `take_now` where it needs the newest sample (the realtime sim, at each step: a
  command arriving between two steps then costs no wake-up of its own).
A key of `polled` or `self_taken` is a topic (every node's subscription of it), or (node name, topic): that
node's only, or (node name, None): every subscription of that node (those it creates later too). With
several nodes in one loop, e.g. the sim and the recorder (biped_bringup.sim_container), the sim takes its
/joint_command itself while the recorder's subscription of the same topic is polled with the others.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from contextlib import ExitStack

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerGuardCondition
from rclpy.subscription import Subscription

from biped_ros.refusals import take_failed


def _run(coro_or_value):
    """Result of a callback that may have been declared `async` but never awaits."""
    if hasattr(coro_or_value, "send"):
        try:
            coro_or_value.send(None)
        except StopIteration as stop:
            return stop.value
        coro_or_value.close()
        raise RuntimeError("lean spin: a callback awaited something; use rclpy.spin for coroutine callbacks")
    return coro_or_value


Key = str | tuple[str, str | None]  # a topic, (node name, topic) or (node name, None): module docstring


def spin(node, timeout_sec: float = 0.1, until=None, polled: Mapping[Key, float] | None = None,
         pause_s: float = 0.0, on_batch: Callable[[], None] | None = None,
         self_taken: frozenset[Key] = frozenset()) -> None:
    """Spin `node` (one Node, or a sequence of nodes of one context: one loop for all) until its context is
    shut down, or until `until()` (checked after every wait) is true (module docstring; `polled`, `pause_s`,
    `on_batch`, `self_taken` there). With BIPED_SPIN=rclpy in the environment this is rclpy's
    SingleThreadedExecutor (for comparisons, or as a fallback: nothing is polled nor self-taken, `on_batch`
    runs after every spin_once)."""
    nodes = _nodes(node)
    if os.environ.get("BIPED_SPIN", "lean") == "rclpy":
        executor = SingleThreadedExecutor(context=nodes[0].context)
        for n in nodes:
            executor.add_node(n)
        try:
            while rclpy.ok(context=nodes[0].context) and not (until is not None and until()):
                executor.spin_once(timeout_sec=timeout_sec)
                if on_batch is not None:
                    on_batch()
        finally:
            executor.shutdown(timeout_sec=0)
        return
    ctx = nodes[0].context
    if any(n.context is not ctx for n in nodes):
        raise ValueError("spin: all nodes must belong to one context")
    sigint_gc = SignalHandlerGuardCondition(ctx)
    if set(polled or {}) & self_taken:
        raise ValueError("spin: a topic is either polled or self-taken, not both")
    batch = _Batching(dict(polled or {}), pause_s, on_batch, frozenset(self_taken))
    try:
        while ctx.ok() and not (until is not None and until()):
            _spin_entities(nodes, ctx, sigint_gc, int(timeout_sec * 1e9), until, batch)
    finally:
        sigint_gc.destroy()


def _nodes(node) -> list:
    """`node` as a non-empty list of nodes."""
    nodes = list(node) if isinstance(node, (list, tuple)) else [node]
    if not nodes:
        raise ValueError("spin: no node given")
    return nodes


def _lookup(keys, node_name: str, topic: str):
    """The key of `keys` (a set or a mapping of Key) that covers `node_name`'s subscription of `topic`, the
    most specific first; None when none does."""
    for k in ((node_name, topic), (node_name, None), topic):
        if k in keys:
            return k
    return None


class _Batching:
    """What `spin` does between two waits besides the ready callbacks (module docstring)."""

    __slots__ = ("periods", "pause_s", "on_batch", "due", "self_taken")  # due: per polled subscription

    def __init__(self, periods: dict[Key, float], pause_s: float,
                 on_batch: Callable[[], None] | None, self_taken: frozenset[Key] = frozenset()) -> None:
        if pause_s < 0 or any(not p >= 0 for p in periods.values()):
            raise ValueError("spin: pause_s and the polling periods must be >= 0 s")
        self.periods, self.pause_s, self.on_batch = periods, pause_s, on_batch
        self.self_taken = self_taken
        self.due: dict[int, float] = {}  # id(subscription handle) -> time.monotonic() of its next poll

    def polled_period(self, node_name: str, topic: str) -> float | None:
        """The polling period (s) of that subscription, None when it is not polled."""
        k = _lookup(self.periods, node_name, topic)
        return None if k is None else self.periods[k]

    def is_self_taken(self, node_name: str, topic: str) -> bool:
        return _lookup(self.self_taken, node_name, topic) is not None

    def poll_due(self, now: float, key: int, period: float) -> bool:
        if now < self.due.get(key, 0.0):
            return False
        self.due[key] = now + period
        return True


# the controller nodes' /clock (use_sim_time): polled every 10 ms wall instead of waking them for every tick
CLOCK_POLLED = {"/clock": 0.01}


def spin_node(node, **spin_options) -> None:
    """main() body per STYLE.md: spin `node` (or a sequence of nodes: one loop, `spin`) until Ctrl-C or
    external shutdown (`spin_options`: those of `spin`), then destroy it and shut rclpy down."""
    try:
        spin(node, **spin_options)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for n in _nodes(node):
            n.destroy_node()
        rclpy.try_shutdown()


def _take_all(entry) -> bool:
    """Take every queued message of one subscription entry and call its callback; True if any work."""
    handle, msg_type, raw, callback, msg_only, topic, node = entry
    worked = False
    while True:
        try:
            taken = handle.take_message(msg_type, raw)
        except Exception as e:  # noqa: BLE001 (rmw: a sample that does not deserialize)
            take_failed(node, topic, e)
            return True
        if taken is None:
            return worked
        worked = True
        _run(callback(taken[0]) if msg_only else callback(*taken))


def take_now(subscription, node) -> bool:
    """Take every queued message of `subscription` (of `node`) and call its callback, as the loop does for
    a ready one (a sample that does not deserialize: a "cdr" refusal); True if any. For `self_taken` topics
    (module docstring)."""
    return _take_all(_entry(subscription, node))


def _entry(s, node):
    """(handle, type, raw, callback, message-only callback, topic, node) of a subscription of `node`."""
    msg_only = s._callback_type is Subscription.CallbackType.MessageOnly
    return (s.handle, s.msg_type, s.raw, s.callback, msg_only, s.topic_name, node)


def _spin_entities(nodes, ctx, sigint_gc, timeout_ns: int, until=None,
                   batch: _Batching | None = None) -> None:
    """Wait and dispatch with the nodes' current entities until a wait times out, a callback created or
    destroyed a subscription or timer (then the caller refreshes them), or `until()` is true."""
    batch = batch or _Batching({}, 0.0, None)
    owned = [(s, n) for n in nodes for s in n.subscriptions]  # in the nodes' order, then creation order
    all_subs = [s for s, _ in owned]
    period = {id(s): batch.polled_period(n.get_name(), s.topic_name) for s, n in owned}
    not_waited = {id(s) for s, n in owned  # polled or self-taken: the wait set leaves them out
                  if period[id(s)] is not None or batch.is_self_taken(n.get_name(), s.topic_name)}
    waited = [(s, n) for s, n in owned if id(s) not in not_waited]
    subs = [s for s, _ in waited]
    polled = [(_entry(s, n), every) for s, n in owned if (every := period[id(s)]) is not None]
    # a polled or self-taken subscription's QoS-event handlers are left out too: with its unread samples
    # pending, Fast DDS reports them ready on every wait (the loop then never sleeps); not handled
    unwaited = {id(h) for s, _ in owned if id(s) in not_waited
                for h in getattr(s, "event_handlers", ())}
    timers = [t for n in nodes for t in n.timers]
    services = [v for n in nodes for v in n.services]
    guards = [g for n in nodes for g in n.guards]
    waitables = [w for n in nodes for w in n.waitables if id(w) not in unwaited]
    with ExitStack() as stack:
        for e in (*all_subs, *timers, *services, *guards, sigint_gc):
            stack.enter_context(e.handle)
        for w in waitables:
            stack.enter_context(w)
        stack.enter_context(ctx.handle)
        n_events = 0
        n_subs, n_guards, n_timers = len(subs), len(guards) + 1, len(timers)
        n_clients, n_services = 0, len(services)
        for w in waitables:
            c = w.get_num_entities()
            n_subs += c.num_subscriptions
            n_guards += c.num_guard_conditions
            n_timers += c.num_timers
            n_clients += c.num_clients
            n_services += c.num_services
            n_events += c.num_events
        ws = _rclpy.WaitSet(n_subs, n_guards, n_timers, n_clients, n_services, n_events, ctx.handle)
        sub_by_ptr = {s.handle.pointer: _entry(s, n) for s, n in waited}
        tmr_by_ptr = {t.handle.pointer: t for t in timers}
        srv_by_ptr = {s.handle.pointer: s for s in services}
        gc_by_ptr = {g.handle.pointer: g for g in guards}
        sub_handles = [s.handle for s in subs]
        tmr_handles = [t.handle for t in timers]
        srv_handles = [s.handle for s in services]
        gc_handles = [g.handle for g in guards] + [sigint_gc.handle]
        add_sub, add_tmr, add_srv, add_gc = ws.add_subscription, ws.add_timer, ws.add_service, \
            ws.add_guard_condition
        ready = ws.get_ready_entities
        while True:
            ws.clear_entities()
            for h in sub_handles:
                add_sub(h)
            for h in tmr_handles:
                add_tmr(h)
            for h in srv_handles:
                add_srv(h)
            for h in gc_handles:
                add_gc(h)
            for w in waitables:
                w.add_to_wait_set(ws)
            ws.wait(timeout_ns)
            if not ctx.ok():
                raise ExternalShutdownException()
            worked = ran_timer = False
            if tmr_by_ptr:
                for ptr in ready("timer"):
                    t = tmr_by_ptr.get(ptr)
                    if t is not None and t.handle.is_timer_ready():
                        t.handle.call_timer()
                        _run(t.callback())
                        worked = ran_timer = True
            for ptr in ready("subscription"):
                entry = sub_by_ptr.get(ptr)
                if entry is not None and _take_all(entry):  # every queued message, not one per wait
                    worked = True
            if srv_by_ptr:
                for ptr in ready("service"):
                    srv = srv_by_ptr.get(ptr)
                    if srv is None:
                        continue
                    request, header = srv.handle.service_take_request(srv.srv_type.Request)
                    if header is not None:
                        srv.send_response(_run(srv.callback(request, srv.srv_type.Response())), header)
                    worked = True
            if gc_by_ptr:
                for ptr in ready("guard_condition"):
                    g = gc_by_ptr.get(ptr)
                    if g is not None and g.callback is not None:
                        _run(g.callback())
                        worked = True
            for w in waitables:
                if w.is_ready(ws):
                    _run(w.execute(w.take_data()))
                    worked = True
            if polled:
                now = time.monotonic()
                for entry, every in polled:
                    if batch.poll_due(now, id(entry[0]), every):
                        _take_all(entry)
            if batch.on_batch is not None:
                batch.on_batch()
            if not worked and not ready("subscription") and not ready("timer"):
                return  # a timeout or the signal guard condition: refresh the entity lists
            if until is not None and until():
                return
            if batch.pause_s:
                time.sleep(batch.pause_s)
            if ran_timer and (sum(1 for n in nodes for _ in n.subscriptions) != len(all_subs)
                              or sum(1 for n in nodes for _ in n.timers) != len(timers)):
                return  # a timer callback added or removed one (the recorder's discovery): refresh
