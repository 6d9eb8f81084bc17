"""Per-node CPU accounting of the main thread, loaded into every node process by scripts/cpu_account.sh
(this folder is put first on PYTHONPATH; Python imports `sitecustomize` at start-up). With BIPED_CPU_ACCOUNT
set to a directory, a process whose program name ends in `_node` times with `time.thread_time` (CPU of the
calling thread) every `Publisher.publish` and every subscription callback wrapped by
biped_ros.refusals.RefusalCounter.guard (all of the graph's), and writes {publish, callbacks (s), n_pub,
n_cb, main_total (s of main-thread CPU since start-up)} to DIR/<program>.<pid>.json at exit.
A measurement tool only: nothing of the project imports it."""

from __future__ import annotations

import atexit
import json
import os
import sys
import time

_OUT = os.environ.get("BIPED_CPU_ACCOUNT")
_NAME = os.path.basename(sys.argv[0]) if sys.argv else ""


def _install(out: str) -> None:
    import rclpy.publisher

    from biped_ros import refusals

    acc = {"publish": 0.0, "callbacks": 0.0, "n_pub": 0, "n_cb": 0}
    nested = [0]
    publish = rclpy.publisher.Publisher.publish

    def timed_publish(self, msg):  # type: ignore[no-untyped-def]
        t = time.thread_time()
        publish(self, msg)
        acc["publish"] += time.thread_time() - t
        acc["n_pub"] += 1

    guard = refusals.RefusalCounter.guard

    def timed_guard(self, topic, callback, *args, **kwargs):  # type: ignore[no-untyped-def]
        guarded = guard(self, topic, callback, *args, **kwargs)

        def timed(*a):  # type: ignore[no-untyped-def]
            if nested[0]:
                return guarded(*a)
            nested[0] += 1
            t = time.thread_time()
            try:
                return guarded(*a)
            finally:
                acc["callbacks"] += time.thread_time() - t
                acc["n_cb"] += 1
                nested[0] -= 1
        return timed

    rclpy.publisher.Publisher.publish = timed_publish  # type: ignore[method-assign]
    refusals.RefusalCounter.guard = timed_guard  # type: ignore[method-assign]
    t0 = time.thread_time()

    def dump() -> None:
        acc["main_total"] = time.thread_time() - t0
        with open(os.path.join(out, f"{_NAME}.{os.getpid()}.json"), "w") as fh:
            json.dump(acc, fh)
    atexit.register(dump)


if _OUT and _NAME.endswith("_node"):
    try:
        _install(_OUT)
    except Exception as e:  # noqa: BLE001 (a measurement aid must never stop a node)
        print(f"cpu_account: not installed: {e}", file=sys.stderr)
