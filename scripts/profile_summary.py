"""Summarise py-spy raw profiles (`py-spy record -f raw`) of graph nodes: where a tick's CPU goes.

    python scripts/profile_summary.py PROFILE.txt [...]      (scripts/profile_graph.sh writes them)

Per file: the share of samples in rclpy's publish (serialize + DDS write), rclpy's take, the spin loop's own
lines (py-spy counts its wait set's wait as busy), the control or physics math (the core modules, Pinocchio,
MuJoCo), message conversion (ros_io, stamps) and the rest of the Python (callbacks), and the six most
frequent leaf frames.
"""

from __future__ import annotations

import collections
import sys

CORE = ("estimator.py", "lowlevel.py", "kinematics.py", "planner.py", "mpc.py", "simulator.py", "pinocchio",
        "mujoco", "leg_momentum.py", "dynamics.py")


def category(frames: list[str]) -> str:
    stack = ";".join(frames)
    if "spin.py" in frames[-1]:
        return "spin loop (its wait set's wait included)"
    if "take_message" in stack:
        return "rclpy take (deserialize)"
    if "publish" in stack:
        return "rclpy publish (serialize + DDS write)"
    if any(k in stack for k in CORE):
        return "control or physics math"
    if "ros_io" in stack or "stamps" in stack:
        return "message <-> numpy conversion"
    return "other Python (spin loop, callbacks)"


def summarise(path: str) -> str:
    total = 0
    leaf: collections.Counter[str] = collections.Counter()
    cat: collections.Counter[str] = collections.Counter()
    for line in open(path):
        stack, _, n = line.rstrip().rpartition(" ")
        if not stack:
            continue
        frames = stack.split(";")
        total += int(n)
        leaf[frames[-1][:90]] += int(n)
        cat[category(frames)] += int(n)
    lines = [f"== {path}: {total} samples"]
    lines += [f"   {k:40s} {100 * v / total:5.1f} %" for k, v in cat.most_common()]
    lines += [f"      leaf {100 * v / total:5.1f} %  {k}" for k, v in leaf.most_common(6)]
    return "\n".join(lines)


if __name__ == "__main__":
    for p in sys.argv[1:]:
        print(summarise(p))
