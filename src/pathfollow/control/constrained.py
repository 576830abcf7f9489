"""Eq. (33) with hard limits: the QP that replaces the pseudo-inverse when a limit binds.

    minimize ‖u − r‖²_W   subject to   β u = v − α   and the limit rows C u <= d
                                        (:mod:`pathfollow.control.limits`)

is eq. (33) itself while no row is violated (the step then keeps eq. 33's u, bit for bit).
When the limits and the path cannot all be met, the path's equations give way in a fixed
priority, never the limits (each stage runs only if the one before is infeasible):

====  ============================================================================
1     the path exact: every row of β u = v − α an equality
2     the speed gives way: η's row becomes a penalty w_η (β_η u − ν_η)², ξ's stay exact,
      so the output slows down (down to a stop) on the path instead of leaving it
3     the cross-track rows give way too, with a larger penalty w_ξ >> w_η
4     only the input bounds stay (a start so far outside a limit that the barriers
      cannot all be met with the inputs there are)
====  ============================================================================

With eq. (33)'s damping active (μ² > 0, near rank loss of β), the path's rows are penalties of
weight 1/μ² from stage 1 on, which is eq. (33)'s damped inverse (push-through identity).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from .limits import clip_to_boxes, limit_rows, passes_a_limit, row_columns, row_count
from .qp import INACCURATE, SOLVED, QPWork, _chol_solve, _cholesky, qp_work, solve_qp

#: what :func:`constrain` did (the diagnostics' ``limit_stage``)
UNCONSTRAINED, PATH_EXACT, SPEED_RELAXED, PATH_RELAXED, INPUTS_ONLY, UNSOLVED = 0, 1, 2, 3, 4, 5

#: the penalties of the path's rows that give way, relative to W (stages 2 and 3): far above
#: W and each other, and low enough that H stays well conditioned for the solver (with 1e6 and
#: 1e9 its answers failed their own check at TIAGo's reach edge, every stage in turn)
SPEED_PENALTY, CROSS_TRACK_PENALTY = 1e4, 1e6
#: a row counts as passed beyond this share of (1 + |d|)
TOLERANCE = 1e-9


class CheckWork(NamedTuple):
    """Buffers of :func:`passes_limits`, the step's own (small: reading a record of arrays
    costs a reference count per array)."""

    qdd: np.ndarray  # (n,) q̈ of eq. (33)'s u
    minv_diag: np.ndarray  # (n,) the diagonal of M⁻¹ (joints with damping only)
    column: np.ndarray  # (n,) scratch


def check_work(n: int) -> CheckWork:
    return CheckWork(np.zeros(n), np.zeros(n), np.zeros(n))


class ConstrainedWork(NamedTuple):
    """Buffers of :func:`constrain`, allocated once per controller."""

    C: np.ndarray  # (mc, ni) the limit rows
    d: np.ndarray  # (mc,)
    minv: np.ndarray  # (n, n) M⁻¹
    fq: np.ndarray  # (n,) the joints' drift acceleration −M⁻¹(Cq̇ + G + Dq̇)
    column: np.ndarray  # (max(n, ni),)
    W: np.ndarray  # (ni, ni) W, the inverse of the W⁻¹ in use
    W_chol: np.ndarray  # (ni, ni)
    H: np.ndarray  # (ni, ni)
    g: np.ndarray  # (ni,)
    E: np.ndarray  # (p, ni) the path's rows kept exact
    f: np.ndarray  # (p,)
    nu: np.ndarray  # (p,) v − α
    qp: QPWork


def constrained_work(n: int, db: int, ds: int, p: int, w_inv: np.ndarray) -> ConstrainedWork:
    """Buffers for an arm of n joints on a base with δb, δs inputs, p outputs; ``w_inv`` the
    controller's W⁻¹ (W is kept, inverted once)."""
    ni = n + db + ds
    mc = row_count(n, db, ds)
    qp = qp_work(ni, p, mc)
    qp.first[:], qp.last[:] = row_columns(n, db, ds)
    return ConstrainedWork(np.zeros((mc, ni)), np.zeros(mc), np.zeros((n, n)), np.zeros(n),
                           np.zeros(max(n, ni)), np.linalg.inv(w_inv), np.zeros((ni, ni)),
                           np.zeros((ni, ni)), np.zeros(ni), np.zeros((p, ni)), np.zeros(p),
                           np.zeros(p), qp)  # fmt: skip


@nb.njit(cache=True, error_model="numpy", inline="always")
def passes_limits(lim, check, q, dq, gamma_b, psi, m_chol, m_solved, gain, damping, rho, dt,
                  u):  # fmt: skip
    """Whether eq. (33)'s ``u`` passes a row of the
    :class:`~pathfollow.control.limits.HardLimits` ``lim`` (then :func:`constrain` replaces
    it): q̈ from one solve, checked limit by limit without building the rows. ``m_chol`` is
    M's Cholesky factor and ``m_solved[:, 0]`` M⁻¹(Cq̇ + G + Dq̇), as the robot's kinematics
    left them."""
    n = q.shape[0]
    qdd, col, diag = check.qdd, check.column, check.minv_diag
    for j in range(n):
        qdd[j] = gain[j] * u[j]
    _chol_solve(m_chol, n, qdd)
    for j in range(n):
        qdd[j] -= m_solved[j, 0]
    if damping_any(damping):
        _inverse_diagonal(m_chol, n, diag, col)
    return passes_a_limit(lim, q, dq, gamma_b, psi, qdd, diag, damping, u, rho, dt, TOLERANCE)


@nb.njit(cache=True, error_model="numpy")
def constrain(lim, cw, beta, alpha, v, r, w_inv, mu2, q, dq, gamma_b, psi, m_chol, m_solved,
              gain, damping, rho, dt, u):  # fmt: skip
    """Keep the :class:`~pathfollow.control.limits.HardLimits` ``lim``, which eq. (33)'s
    solution in ``u`` passes (:func:`passes_limits`): ``u`` is replaced by the QP's.
    ``m_chol`` and ``m_solved`` as for :func:`passes_limits`. Returns (stage, binding row or
    −1, rows active, η's shortfall v_η − η̈1 [m/s²])."""
    n = q.shape[0]
    p, ni = beta.shape
    col = cw.column
    for c in range(n):  # M⁻¹ by columns, from the factor the kinematics made
        for j in range(n):
            col[j] = 0.0
        col[c] = 1.0
        _chol_solve(m_chol, n, col)
        for j in range(n):
            cw.minv[j, c] = col[j]
        cw.fq[c] = -m_solved[c, 0]
    C, d = cw.C, cw.d
    limit_rows(lim, q, dq, gamma_b, psi, cw.minv, cw.fq, gain, damping, rho, dt, C, d)
    mc = C.shape[0]
    W = cw.W  # W (the constant one, unless the steering barrier scaled W⁻¹: then its inverse)
    if psi.shape[0] > 0:
        _cholesky(w_inv, ni, cw.W_chol)
        for c in range(ni):
            for j in range(ni):
                col[j] = 0.0
            col[c] = 1.0
            _chol_solve(cw.W_chol, ni, col)
            for j in range(ni):
                W[j, c] = col[j]
    scale = 0.0
    for j in range(ni):
        scale = max(scale, W[j, j])
    for i in range(p):
        cw.nu[i] = v[i] - alpha[i]
    stage = PATH_EXACT
    outcome = -1
    while stage <= INPUTS_ONLY:
        if stage == INPUTS_ONLY:  # only the boxes on u: drop the barriers' rows
            for i in range(n):
                for k in range(4):
                    d[6 * i + k] = np.inf
            for j in range(gamma_b.shape[0]):
                d[6 * n + 4 * j] = np.inf
                d[6 * n + 4 * j + 1] = np.inf
            for j in range(psi.shape[0]):
                d[mc - 4 * (psi.shape[0] - j)] = np.inf
                d[mc - 4 * (psi.shape[0] - j) + 1] = np.inf
        me = _objective(cw, W, beta, r, mu2, scale, stage)
        outcome, _ = solve_qp(cw.H, cw.g, cw.E, cw.f, me, C, d, mc, TOLERANCE, 8 * (mc + p),
                              cw.qp)  # fmt: skip
        if outcome == SOLVED:
            break
        if stage == INPUTS_ONLY and outcome == INACCURATE:
            outcome = SOLVED  # bounds on u alone are always feasible: the clip below meets them
            break
        stage += 1
    if outcome != SOLVED:  # (numerically lost): eq. (33)'s u inside the input bounds
        for i in range(n):
            u[i] = min(max(u[i], lim.u_lower[i]), lim.u_upper[i])
        return UNSOLVED, -1, 0, 0.0
    x = cw.qp.x
    for j in range(ni):
        u[j] = x[j]
    clip_to_boxes(lim, n, gamma_b.shape[0], u)
    lam = cw.qp.multipliers
    me_used = _equalities(stage, p, mu2)  # the inequalities' multipliers follow these
    binding, strongest, active = -1, 0.0, 0
    for i in range(mc):
        mult = lam[me_used + i]
        if mult > 0.0:
            active += 1
            norm = 0.0
            for j in range(ni):
                norm += C[i, j] * C[i, j]
            weight = mult * np.sqrt(norm)
            if weight > strongest:
                binding, strongest = i, weight
    achieved = alpha[0]
    for j in range(ni):
        achieved += beta[0, j] * u[j]
    return stage, binding, active, v[0] - achieved


@nb.njit(cache=True, error_model="numpy")
def damping_any(damping):
    for i in range(damping.shape[0]):
        if damping[i] != 0.0:
            return True
    return False


@nb.njit(cache=True, error_model="numpy")
def _inverse_diagonal(L, n, out, z):
    """diag(M⁻¹) = the squared column norms of L⁻¹, for M = L Lᵀ: z = L⁻¹ e_c by a forward
    solve from row c down (its entries above c are 0); ``z`` (>= n,) is scratch."""
    for c in range(n):
        z[c] = 1.0 / L[c, c]
        acc = z[c] * z[c]
        for i in range(c + 1, n):
            v = 0.0
            for m in range(c, i):
                v -= L[i, m] * z[m]
            z[i] = v / L[i, i]
            acc += z[i] * z[i]
        out[c] = acc


@nb.njit(cache=True, error_model="numpy")
def _equalities(stage, p, mu2):
    """How many of the path's rows are exact equalities in ``stage``."""
    if mu2 > 0.0 or stage >= PATH_RELAXED:
        return 0
    if stage == SPEED_RELAXED:
        return p - 1
    return p


@nb.njit(cache=True, error_model="numpy")
def _objective(cw, W, beta, r, mu2, scale, stage):
    """H, g and the exact rows (E, f) of ``stage``; returns their number. Row 0 of β is η's,
    the others ξ's; a penalty w (βᵢ u − νᵢ)² adds w βᵢᵀβᵢ to H and −w βᵢ νᵢ to g."""
    p, ni = beta.shape
    H, g, E, f, nu = cw.H, cw.g, cw.E, cw.f, cw.nu
    for a in range(ni):
        acc = 0.0
        for b in range(ni):
            H[a, b] = W[a, b]
            acc -= W[a, b] * r[b]
        g[a] = acc
    me = 0
    for i in range(p):
        norm = 0.0
        for j in range(ni):
            norm += beta[i, j] * beta[i, j]
        norm = max(norm, 1e-300)
        if i == 0 and stage >= SPEED_RELAXED:
            weight = SPEED_PENALTY * scale / norm
            if mu2 > 0.0:
                weight = min(weight, 1.0 / mu2)
        elif i > 0 and stage >= PATH_RELAXED:
            weight = CROSS_TRACK_PENALTY * scale / norm
            if mu2 > 0.0:
                weight = min(weight, 1.0 / mu2)
        elif mu2 > 0.0:
            weight = 1.0 / mu2
        else:
            for j in range(ni):
                E[me, j] = beta[i, j]
            f[me] = nu[i]
            me += 1
            continue
        for a in range(ni):
            g[a] -= weight * beta[i, a] * nu[i]
            for b in range(ni):
                H[a, b] += weight * beta[i, a] * beta[i, b]
    return me
