"""Loaded by every Python process started with this folder first on PYTHONPATH (scripts/publish_times.sh):
wraps rclpy's Publisher.publish to sum the publishing thread's CPU time per topic, written at exit to
$BIPED_PUBLISH_TIMES_DIR/<pid>.json as {"argv": [...], "stats": {topic: [publishes, ns]}}."""

import atexit
import json
import os
import sys
import time

_dir = os.environ.get("BIPED_PUBLISH_TIMES_DIR")
if _dir:
    try:
        import rclpy.publisher as _publisher
    except ImportError:  # not a ROS process
        _publisher = None
    if _publisher is not None:
        _orig = _publisher.Publisher.publish
        _stats: dict = {}

        def publish(self, msg):
            t0 = time.thread_time_ns()
            _orig(self, msg)
            s = _stats.setdefault(self.topic_name, [0, 0])
            s[0] += 1
            s[1] += time.thread_time_ns() - t0

        _publisher.Publisher.publish = publish

        def _dump():
            if _stats:
                with open(os.path.join(_dir, f"{os.getpid()}.json"), "w") as f:
                    json.dump({"argv": sys.argv, "stats": _stats}, f)

        atexit.register(_dump)
