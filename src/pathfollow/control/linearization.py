"""Partial feedback linearization (paper eqs. 22-24), composed from the two halves.

The virtual outputs (η1, ξ1) depend on the state only through y, so with ÿ = a + B u from the
robot and (η̈1, ξ̈1) = Dφ ÿ + D²φ[ẏ, ẏ] from the path chart:

    α = Dφ a + D²φ[ẏ, ẏ]   (L_f² of eq. 23),      β = Dφ B   (L_g L_f of eq. 24)

Dφ carries the factor 1/(1 − κξ¹) that the paper's eq. (25) drops (see the path chart).
"""

from __future__ import annotations

import numba as nb


@nb.njit(cache=True)
def alpha_beta(jacobian, drift, a, B):
    """(α, β) of eqs. (23)-(24) from the chart's Dφ, drift and the robot's a, B."""
    return jacobian @ a + drift, jacobian @ B
