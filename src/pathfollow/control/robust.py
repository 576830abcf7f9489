"""The robust term of the paper's experiment (Sec. 5, its reference [8]): a Lyapunov redesign
of the transversal loop against model error (Khalil, *Nonlinear Systems*, §14.2).

Each ξ chain closes as ẋ = A x + B(v + δ), x = (ξ1, ξ2), A = [[0, 1], [−k1, −k2]], B = (0, 1),
with δ the mismatch a wrong model leaves (with integral action x = (∫ξ1, ξ1, ξ2) and A the
companion matrix of s³ + k2 s² + k1 s + k0). With P from AᵀP + PA = −I, w = 2BᵀPx
(= 2 P[-1] · x per chain, stacked over the p − 1 chains), the term added to v_ξ is

    −ϱ w / ‖w‖   where ϱ‖w‖ >= ε_b,    −ϱ² w / ε_b   inside the boundary layer,

which makes V = xᵀPx decrease whenever ‖δ‖ <= ϱ, outside a layer of size ε_b. ϱ is the bound
on the mismatch [m/s²] (``robust_bound``), ε_b the boundary layer (``boundary_layer``); ϱ = 0
turns the term off. It is not the damping ρ of eq. (8).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from ..errors import ConfigError


class RobustTerm(NamedTuple):
    """The term's constants: ϱ [m/s²], ε_b, and the last row of P (P_∫ = 0 without the
    integral)."""

    bound: float
    layer: float
    p_integral: float
    p_xi: float
    p_xi_dot: float


def robust_parameters(
    bound: float, layer: float, k1: float, k2: float, k0: float = 0.0
) -> RobustTerm:
    """The :class:`RobustTerm` for gains (k0, k1, k2)."""
    if not (bound >= 0.0 and layer > 0.0):
        raise ConfigError("robust_bound", (bound, layer), "need ϱ >= 0 and ε_b > 0",
                          f"ϱ = {bound}, ε_b = {layer}")  # fmt: skip
    if k0 == 0.0:
        A = np.array([[0.0, 1.0], [-k1, -k2]])
        P = solve_continuous_lyapunov(A.T, -np.eye(2))
        return RobustTerm(float(bound), float(layer), 0.0, float(P[0, 1]), float(P[1, 1]))
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-k0, -k1, -k2]])
    P = solve_continuous_lyapunov(A.T, -np.eye(3))
    return RobustTerm(float(bound), float(layer), float(P[2, 0]), float(P[2, 1]), float(P[2, 2]))


@nb.njit(cache=True, error_model="numpy")
def lyapunov_redesign(xi_int, xi, xi_dot, term, v_xi):
    """Add the robust term (a :class:`RobustTerm`) to ``v_xi`` in place."""
    m = xi.shape[0]
    norm2 = 0.0
    for j in range(m):
        w = 2.0 * (term.p_integral * xi_int[j] + term.p_xi * xi[j] + term.p_xi_dot * xi_dot[j])
        norm2 += w * w
    norm = np.sqrt(norm2)
    outside = term.bound * norm >= term.layer
    for j in range(m):
        w = 2.0 * (term.p_integral * xi_int[j] + term.p_xi * xi[j] + term.p_xi_dot * xi_dot[j])
        if outside:
            v_xi[j] -= term.bound * w / norm
        else:
            v_xi[j] -= term.bound * term.bound * w / term.layer
