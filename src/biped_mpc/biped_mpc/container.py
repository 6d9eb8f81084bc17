"""controller_container: several controller nodes in one process, one spin loop (a composed controller).

    ros2 run biped_mpc controller_container [estimator_node] [mpc_node] [lowlevel_node] --ros-args \\
        --params-file config/shared.yaml --params-file config/estimator_node.yaml ...

The same node classes as their own executables (estimator_node.py, mpc_node.py, lowlevel_node.py), each
with its own name, parameters (every params file is read by every node; a node takes its own `/<name>`
block and the `/**` one), topics, MAC checks and /diagnostics; only the process is shared. They still talk
over their DDS topics: Fast DDS delivers a sample between two endpoints of one process without a transport,
and biped_ros.spin waits on all of them at once, so no hop between them costs a process wake-up. The one
1 kHz hop, the estimate to the low level, is an intra-process delivery as in rclcpp: the estimator hands its
BodyEstimate to the low level directly (what the plain loop does; no CDR, no MAC check inside the process;
the low level then has no /state_estimate subscription), before converting and publishing it to DDS for
every other reader (recorder, views), so the low level's command goes out first. With no node named: all
three. The nodes share one BipedKinematics, as the plain loop's controller does (biped_mpc.controller): it
keeps the legs' Pinocchio pass of the last configuration asked for, so the low level, asking at the estimate's
orientation and joints, reuses the estimator's pass of the same tick instead of running its own (~15 us per
tick on the lockstep path; the results are those of a fresh pass, the same inputs giving the same bits).
With the MPC inside, the lockstep MPC ticks need no process hop either, but its update runs in the
1 kHz loop's thread (0.2-2 ms every MPC period), which in realtime delays the low level's answers then.

Which process a node runs in changes no result: in lockstep a run is bit for bit that of separate processes
(tests/test_loop_vs_graph.py) as long as every estimate is within the input bounds (biped_mpc.inputs: a
separate low level refuses one that is not; the in-process hand-over does not check it). `biped run --compose
[NODES]` starts this instead of the separate processes.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import rclpy
from biped_ros.spin import CLOCK_POLLED, spin_node
from rclpy.utilities import remove_ros_args

from biped_mpc.kinematics import BipedKinematics
from biped_mpc.params import CONTROLLER_NODES


def node_names(argv: Sequence[str]) -> tuple[str, ...]:
    """The nodes named in `argv` (without the ROS arguments) in CONTROLLER_NODES order (biped_mpc.params: the
    order they are created and spun); all of them if none. ValueError names an unknown or repeated one."""
    names = list(argv)
    unknown = [n for n in names if n not in CONTROLLER_NODES]
    if unknown:
        raise ValueError(f"controller_container: unknown node(s) {unknown}: allowed {list(CONTROLLER_NODES)}")
    if len(set(names)) != len(names):
        raise ValueError(f"controller_container: a node named twice in {names}")
    return tuple(n for n in CONTROLLER_NODES if n in names) or CONTROLLER_NODES


def _node_class(name: str) -> type:
    if name == "estimator_node":
        from biped_mpc.estimator_node import EstimatorNode

        return EstimatorNode
    if name == "mpc_node":
        from biped_mpc.mpc_node import MpcNode

        return MpcNode
    from biped_mpc.lowlevel_node import LowLevelNode

    return LowLevelNode


def main(argv: Sequence[str] | None = None) -> None:
    args = list(sys.argv if argv is None else argv)
    try:
        names = node_names(remove_ros_args(args)[1:])
    except ValueError as e:
        print(e, file=sys.stderr)
        raise SystemExit(2) from None
    rclpy.init(args=args)
    local = {"estimator_node", "lowlevel_node"} <= set(names)  # the estimate handed over in the process
    kin = BipedKinematics()  # one for all (module docstring): one Pinocchio pass per tick, as the plain loop
    nodes = {n: (_node_class(n)(local_state=True, kinematics=kin) if local and n == "lowlevel_node"
                 else _node_class(n)(kinematics=kin))
             for n in names}
    if local:
        nodes["estimator_node"].local_readers.append(nodes["lowlevel_node"].on_local_state)
    # every node's /clock polled every 10 ms; the topics a node takes itself (the realtime estimator's joint
    # states and switches) left to it
    self_taken = frozenset().union(*(getattr(n, "self_taken", frozenset()) for n in nodes.values()))
    spin_node(list(nodes.values()), polled=CLOCK_POLLED, self_taken=self_taken)


if __name__ == "__main__":
    main()
