"""The step's QP solver (pathfollow.control.qp) against daqp, a field solver, on random problems
of the step's sizes, degenerate ones included."""

import daqp
import numpy as np
import pytest

from pathfollow.control.qp import INFEASIBLE, SOLVED, qp_work, solve_qp


def _problem(rng, degenerate):
    nv = int(rng.integers(3, 13))
    me = int(rng.integers(0, min(4, nv)))
    mc = int(rng.integers(2, 50))
    Q = rng.normal(size=(nv, nv))
    H = Q @ Q.T + 0.1 * np.eye(nv)
    g = rng.normal(size=nv)
    E, f = rng.normal(size=(max(me, 1), nv)), rng.normal(size=max(me, 1))
    C, d = rng.normal(size=(mc, nv)), rng.uniform(-0.5, 2.0, size=mc)
    if degenerate:
        C[1], d[1] = C[0], d[0]  # a duplicate row
        if me:
            C[-1], d[-1] = E[0], f[0] + 0.1  # an inequality parallel to an equality
        d[rng.integers(0, mc)] = np.inf  # a row that is off
    return H, g, E, f, me, C, d, mc


def _daqp(H, g, E, f, me, C, d):
    on = np.isfinite(d)
    A = np.vstack([E[:me], C[on]])
    upper = np.concatenate([f[:me], d[on]])
    lower = np.concatenate([f[:me], np.full(on.sum(), -1e30)])
    sense = np.zeros(len(upper), dtype=np.int32)
    sense[:me] = 5  # equality
    x, _, exitflag, _ = daqp.solve(H, g, A, upper, lower, sense, primal_tol=1e-10)
    return x, exitflag


@pytest.mark.parametrize("degenerate", [False, True])
def test_agrees_with_daqp(degenerate):
    rng = np.random.default_rng(7 if degenerate else 8)
    outcomes = {SOLVED: 0, INFEASIBLE: 0}
    for _ in range(300):
        H, g, E, f, me, C, d, mc = _problem(rng, degenerate)
        work = qp_work(len(g), max(me, 1), mc)
        outcome, _ = solve_qp(H, g, E, f, me, C, d, mc, 1e-10, 200, work)
        x, exitflag = _daqp(H, g, E, f, me, C, d)
        assert (exitflag == 1) == (outcome == SOLVED)
        outcomes[outcome] += 1
        if outcome == SOLVED:
            assert np.abs(work.x - x).max() <= 1e-6 * (1.0 + np.abs(x).max())
            on = np.isfinite(d)
            assert np.all(C[on] @ work.x <= d[on] + 1e-8 * (1 + np.abs(d[on])))
            lam = work.multipliers[me : me + mc]
            assert np.all(lam >= 0.0)
            # KKT: Hx + g + Eᵀν + Cᵀλ = 0 for some ν; project out the equalities' span
            residual = H @ work.x + g + C.T @ lam
            if me:
                nu = np.linalg.lstsq(E[:me].T, -residual, rcond=None)[0]
                residual += E[:me].T @ nu
            assert np.abs(residual).max() <= 1e-6 * (1.0 + np.abs(g).max())
    assert outcomes[SOLVED] > 100 and outcomes[INFEASIBLE] > 10  # both kinds were met


def test_no_violated_row_returns_the_equality_constrained_minimum():
    rng = np.random.default_rng(3)
    nv, me = 8, 3
    Q = rng.normal(size=(nv, nv))
    H, g = Q @ Q.T + np.eye(nv), rng.normal(size=nv)
    E, f = rng.normal(size=(me, nv)), rng.normal(size=me)
    C, d = rng.normal(size=(20, nv)), np.full(20, 1e6)
    work = qp_work(nv, me, 20)
    outcome, iterations = solve_qp(H, g, E, f, me, C, d, 20, 1e-10, 200, work)
    Hi = np.linalg.inv(H)
    x0 = -Hi @ g
    x = x0 + Hi @ E.T @ np.linalg.solve(E @ Hi @ E.T, f - E @ x0)
    assert outcome == SOLVED and iterations == me
    np.testing.assert_allclose(work.x, x, rtol=1e-10, atol=1e-12)
    assert np.all(work.multipliers == 0.0)


def test_a_warm_start_from_another_problem_changes_nothing():
    """The rows active at the last solve are offered first: from an unrelated problem of the
    same size that must not change the answer."""
    rng = np.random.default_rng(11)
    nv, me, mc = 10, 2, 40
    work = qp_work(nv, me, mc)
    compared, with_active = 0, 0
    for _ in range(200):
        Q = rng.normal(size=(nv, nv))
        H, g = Q @ Q.T + 0.1 * np.eye(nv), rng.normal(size=nv)
        E, f = rng.normal(size=(me, nv)), rng.normal(size=me)
        C, d = rng.normal(size=(mc, nv)), rng.uniform(0.2, 2.0, size=mc)
        outcome, _ = solve_qp(H, g, E, f, me, C, d, mc, 1e-10, 400, work)
        x, exitflag = _daqp(H, g, E, f, me, C, d)
        assert (exitflag == 1) == (outcome == SOLVED)
        if outcome == SOLVED:
            assert np.abs(work.x - x).max() <= 1e-6 * (1.0 + np.abs(x).max())
            compared += 1
            with_active += bool(np.any(work.multipliers[me:] > 0))
    assert compared > 50 and with_active > 20  # warm starts with rows to offer were met
