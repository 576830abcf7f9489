"""Redundancy resolution (eqs. 30-33) and its damped inverse."""

import numpy as np
import pytest
from scipy.optimize import minimize

from pathfollow.control.redundancy import (
    Limits,
    preferred_input,
    redundancy_work,
    resolve,
    smallest_eigenvalue,
)


@pytest.mark.parametrize("p", [2, 3, 4, 5])
def test_smallest_eigenvalue_matches_lapack(p):
    rng = np.random.default_rng(p)
    for _ in range(200):
        A = rng.normal(size=(p, p + 2)) * rng.uniform(1e-4, 1e2)
        S = A @ A.T
        expected = np.linalg.eigvalsh(S)[0]
        assert smallest_eigenvalue(S, p, np.empty((p, p))) == pytest.approx(expected, rel=1e-7,
                                                       abs=1e-10 * np.abs(S).max())  # fmt: skip


def test_resolve_is_the_constrained_minimum_of_eq30():
    rng = np.random.default_rng(1)
    for _ in range(20):
        beta = rng.normal(size=(3, 6))
        alpha, v, r = rng.normal(size=3), rng.normal(size=3), rng.normal(size=6)
        W = np.diag(rng.uniform(0.1, 10.0, size=6))
        u = np.empty(6)
        resolve(beta, alpha, v, r, np.linalg.inv(W), 0.0, redundancy_work(3, 6), u)
        np.testing.assert_allclose(beta @ u + alpha, v, atol=1e-10)  # eq. (29)
        res = minimize(
            lambda x, r=r, W=W: (x - r) @ W @ (x - r), np.zeros(6), method="SLSQP",
            constraints={"type": "eq",
                         "fun": lambda x, b=beta, a=alpha, v=v: b @ x + a - v},
            options={"ftol": 1e-14, "maxiter": 500},
        )  # fmt: skip
        np.testing.assert_allclose(u, res.x, atol=1e-5)


def test_damped_inverse_near_rank_loss_stays_finite_and_reports_it():
    beta = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0 + 1e-9, 0.0]])
    u = np.empty(3)
    work = redundancy_work(3, 3)
    sigma, mu2 = resolve(beta, np.zeros(3), np.ones(3), np.zeros(3), np.eye(3), 1e-6, work, u)
    assert sigma < 1e-7 and mu2 > 0.0  # σ_min from λ_min(ββᵀ): resolved to ~√eps ‖β‖
    assert np.all(np.isfinite(u)) and np.abs(u).max() < 1e3


def test_preferred_input_of_eq31_and_32():
    q = np.array([0.0, 0.5, 1.0])
    r = np.empty(6)
    limit = np.full(3, 24.0)
    limits = Limits(np.zeros(3), np.ones(3), -limit, limit, np.zeros(3), 0.5, 1.0)
    preferred_input(q, np.zeros(3), np.array([0.2]), limits, r)
    # max at q_min, 0 mid, min at q_max; base 0; steering pushed back toward ψ = 0
    np.testing.assert_allclose(r, [24.0, 0.0, -24.0, 0.0, 0.0, -0.4])


def test_steering_weight_rises_toward_the_limit():
    from pathfollow.control.redundancy import steering_weights

    w_inv = np.diag([1.0, 2.0, 4.0])
    free = steering_weights(w_inv, np.array([0.0]), 0.5, np.empty((3, 3)))
    near = steering_weights(w_inv, np.array([0.45]), 0.5, np.empty((3, 3)))
    np.testing.assert_allclose(free, w_inv)
    assert near[2, 2] == pytest.approx(4.0 * (1 - 0.9**2))  # W⁻¹ shrinks: steering costs more
    np.testing.assert_allclose(near[:2, :2], w_inv[:2, :2])
