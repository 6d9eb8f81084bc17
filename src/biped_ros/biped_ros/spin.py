"""The lean single-node spin loop every node of the graph runs (`spin`), and `spin_node`, the main() body of
STYLE.md around it.

`rclpy.spin` runs `SingleThreadedExecutor.spin_once` per callback: every call gathers the node's entities,
builds a new wait set in Python, waits, wraps the one callback it runs in a Task and throws the rest of the
generator away. At 1 kHz in lockstep that executor overhead (not the nodes' work) was most of a node's CPU
time. `spin` below keeps one wait set for the node, and after each wait runs every ready timer, then takes
*every* queued message of every ready subscription (in the node's creation order) and calls its callback,
then services, guard conditions and waitables (QoS event handlers). Same callbacks, same arguments, same
single thread; callbacks may not be coroutines (none of ours is). The entity lists are refreshed whenever
a wait times out (`timeout_sec` of silence), so entities created later are picked up then.

Shutdown is what `rclpy.spin` does: the loop ends when the context is shut down (rclpy's SIGINT/SIGTERM
handler does that, and a signal guard condition wakes the wait), raising ExternalShutdownException as the
executor does (or returning when the context is found shut down between waits, as `rclpy.spin` does);
KeyboardInterrupt and exceptions of callbacks propagate (the nodes wrap theirs in
biped_ros.refusals.RefusalCounter.guard). A message that cannot be taken (its CDR does not deserialize) is
a "cdr" refusal of the node's `refusals` counter when it has one (logged otherwise), not an exception.
"""

from __future__ import annotations

import os
from contextlib import ExitStack

import rclpy
from rclpy.executors import ExternalShutdownException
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


def spin(node, timeout_sec: float = 0.1, until=None) -> None:
    """Spin `node` alone until its context is shut down, or until `until()` (checked after every wait) is
    true (module docstring). With BIPED_SPIN=rclpy in the environment this is plain `rclpy.spin(node)` /
    `spin_once` (for comparisons, or as a fallback)."""
    if os.environ.get("BIPED_SPIN", "lean") == "rclpy":
        if until is None:
            rclpy.spin(node)
        while until is not None and rclpy.ok(context=node.context) and not until():
            rclpy.spin_once(node, timeout_sec=timeout_sec)
        return
    ctx = node.context
    sigint_gc = SignalHandlerGuardCondition(ctx)
    try:
        while ctx.ok() and not (until is not None and until()):
            _spin_entities(node, ctx, sigint_gc, int(timeout_sec * 1e9), until)
    finally:
        sigint_gc.destroy()


def spin_node(node) -> None:
    """main() body per STYLE.md: spin `node` until Ctrl-C or external shutdown, then destroy it and shut
    rclpy down."""
    try:
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _spin_entities(node, ctx, sigint_gc, timeout_ns: int, until=None) -> None:
    """Wait and dispatch with the node's current entities until a wait times out, a callback created or
    destroyed a subscription or timer (then the caller refreshes them), or `until()` is true."""
    subs = list(node.subscriptions)
    timers = list(node.timers)
    services = list(node.services)
    guards = list(node.guards)
    waitables = list(node.waitables)
    with ExitStack() as stack:
        for e in (*subs, *timers, *services, *guards, sigint_gc):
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
        sub_by_ptr = {s.handle.pointer: (s.handle, s.msg_type, s.raw, s.callback,
                                         s._callback_type is Subscription.CallbackType.MessageOnly,
                                         s.topic_name)
                      for s in subs}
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
                if entry is None:
                    continue
                handle, msg_type, raw, callback, msg_only, topic = entry
                while True:  # every queued message, not just one per wait
                    try:
                        taken = handle.take_message(msg_type, raw)
                    except Exception as e:  # noqa: BLE001 (rmw: a sample that does not deserialize)
                        take_failed(node, topic, e)
                        worked = True
                        break
                    if taken is None:
                        break
                    worked = True
                    _run(callback(taken[0]) if msg_only else callback(*taken))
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
            if not worked and not ready("subscription") and not ready("timer"):
                return  # a timeout or the signal guard condition: refresh the entity lists
            if until is not None and until():
                return
            if ran_timer and (sum(1 for _ in node.subscriptions) != len(subs)
                              or sum(1 for _ in node.timers) != len(timers)):
                return  # a timer callback added or removed one (the recorder's discovery): refresh
