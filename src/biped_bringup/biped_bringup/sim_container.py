"""sim_container: the simulator and the recorder in one process, one spin loop (`biped run --record-in-sim`).

    ros2 run biped_bringup sim_container --ros-args --params-file config/shared.yaml \\
        --params-file config/sim_node.yaml --params-file config/recorder_node.yaml ...

The same two node classes as sim_node and recorder_node, each with its own name, parameters (every params
file is read by both; a node takes its own `/<name>` block and the `/**` one), topics and /diagnostics; only
the process is shared. Why: every message the sim publishes goes to the recorder, and a delivery to another
process costs the publisher some 20 us of CPU per message and reader, plus a wake-up of the reader's Fast DDS
threads; inside one process Fast DDS hands the sample over without a transport (README, "Benchmarks").
What else changes: the recorder cannot sleep between its batches (the sim's loop must not), so each of its
subscriptions is polled every `take_period` (biped_ros.spin `polled`, by node) instead, which is the same
10 ms batching; the sim's realtime /joint_command stays self-taken by the sim alone.

Lifecycle: the recorder is created first (it sees tick 0); the run ends as sim_node's does (the scenario's
end: exit 0; a diverging simulation: 1; a bad parameter: 2) or on SIGINT/SIGTERM (exit 0); then the sim is
closed (its video finished), and the recorder drains what is still queued as recorder_node does after its
stop signal (until DRAIN_QUIET_S without a message, at most DRAIN_MAX_S) and closes the bag. A SIGKILL loses
what recorder_node would lose (the open segment: `biped bag-recover`), and the sim with it.
"""

from __future__ import annotations

import signal
import sys

import rclpy
from biped_ros.spin import spin
from biped_sim.sim_node import SimNode, SimStop
from rclpy.executors import ExternalShutdownException

from biped_bringup.recorder_node import RecorderNode, drain


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):  # recorder_node's: stop stepping, then drain
        signal.signal(sig, lambda signum, frame: stop.append(signum))
    rec = sim = None
    code = 0
    try:
        rec = RecorderNode()
        try:
            sim = SimNode()
        except (ValueError, OSError) as e:
            print(f"sim_container: sim_node: bad parameter: {e}", file=sys.stderr)
            code = 2
        else:
            try:
                # the recorder's every subscription polled at its batch period (it may not sleep here)
                spin([sim, rec], 0.1, until=lambda: bool(stop),
                     polled={(rec.get_name(), None): rec.take_period}, on_batch=rec.write_batch,
                     self_taken=sim.self_taken)
            except SimStop as s:
                code = s.code
            finally:
                sim.close()
        drain(rec)  # what is still queued, before the bag is closed
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if sim is not None:
            sim.destroy_node()
        if rec is not None:
            rec.close()
            rec.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)


if __name__ == "__main__":
    main()
