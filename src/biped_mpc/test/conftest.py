"""Shared test data of biped_mpc's QP tests (test_qp_build.py, test_stance_qp.py)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from biped_mpc.dynamics import N_STATE
from biped_mpc.mpc import MpcProblem


def _random_problem(rng: np.random.Generator, k: int, jacobians: bool = True, disturbance: bool = True,
                   yaw_zero: bool = False) -> MpcProblem:
    """A walking-like problem: state near standing at 0.5 m, a random contact table, feet within 0.3 m."""
    x0 = np.r_[rng.normal(scale=0.05, size=2), rng.uniform(-3, 3), rng.normal(scale=0.5, size=2), 0.5,
               rng.normal(scale=0.3, size=6), 9.81]
    x_ref = np.tile(x0, (k, 1)) + rng.normal(scale=0.02, size=(k, N_STATE))
    x_ref[:, 12] = 9.81
    contact = rng.random((k, 2)) < 0.7
    r_feet = np.tile([[0.0, 0.1, -0.5], [0.0, -0.1, -0.5]], (k, 1, 1))
    r_feet = r_feet + rng.normal(scale=0.05, size=(k, 2, 3))
    foot_yaw = np.zeros((k, 2)) if yaw_zero else x0[2] + rng.normal(scale=0.2, size=(k, 2))
    jac = rng.normal(scale=0.2, size=(2, 6, 5)) if jacobians else None
    d = None
    if disturbance:
        d = np.zeros((k, N_STATE))
        d[:, 6:9] = rng.normal(scale=0.05, size=(k, 3))
    yaw_avg = 0.0 if yaw_zero else float(x0[2] + rng.normal(scale=0.1))
    return MpcProblem(x0, x_ref, contact, r_feet, foot_yaw, jac, yaw_avg, d)



@pytest.fixture
def random_problem() -> Callable[..., MpcProblem]:
    """random_problem(rng, k, jacobians=True, disturbance=True, yaw_zero=False) -> a random MpcProblem."""
    return _random_problem
