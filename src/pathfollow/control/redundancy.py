"""Redundancy resolution (paper eqs. 30-33).

Among all u with β u + α = v, take the one nearest r(x) in the W-norm:

    u = β†(v − α) + (I − β†β) r = r + β†(v − α − β r),   β† = W⁻¹βᵀ(βW⁻¹βᵀ)⁻¹      (eq. 33)

r(x) biases each arm input toward the middle of its (possibly artificial) joint interval
(eq. 31) and is zero for the base inputs (eq. 32). Near rank loss of β the inverse is damped:
βW⁻¹βᵀ + μ²I with μ² = max(0, ε² − λ_min(βW⁻¹βᵀ)), exact whenever λ_min >= ε².
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def preferred_input(q, dq, q_min, q_max, u_min, u_max, posture_damping, n_inputs, r):
    """r(x) of eqs. (31)-(32), plus an optional joint-rate term −k_d q̇ (0 by default)."""
    n = q.shape[0]
    for i in range(n):
        slope = (u_max[i] - u_min[i]) / (q_max[i] - q_min[i])
        r[i] = -slope * (q[i] - q_min[i]) + u_max[i] - posture_damping[i] * dq[i]
    for i in range(n, n_inputs):
        r[i] = 0.0


@nb.njit(cache=True)
def resolve(beta, alpha, v, r, w_inv, eps2, u):
    """Eq. (33) with damping; writes u and returns (σ_min(β), μ²)."""
    p = beta.shape[0]
    bw = beta @ w_inv  # βW⁻¹
    S = bw @ beta.T
    lam_min = np.linalg.eigvalsh(S)[0]
    mu2 = eps2 - lam_min if lam_min < eps2 else 0.0
    for i in range(p):
        S[i, i] += mu2
    rhs = v - alpha - beta @ r
    lagrange = np.linalg.solve(S, rhs)
    u[:] = r + bw.T @ lagrange
    sig2 = np.linalg.eigvalsh(beta @ beta.T)[0]
    return np.sqrt(max(sig2, 0.0)), mu2
