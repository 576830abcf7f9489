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

import numba as nb
import numpy as np


@nb.njit(cache=True)
def preferred_input(q, dq, q_min, q_max, u_min, u_max, posture_damping, psi, steer, r):
    """r(x) of eqs. (31)-(32), plus an optional joint-rate term −k_d q̇; the steering entries
    biased toward ψ = 0 with ``steer`` = (ψ_max [rad], γ_s,max [rad/s])."""
    n = q.shape[0]
    for i in range(n):
        slope = (u_max[i] - u_min[i]) / (q_max[i] - q_min[i])
        r[i] = -slope * (q[i] - q_min[i]) + u_max[i] - posture_damping[i] * dq[i]
    ds = psi.shape[0]
    for i in range(n, r.shape[0] - ds):
        r[i] = 0.0
    for i in range(ds):
        r[r.shape[0] - ds + i] = -(steer[1] / steer[0]) * psi[i]


@nb.njit(cache=True)
def smallest_eigenvalue(S):
    """λ_min of a symmetric matrix: closed form for 2×2 and 3×3, LAPACK otherwise."""
    p = S.shape[0]
    if p == 2:
        mean = 0.5 * (S[0, 0] + S[1, 1])
        half = 0.5 * (S[0, 0] - S[1, 1])
        return mean - np.sqrt(half * half + S[0, 1] * S[0, 1])
    if p == 3:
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
    return np.linalg.eigvalsh(S)[0]


@nb.njit(cache=True)
def steering_weights(w_inv, psi, psi_max):
    """W⁻¹ with each steering rate's weight raised as its angle nears ±ψ_max: its weight is
    divided by 1 − (ψ/ψ_max)² (floored at 1e-3), so steering further costs more and more.

    The paper's bias (eq. 31 applied to ψ) alone does not keep ψ inside its limits once the
    output needs steering; this barrier does (a test checks it on a car-like base).
    """
    out = w_inv.copy()
    ni = w_inv.shape[0]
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


@nb.njit(cache=True)
def base_sigma_min(beta, n):
    """Smallest singular value of β's base and steering columns (0 without a base): zero
    when the base alone cannot move the output in every direction it has, e.g. a car-like
    base at rest, whose steering column vanishes."""
    k = beta.shape[1] - n
    if k == 0:
        return 0.0
    cols = np.ascontiguousarray(beta[:, n:])
    gram = cols.T @ cols
    if k == 1:
        return np.sqrt(gram[0, 0])
    return np.sqrt(max(smallest_eigenvalue(gram), 0.0))


@nb.njit(cache=True)
def resolve(beta, alpha, v, r, w_inv, eps2, u):
    """Eq. (33) with damping; writes u and returns (σ_min(β), μ²)."""
    p = beta.shape[0]
    bw = beta @ w_inv  # βW⁻¹
    S = bw @ beta.T
    lam_min = smallest_eigenvalue(S)
    mu2 = eps2 - lam_min if lam_min < eps2 else 0.0
    for i in range(p):
        S[i, i] += mu2
    rhs = v - alpha - beta @ r
    lagrange = np.linalg.solve(S, rhs)
    u[:] = r + bw.T @ lagrange
    sig2 = smallest_eigenvalue(beta @ beta.T)
    return np.sqrt(max(sig2, 0.0)), mu2
