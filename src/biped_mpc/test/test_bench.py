"""The benchmark machinery runs on a handful of QPs recorded from a real walk and the solvers agree.

Functional only: no wall-time assertion (timings depend on the machine and its load).
"""

import json

import numpy as np
import pytest

pytest.importorskip("qpsolvers")

from biped_mpc.mpc import ConvexMpc, MpcConfig  # noqa: E402

from biped_mpc import bench, qp_record  # noqa: E402


@pytest.fixture(scope="module")
def rec():
    return qp_record.record_walk(120)


def test_record_walk_captures_real_problems(rec, tmp_path):
    assert len(rec.problems) == 120
    assert rec.falls == 0
    assert rec.live_success.all()
    p = rec.problems[-1]
    assert p.x_ref.shape == (10, 13) and p.contact.shape == (10, 2)
    path = tmp_path / "rec.npz"
    qp_record.save(str(path), rec)
    back = qp_record.load(str(path))
    assert len(back.problems) == 120
    np.testing.assert_array_equal(back.problems[7].x_ref, rec.problems[7].x_ref)
    np.testing.assert_array_equal(back.problems[7].leg_jacobians, rec.problems[7].leg_jacobians)


def test_command_programme_ramps():
    gait, cmd = qp_record.command_at(0.0)
    assert gait == "stand" and np.allclose(cmd, 0.0)
    _, cmd = qp_record.command_at(5.5)  # 0.5 s into the 0.5 m/s segment, ramp of 1 s
    assert cmd[0] == pytest.approx(0.25)


def test_qpsolvers_problem_matches_the_osqp_form(rec):
    mpc = ConvexMpc(MpcConfig())
    h, f, c, lo, hi = mpc.qp_matrices(rec.problems[5])
    prob = bench.qpsolvers_problem(h, f, c, lo, hi)
    z = bench.reference_solutions(mpc, [rec.problems[5]])[0]
    assert np.all(np.isfinite(z))
    cz = c @ z
    tol = 1e-6
    assert np.all(cz <= hi + tol) and np.all(cz >= lo - tol)
    assert np.all(prob.G @ z <= prob.h + tol)
    np.testing.assert_allclose(prob.A @ z, prob.b, atol=tol)


def test_bench_runs_and_solvers_agree(rec, tmp_path):
    res = bench.run_mpc_bench(rec, mpc_configs=[MpcConfig(), MpcConfig(solver="osqp")])
    assert set(res["solvers"]) >= {"daqp in ConvexMpc", "osqp", "daqp", "quadprog"}
    for name, s in res["solvers"].items():
        assert s["n"] >= 119 and s["failures"] == 0, name
        assert 0 < s["p50_ms"] <= s["p99_ms"] <= s["max_ms"], name
    # active-set solvers agree with the interior-point reference to well under 1 N / 1 N m
    assert res["solvers"]["daqp"]["max_dev"] < 0.1
    assert res["solvers"]["quadprog"]["max_dev"] < 0.1
    # OSQP (eps 1e-5) solves the same problems: its applied first-step wrench is close to the reference
    assert res["solvers"]["osqp"]["p50_dev_u0"] < 2.0
    # the default (DAQP inside ConvexMpc, exact) agrees with the reference like the other active-set solvers
    assert res["solvers"]["daqp in ConvexMpc"]["max_dev"] < 0.1
    assert res["mpc_update"]["n"] == 119
    json.dumps(res)  # serialisable as written by --json


def test_cli_rejects_unknown_benchmark():
    assert bench.main(["bench", "nope"]) == 2
    assert bench.main(["graph"]) == 2  # biped_bringup.bench_graph runs it (it starts the node graph)
