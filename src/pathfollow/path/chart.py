"""The chart of the space around the path: φ(y) = (η1, ξ1) and its first two derivatives.

η1 is the arc length travelled to the closest point (eq. 15), ξ1^j = ⟨e_{j+1}(λ*), y − σ(λ*)⟩
the transversal positions (eq. 17). With ε = y − σ(λ*), σk = σ^(k)(λ*) and
D = ‖σ1‖² − ⟨σ2, ε⟩ (= ‖σ1‖²(1 − κξ¹) for the Frenet frame), exact differentiation of
⟨σ1, ε⟩ = 0 gives

    λ̇ = ⟨σ1, ẏ⟩ / D
    λ̈ = [⟨σ1, ÿ⟩ + 2⟨σ2, ẏ⟩λ̇ − 3⟨σ1, σ2⟩λ̇² + ⟨ε, σ3⟩λ̇²] / D
    η2 = ‖σ1‖λ̇,  η̇2 = (⟨σ1, σ2⟩/‖σ1‖)λ̇² + ‖σ1‖λ̈
    ξ2^j = ⟨e, ẏ⟩ + ⟨e', ε⟩λ̇
    ξ̇2^j = ⟨e, ÿ⟩ + ⟨e', ε⟩λ̈ + ⟨e'', ε⟩λ̇² + 2⟨e', ẏ⟩λ̇ − ⟨e', σ1⟩λ̇²       (e = e_{j+1})

Dφ is the coefficient of ÿ, the drift D²φ[ẏ, ẏ] everything else. The 1/D in dλ*/dy is the
factor 1/(1 − κξ¹) that the paper's eq. (25) drops: on the path they agree, off it only this
form is exact. The chart is singular where D = 0 (|κξ| = 1); ``in_tube`` reports D > 0.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .frames import frame_jets, generator_jets
from .projection import closest_point
from .spline import arc_length

TUBE_MARGIN = 1e-9  # in the tube while 1 − κξ > this


def layout(p: int) -> dict[str, slice]:
    """Where each quantity sits in the flat output of :func:`chart_kernel`."""
    m = p - 1
    names = [
        ("lam", 1),
        ("eta", 1),
        ("eta_dot", 1),
        ("xi", m),
        ("xi_dot", m),
        ("jacobian", p * p),
        ("drift", p),
        ("in_tube", 1),
        ("tube_margin", 1),
    ]
    out, start = {}, 0
    for name, size in names:
        out[name] = slice(start, start + size)
        start += size
    return out


def output_size(p: int) -> int:
    return 3 + 2 * (p - 1) + p * p + p + 2


@nb.njit(cache=True)
def chart_kernel(x, coeffs, arc, period, mode, nx, ncoeffs, y, ydot, guess, out):
    """Project y on the path from ``guess``, then write φ, φ̇, Dφ and the drift into ``out``."""
    p = coeffs.shape[2]
    m = p - 1
    sig = np.empty((6, p))
    nsig = np.empty((3, max(ncoeffs.shape[2], 1)))
    G = np.empty((m, 3, p))
    E = np.empty((p, 3, p))
    lam = closest_point(x, coeffs, period, y, guess, sig)
    generator_jets(x, coeffs, period, mode, nx, ncoeffs, lam, sig, nsig, G)
    frame_jets(G, E)

    s11 = 0.0
    s12 = 0.0
    s2e = 0.0
    s1v = 0.0
    s2v = 0.0
    s3e = 0.0
    for k in range(p):
        e = y[k] - sig[0, k]
        s11 += sig[1, k] * sig[1, k]
        s12 += sig[1, k] * sig[2, k]
        s2e += sig[2, k] * e
        s3e += sig[3, k] * e
        s1v += sig[1, k] * ydot[k]
        s2v += sig[2, k] * ydot[k]
    n1 = np.sqrt(s11)
    d = s11 - s2e
    margin = d / s11
    dsafe = d if margin > TUBE_MARGIN else TUBE_MARGIN * s11
    lamdot = s1v / dsafe
    lamdd0 = (2.0 * s2v * lamdot - 3.0 * s12 * lamdot * lamdot + s3e * lamdot * lamdot) / dsafe

    i_xi = 3
    i_xd = 3 + m
    i_jac = 3 + 2 * m
    i_dr = i_jac + p * p
    out[0] = lam
    out[1] = arc_length(x, coeffs, arc, period, lam)
    out[2] = n1 * lamdot
    for k in range(p):
        out[i_jac + k] = n1 * sig[1, k] / dsafe
    out[i_dr] = (s12 / n1) * lamdot * lamdot + n1 * lamdd0
    for j in range(1, p):
        xi = 0.0
        ae = 0.0
        be = 0.0
        ev = 0.0
        e1v = 0.0
        e1s = 0.0
        for k in range(p):
            eps = y[k] - sig[0, k]
            xi += E[j, 0, k] * eps
            ae += E[j, 1, k] * eps
            be += E[j, 2, k] * eps
            ev += E[j, 0, k] * ydot[k]
            e1v += E[j, 1, k] * ydot[k]
            e1s += E[j, 1, k] * sig[1, k]
        out[i_xi + j - 1] = xi
        out[i_xd + j - 1] = ev + ae * lamdot
        for k in range(p):
            out[i_jac + j * p + k] = E[j, 0, k] + ae * sig[1, k] / dsafe
        out[i_dr + j] = (
            ae * lamdd0 + be * lamdot * lamdot + 2.0 * e1v * lamdot - e1s * lamdot * lamdot
        )
    out[i_dr + p] = 1.0 if margin > TUBE_MARGIN else 0.0
    out[i_dr + p + 1] = margin


@nb.njit(cache=True)
def frame_kernel(x, coeffs, period, mode, nx, ncoeffs, lam, E):
    """The frame and its two λ-derivatives at λ into ``E`` (p, 3, p); returns the framing ratio."""
    p = coeffs.shape[2]
    sig = np.empty((6, p))
    nsig = np.empty((3, max(ncoeffs.shape[2], 1)))
    G = np.empty((p - 1, 3, p))
    generator_jets(x, coeffs, period, mode, nx, ncoeffs, lam, sig, nsig, G)
    return frame_jets(G, E)
