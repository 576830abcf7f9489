"""Partial feedback linearization (paper eqs. 22-24), composed from the two halves.

The virtual outputs (η1, ξ1) depend on the state only through y, so with ÿ = a + B u from the
robot and (η̈1, ξ̈1) = Dφ ÿ + D²φ[ẏ, ẏ] from the path chart:

    α = Dφ a + D²φ[ẏ, ẏ]   (L_f² of eq. 23),      β = Dφ B   (L_g L_f of eq. 24)

Dφ carries the factor 1/(1 − κξ¹) that the paper's eq. (25) drops (see the path chart).
"""

from __future__ import annotations

import numba as nb
import numpy as np


def linearize(jacobian: np.ndarray, drift: np.ndarray, a: np.ndarray, B: np.ndarray):
    """(α, β) of eqs. (23)-(24) from the chart's Dφ (p, p) and drift and the robot's a, B."""
    alpha, beta = np.empty(len(drift)), np.empty((len(drift), B.shape[1]))
    alpha_beta(np.ascontiguousarray(jacobian).ravel(), drift, a, B, alpha, beta)
    return alpha, beta


@nb.njit(cache=True, error_model="numpy")
def alpha_beta(jacobian, drift, a, B, alpha, beta):
    """α and β of eqs. (23)-(24) into ``alpha``, ``beta``; ``jacobian`` is Dφ flat, row-major."""
    p, ni = B.shape
    for i in range(p):
        acc = drift[i]
        for k in range(p):
            acc += jacobian[i * p + k] * a[k]
        alpha[i] = acc
        for j in range(ni):
            acc = 0.0
            for k in range(p):
                acc += jacobian[i * p + k] * B[k, j]
            beta[i, j] = acc
