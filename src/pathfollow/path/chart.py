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

Past an open path's end (λ* held there, ⟨σ1, ε⟩ pointing out of the path), the chart is its
tangent line's at that end, the path's straight continuation: η1 = η1(end) + ⟨e_1, ε⟩ (below
0 before the start, beyond the length past the end), ξ1^j = ⟨e_{j+1}, ε⟩, Dφ the frame's
rows, no drift; exact there, and continuous with the chart inside across the end's normal
plane (its derivative is not, off the path: the curvature stops there). So a brake onto
the end sees how far past it the output is, and brings it back.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from ..layout import Field, offsets, offsets_type
from .frames import frame_jets, generator_jets
from .projection import closest_point
from .spline import arc_length

TUBE_MARGIN = 1e-9  # in the tube while 1 − κξ > this


class ChartData(NamedTuple):
    """The path as the compiled chart reads it: the spline and, for the rotation-minimizing
    frame, the spline of its transported normals (a placeholder for the Frenet frame)."""

    x: np.ndarray  # knots λ_i [m]
    coeffs: np.ndarray  # (segments, 6, p) quintic coefficients
    arc: np.ndarray  # arc length at each knot [m]
    period: float  # λ period [m] (0 for an open path)
    frame: int  # FRENET or ROTATION_MINIMIZING
    normal_x: np.ndarray
    normal_coeffs: np.ndarray


#: The chart's flat output, in order (see :mod:`pathfollow.layout`).
CHART_FIELDS = (
    Field("lam", "1", "m", "λ*, the closest-point parameter (unwrapped on closed paths)"),
    Field("eta1", "1", "m", "η1, arc length travelled along the path (eq. 15)"),
    Field("eta2", "1", "m/s", "η2, the tangential speed"),
    Field("xi1", "m", "m", "ξ1, the transversal positions (eq. 17)"),
    Field("xi2", "m", "m/s", "ξ2, the transversal velocities"),
    Field("jacobian", "pp", "", "Dφ(y), row-major: d(η1, ξ1)/dy"),
    Field("drift", "p", "", "D²φ(y)[ẏ, ẏ], so that (η̈1, ξ̈1) = Dφ ÿ + drift"),
    Field("in_tube", "1", "", "1 inside the tube |κξ| < 1, where the chart is regular", True),
    Field("tube_margin", "1", "", "D / ‖σ'‖², 1 − κξ¹ for the Frenet frame"),
)


ChartOffsets = offsets_type("ChartOffsets", CHART_FIELDS, __name__)


def chart_offsets(p: int):
    """Where each of :data:`CHART_FIELDS` starts in :func:`chart_kernel`'s output."""
    return offsets(ChartOffsets, CHART_FIELDS, p)


@nb.njit(cache=True, error_model="numpy")
def chart_kernel(path, lay, y, ydot, guess, out):
    """Project y on ``path`` (a :class:`ChartData`) from ``guess``, then write φ, φ̇, Dφ and
    the drift into ``out`` at the offsets ``lay`` (:func:`chart_offsets`)."""
    x, coeffs, period = path.x, path.coeffs, path.period
    p = coeffs.shape[2]
    m = p - 1
    sig = np.empty((6, p))  # (local scratch: LLVM knows it aliases nothing; faster than
    nsig = np.empty((3, max(path.normal_coeffs.shape[2], 1)))  # buffers passed in)
    G = np.empty((m, 3, p))
    E = np.empty((p, 3, p))
    lam = closest_point(x, coeffs, period, y, guess, sig)
    generator_jets(x, coeffs, period, path.frame, path.normal_x, path.normal_coeffs, lam, sig,
                   nsig, G)  # fmt: skip
    frame_jets(G, E)

    s11 = 0.0
    s12 = 0.0
    s1e = 0.0
    s2e = 0.0
    s1v = 0.0
    s2v = 0.0
    s3e = 0.0
    for k in range(p):
        e = y[k] - sig[0, k]
        s11 += sig[1, k] * sig[1, k]
        s12 += sig[1, k] * sig[2, k]
        s1e += sig[1, k] * e
        s2e += sig[2, k] * e
        s3e += sig[3, k] * e
        s1v += sig[1, k] * ydot[k]
        s2v += sig[2, k] * ydot[k]
    n1 = np.sqrt(s11)
    if period == 0.0 and (
        (lam <= x[0] and s1e < 0.0) or (lam >= x[x.shape[0] - 1] and s1e > 0.0)
    ):  # past an open path's end: its tangent line's chart
        _tangent_line_chart(path, lay, y, ydot, lam, sig, E, n1, s1e, s1v, out)
        return
    d = s11 - s2e
    margin = d / s11
    dsafe = d if margin > TUBE_MARGIN else TUBE_MARGIN * s11
    lamdot = s1v / dsafe
    lamdd0 = (2.0 * s2v * lamdot - 3.0 * s12 * lamdot * lamdot + s3e * lamdot * lamdot) / dsafe

    i_xi = lay.xi1
    i_xd = lay.xi2
    i_jac = lay.jacobian
    i_dr = lay.drift
    out[lay.lam] = lam
    out[lay.eta1] = arc_length(x, coeffs, path.arc, period, lam)
    out[lay.eta2] = n1 * lamdot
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
    out[lay.in_tube] = 1.0 if margin > TUBE_MARGIN else 0.0
    out[lay.tube_margin] = margin


@nb.njit(cache=True, error_model="numpy")
def _tangent_line_chart(path, lay, y, ydot, lam, sig, E, n1, s1e, s1v, out):
    """:func:`chart_kernel` past an open path's end λ* = ``lam``: the chart of the tangent
    line there, σ(λ*) + s e_1 (``s1e`` = ⟨σ1, ε⟩, ``s1v`` = ⟨σ1, ẏ⟩, ``n1`` = ‖σ1‖)."""
    p = y.shape[0]
    out[lay.lam] = lam
    out[lay.eta1] = arc_length(path.x, path.coeffs, path.arc, path.period, lam) + s1e / n1
    out[lay.eta2] = s1v / n1
    for k in range(p):
        out[lay.jacobian + k] = sig[1, k] / n1
    out[lay.drift] = 0.0
    for j in range(1, p):
        xi = 0.0
        ev = 0.0
        for k in range(p):
            xi += E[j, 0, k] * (y[k] - sig[0, k])
            ev += E[j, 0, k] * ydot[k]
            out[lay.jacobian + j * p + k] = E[j, 0, k]
        out[lay.xi1 + j - 1] = xi
        out[lay.xi2 + j - 1] = ev
        out[lay.drift + j] = 0.0
    out[lay.in_tube] = 1.0
    out[lay.tube_margin] = 1.0


@nb.njit(cache=True, error_model="numpy")
def frame_kernel(path, lam, E):
    """The frame and its two λ-derivatives at λ into ``E`` (p, 3, p); returns the framing ratio."""
    p = path.coeffs.shape[2]
    sig = np.empty((6, p))
    nsig = np.empty((3, max(path.normal_coeffs.shape[2], 1)))
    G = np.empty((p - 1, 3, p))
    generator_jets(path.x, path.coeffs, path.period, path.frame, path.normal_x,
                   path.normal_coeffs, lam, sig, nsig, G)  # fmt: skip
    return frame_jets(G, E)
