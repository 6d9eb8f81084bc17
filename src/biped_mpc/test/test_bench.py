"""The benchmark's command line and the graph benchmark's statistics. The MPC replay on QPs recorded from a
real walk is tested with the recording, in biped_bringup/test/test_qp_recording.py (it runs the plain loop).

Functional only: no wall-time assertion (timings depend on the machine and its load).
"""

import pytest

pytest.importorskip("qpsolvers")

from biped_mpc import bench  # noqa: E402


def test_cli_rejects_unknown_benchmark():
    assert bench.main(["bench", "nope"]) == 2
    assert bench.main(["graph"]) == 2  # biped_bringup.bench_graph runs it (it starts the node graph)


def test_bench_mpc_without_a_recorder_only_replays(capsys):
    """biped_mpc cannot record (the plain loop is in biped_bringup): without --load it refuses."""
    with pytest.raises(SystemExit) as e:
        bench.main(["bench", "mpc", "--n", "5"])
    assert e.value.code == 2
    assert "--load" in capsys.readouterr().err


def test_reference_polish_recovers_the_exact_optimum_from_an_interior_iterate():
    """min 1/2 |z - (2, 2)|^2 s.t. z_0 + z_1 <= 1, z_0 >= 0: optimum (0.5, 0.5), one row active. From an
    interior point 1e-3 away from it (as an interior-point method stops) the polish returns it to 1e-12; from
    a point whose near-active rows are the wrong set it returns None rather than a wrong answer."""
    import numpy as np
    h, f = np.eye(2), -np.array([2.0, 2.0])
    g, hv = np.array([[1.0, 1.0], [-1.0, 0.0]]), np.array([1.0, 0.0])
    a, b = np.zeros((0, 2)), np.zeros(0)
    z = bench.polish_on_active_set(h, f, g, hv, a, b, np.array([0.4995, 0.4995]))
    assert z is not None
    np.testing.assert_allclose(z, [0.5, 0.5], atol=1e-12)
    # only z_0 >= 0 near-active (slack 1e-7) and the true active row far (slack 0.9): no guess satisfies KKT
    assert bench.polish_on_active_set(h, f, g, hv, a, b, np.array([1e-7, 0.1])) is None


def test_reference_every_k_solves_only_those_problems():
    """reference_solutions(..., every=2): rows 0 and 2 are the full run's, row 1 is NaN (not computed)."""
    import numpy as np
    from biped_mpc.mpc import ConvexMpc, MpcConfig, MpcProblem

    k = 4
    mpc = ConvexMpc(MpcConfig(horizon=k))
    rng = np.random.default_rng(0)
    probs = []
    for _ in range(3):
        x0 = np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 0.5, rng.normal(scale=0.1, size=6), 9.81]
        x_ref = np.tile(x0, (k, 1))
        r_feet = np.tile([[0.0, 0.1, -0.5], [0.0, -0.1, -0.5]], (k, 1, 1))
        probs.append(MpcProblem(x0, x_ref, np.ones((k, 2), bool), r_feet, np.zeros((k, 2)), None, 0.0))
    full = bench.reference_solutions(mpc, probs)
    part = bench.reference_solutions(mpc, probs, every=2)
    assert np.all(np.isfinite(full))
    np.testing.assert_array_equal(part[[0, 2]], full[[0, 2]])
    assert np.all(np.isnan(part[1]))
