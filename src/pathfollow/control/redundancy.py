"""Redundancy resolution (paper eqs. 30-33).

Among all u with β u + α = v, take the one nearest r(x) in the W-norm:

    u = β†(v − α) + (I − β†β) r = r + β†(v − α − β r),   β† = W⁻¹βᵀ(βW⁻¹βᵀ)⁻¹      (eq. 33)

r(x) biases each arm input toward the middle of its (possibly artificial) joint interval
(eq. 31) and is zero for the base inputs (eq. 32). A steering rate γ_s is biased the same way
toward the middle of the steering range, as the paper suggests for steering limits:
r = −(γ_s,max / ψ_max) ψ. Near rank loss of β the inverse is damped:
βW⁻¹βᵀ + μ²I with μ² = max(0, ε² − λ_min(βW⁻¹βᵀ)), exact whenever λ_min >= ε².
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from ..linalg import cholesky_solve
from .qp import _cholesky


class Limits(NamedTuple):
    """The intervals of eq. (31): preferred joint intervals [rad], input bounds, the optional
    joint-rate damping k_d, and the steering range ψ_max [rad] with its rate scale [rad/s]."""

    q_min: np.ndarray
    q_max: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    posture_damping: np.ndarray
    steering_limit: float
    steering_rate_limit: float


@nb.njit(cache=True, error_model="numpy")
def preferred_input(q, dq, psi, limits, r):
    """r(x) of eqs. (31)-(32) for :class:`Limits`, plus an optional joint-rate term −k_d q̇;
    the steering entries biased toward ψ = 0: r = −(γ_s,max / ψ_max) ψ."""
    n = q.shape[0]
    lo, hi = limits.q_min, limits.q_max
    for i in range(n):
        slope = (limits.u_max[i] - limits.u_min[i]) / (hi[i] - lo[i])
        r[i] = -slope * (q[i] - lo[i]) + limits.u_max[i] - limits.posture_damping[i] * dq[i]
    ds = psi.shape[0]
    for i in range(n, r.shape[0] - ds):
        r[i] = 0.0
    for i in range(ds):
        r[r.shape[0] - ds + i] = -(limits.steering_rate_limit / limits.steering_limit) * psi[i]


class RedundancyWork(NamedTuple):
    """Scratch space of :func:`resolve`, allocated once per controller."""

    bw: np.ndarray  # βW⁻¹ (p, ni)
    gram: np.ndarray  # βW⁻¹βᵀ (p, p), then its Cholesky factor's workspace
    chol: np.ndarray  # (p, p)
    rhs: np.ndarray  # (p, 1)
    eig: np.ndarray  # (p, p), Jacobi's working copy
    w_inv: np.ndarray  # (ni, ni): W⁻¹ with the steering barrier of :func:`steering_weights`
    base_gram: np.ndarray  # (3, 3): Gram matrix of β's base and steering columns


def redundancy_work(p: int, ni: int) -> RedundancyWork:
    return RedundancyWork(np.zeros((p, ni)), np.zeros((p, p)), np.zeros((p, p)), np.zeros((p, 1)),
                          np.zeros((p, p)), np.zeros((ni, ni)), np.zeros((3, 3)))  # fmt: skip


@nb.njit(cache=True, error_model="numpy")
def smallest_eigenvalue(S, k, scratch):
    """λ_min of the leading k × k block of a symmetric matrix: closed form for k <= 3, cyclic
    Jacobi rotations otherwise (``scratch`` (≥k, ≥k) is overwritten)."""
    if k == 1:
        return S[0, 0]
    if k == 2:
        mean = 0.5 * (S[0, 0] + S[1, 1])
        half = 0.5 * (S[0, 0] - S[1, 1])
        return mean - np.sqrt(half * half + S[0, 1] * S[0, 1])
    if k == 3:
        # trigonometric solution of the characteristic cubic (Smith 1961)
        off = S[0, 1] ** 2 + S[0, 2] ** 2 + S[1, 2] ** 2
        mean = (S[0, 0] + S[1, 1] + S[2, 2]) / 3.0
        d0, d1, d2 = S[0, 0] - mean, S[1, 1] - mean, S[2, 2] - mean
        spread = np.sqrt((d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * off) / 6.0)
        if spread < 1e-300:
            return mean
        b00, b11, b22 = d0 / spread, d1 / spread, d2 / spread
        b01, b02, b12 = S[0, 1] / spread, S[0, 2] / spread, S[1, 2] / spread
        det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
        det += b02 * (b01 * b12 - b11 * b02)
        half_det = min(max(0.5 * det, -1.0), 1.0)
        phi = np.arccos(half_det) / 3.0
        return mean + 2.0 * spread * np.cos(phi + 2.0 * np.pi / 3.0)
    return _jacobi_smallest(S, k, scratch)


@nb.njit(cache=True, error_model="numpy")
def _jacobi_smallest(S, k, A):
    """λ_min by cyclic Jacobi rotations (Golub & Van Loan, Alg. 8.5.3) on a copy in A."""
    for i in range(k):
        for j in range(k):
            A[i, j] = S[i, j]
    for _ in range(50):
        off = 0.0
        scale = 0.0
        for i in range(k):
            scale += A[i, i] * A[i, i]
            for j in range(i + 1, k):
                off += A[i, j] * A[i, j]
        if off <= 1e-30 * scale or off == 0.0:
            break
        for i in range(k - 1):
            for j in range(i + 1, k):
                if A[i, j] == 0.0:
                    continue
                tau = (A[j, j] - A[i, i]) / (2.0 * A[i, j])
                t = (1.0 if tau >= 0.0 else -1.0) / (abs(tau) + np.sqrt(1.0 + tau * tau))
                c = 1.0 / np.sqrt(1.0 + t * t)
                s = t * c
                for r in range(k):  # A ← A G (columns i, j)
                    ai, aj = A[r, i], A[r, j]
                    A[r, i] = c * ai - s * aj
                    A[r, j] = s * ai + c * aj
                for r in range(k):  # A ← Gᵀ A (rows i, j)
                    ai, aj = A[i, r], A[j, r]
                    A[i, r] = c * ai - s * aj
                    A[j, r] = s * ai + c * aj
    low = A[0, 0]
    for i in range(1, k):
        low = min(low, A[i, i])
    return low


@nb.njit(cache=True, error_model="numpy")
def steering_weights(w_inv, psi, psi_max, out):
    """W⁻¹ into ``out`` with each steering rate's weight raised as its angle nears ±ψ_max: its
    weight is divided by 1 − (ψ/ψ_max)² (floored at 1e-3), so steering further costs more.

    The paper's bias (eq. 31 applied to ψ) alone does not keep ψ inside its limits once the
    output needs steering; this barrier does (a test checks it on a car-like base).
    """
    ni = w_inv.shape[0]
    for i in range(ni):
        for j in range(ni):
            out[i, j] = w_inv[i, j]
    ds = psi.shape[0]
    for i in range(ds):
        frac = psi[i] / psi_max
        f = max(1.0 - frac * frac, 1e-3)
        k = ni - ds + i
        s = np.sqrt(f)
        for j in range(ni):
            out[k, j] *= s
            out[j, k] *= s
    return out


@nb.njit(cache=True, error_model="numpy")
def base_sigma_min(beta, n, gram):
    """Smallest singular value of β's base and steering columns (0 without a base): zero
    when the base alone cannot move the output in every direction it has, e.g. a car-like
    base at rest, whose steering column vanishes. ``gram`` (3, 3) is scratch."""
    k = beta.shape[1] - n
    if k == 0:
        return 0.0
    p = beta.shape[0]
    for i in range(k):
        for j in range(k):
            acc = 0.0
            for r in range(p):
                acc += beta[r, n + i] * beta[r, n + j]
            gram[i, j] = acc
    return np.sqrt(max(smallest_eigenvalue(gram, k, gram), 0.0))


@nb.njit(cache=True, error_model="numpy")
def resolve(beta, alpha, v, r, w_inv, eps2, work, u):
    """Eq. (33) with damping; writes u and returns (σ_min(β), μ²). ``work``: a
    :class:`RedundancyWork`."""
    p, ni = beta.shape
    bw, S, L, rhs = work.bw, work.gram, work.chol, work.rhs
    for i in range(p):  # βW⁻¹
        for j in range(ni):
            acc = 0.0
            for k in range(ni):
                acc += beta[i, k] * w_inv[k, j]
            bw[i, j] = acc
    _times_transposed(bw, beta, S)  # βW⁻¹βᵀ
    for i in range(p):  # v − α − β r
        acc = v[i] - alpha[i]
        for k in range(ni):
            acc -= beta[i, k] * r[k]
        rhs[i, 0] = acc
    shifted = work.eig  # S − ε²I: it has a Cholesky factor iff λ_min(S) > ε² (p³/6
    for i in range(p):  # multiplications, where an eigenvalue costs Jacobi sweeps)
        for j in range(p):
            shifted[i, j] = S[i, j]
        shifted[i, i] -= eps2
    mu2 = 0.0
    if not _cholesky(shifted, p, L):  # λ_min ≤ ε²: damp by what it lacks
        lam_min = smallest_eigenvalue(S, p, work.eig)
        mu2 = eps2 - lam_min if lam_min < eps2 else 0.0
    for i in range(p):
        S[i, i] += mu2
    cholesky_solve(S, rhs, L)  # rhs ← the Lagrange multipliers
    for j in range(ni):  # u = r + (βW⁻¹)ᵀ multipliers
        acc = r[j]
        for i in range(p):
            acc += bw[i, j] * rhs[i, 0]
        u[j] = acc
    _times_transposed(beta, beta, S)  # ββᵀ, for σ_min(β)
    sig2 = smallest_eigenvalue(S, p, work.eig)
    return np.sqrt(max(sig2, 0.0)), mu2


@nb.njit(cache=True, error_model="numpy")
def _times_transposed(a, b, S):
    """S = a bᵀ for a product known to be symmetric (its upper triangle, mirrored)."""
    p, ni = a.shape
    for i in range(p):
        for j in range(i, p):
            acc = 0.0
            for k in range(ni):
                acc += a[i, k] * b[j, k]
            S[i, j] = acc
            S[j, i] = acc
