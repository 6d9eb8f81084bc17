"""Three lockstep runs of the same short walk are bit-identical (issue 13, item 5).

The node graph in lockstep answers each tick only once its inputs of that tick are there, so the physics
sees the same torques in the same order on every run, whatever the scheduling. Compared exactly (float64
bits): every /joint_states sample (positions, velocities, efforts by tick), every /joint_command's efforts,
the /ground_truth/odom poses, the /state_estimate of every tick, and metrics.json without its wall-clock
figures (WALL_KEYS). About 40 s of wall time.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from installed import ROOT, requires_install

pytestmark = requires_install()
SCENARIO = ROOT / "tests/scenarios/walk_1p5s.yaml"
# wall-clock figures (the means over a run count each tick once: biped_bringup.bagdata drops the copies of
# tick 0 the sim re-publishes while it waits for discovery, 1504-1507 /state_estimate samples for 1501 ticks)
WALL_KEYS = ("wall_time_s", "real_time_factor", "sim_real_time_factor", "mpc_solve_ms", "mpc_update_ms",
             "bag")


def _series(out: Path) -> dict[str, np.ndarray]:
    from biped_bringup.bagio import read_bag

    bag = read_bag(out / "bag", topics=["/joint_states", "/joint_command", "/ground_truth/odom",
                                        "/state_estimate"])
    js = {}
    for _, m in bag["/joint_states"]:
        k = m.header.stamp.sec * 1000 + m.header.stamp.nanosec // 1_000_000
        js.setdefault(k, np.concatenate([m.position, m.velocity, m.effort]))
    cmd = {}
    for _, c in bag["/joint_command"]:
        cmd.setdefault(int(c.tick), np.asarray(c.effort))
    odom = {}
    for _, o in bag["/ground_truth/odom"]:
        k = o.header.stamp.sec * 1000 + o.header.stamp.nanosec // 1_000_000
        p, q = o.pose.pose.position, o.pose.pose.orientation
        odom.setdefault(k, np.array([p.x, p.y, p.z, q.w, q.x, q.y, q.z]))
    est = {}
    for _, e in bag["/state_estimate"]:
        p, v = e.pose.position, e.linear_velocity
        est.setdefault(int(e.tick), np.concatenate([[p.x, p.y, p.z, v.x, v.y, v.z], e.position, e.velocity]))
    return {name: np.stack([d[k] for k in sorted(d)]) for name, d in
            (("joint_states", js), ("joint_command", cmd), ("odom", odom), ("state_estimate", est))}


def test_three_lockstep_runs_are_identical(tmp_path: Path, graph_run) -> None:
    runs = [graph_run(SCENARIO, tmp_path / f"r{i}", timeout_s=120.0) for i in range(3)]
    for r in runs:
        assert r.code == 0, r.output[-2000:]
    first = _series(runs[0].out)
    assert len(first["joint_states"]) >= 1500, first["joint_states"].shape
    m0 = {k: v for k, v in runs[0].metrics.items() if k not in WALL_KEYS}
    assert m0["fell"] is False and m0["distance_x_m"] > 0.05, m0
    for r in runs[1:]:
        other = _series(r.out)
        for name, a in first.items():
            b = other[name]
            assert a.shape == b.shape, (name, a.shape, b.shape)
            assert a.tobytes() == b.tobytes(), (name, int(np.argmax(np.any(a != b, axis=1))))
        m = {k: v for k, v in r.metrics.items() if k not in WALL_KEYS}
        assert json.dumps(m, sort_keys=True) == json.dumps(m0, sort_keys=True)
