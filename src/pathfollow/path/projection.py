"""The closest point on the path, λ* of eq. (14).

Local by design: a safeguarded Newton iteration from the previous λ*, so a self-intersecting
path is followed through its crossings. The search is global only when no guess is given:
a coarse sampling of the whole curve, then Newton. Closed paths keep λ unwrapped (it grows
past the period lap after lap); open paths clamp it to their ends.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .spline import Spline, derivatives, evaluate, segment, wrap

MAX_ITERATIONS = 60
STEP_TOLERANCE = 1e-9  # stop after a Newton step below this fraction of a knot span


@nb.njit(cache=True, error_model="numpy")
def closest_point(x, coeffs, period, y, lam, sig):
    """Newton on g(λ) = ⟨σ'(λ), y − σ(λ)⟩ = 0 from ``lam``; ``sig`` (≥3, p) is scratch.

    Step g / D with D = ‖σ'‖² − ⟨y − σ, σ''⟩ (the second derivative of ½‖y − σ‖²), or the
    gradient step g / ‖σ'‖² where D <= 0; every step capped at half a knot span.
    """
    p = coeffs.shape[2]
    lo = x[0]
    hi = x[x.shape[0] - 1]
    for _ in range(MAX_ITERATIONS):
        derivatives(x, coeffs, period, lam, 2, sig)
        g = 0.0
        s11 = 0.0
        s2e = 0.0
        for k in range(p):
            e = y[k] - sig[0, k]
            g += sig[1, k] * e
            s11 += sig[1, k] * sig[1, k]
            s2e += sig[2, k] * e
        d = s11 - s2e
        step = g / d if d > 1e-12 * s11 else g / s11
        i = segment(x, wrap(x, period, lam))
        cap = 0.5 * (x[i + 1] - x[i])
        if step > cap:
            step = cap
        elif step < -cap:
            step = -cap
        new = lam + step
        if period == 0.0:
            new = min(max(new, lo), hi)
        done = abs(new - lam) <= STEP_TOLERANCE * (x[i + 1] - x[i])
        lam = new
        if done:
            break
    return lam


def coarse_samples(spline: Spline, per_segment: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Parameters and points of a coarse sampling, for the global first search."""
    sub = np.linspace(0.0, 1.0, per_segment + 1)[:-1]
    lam = (spline.x[:-1, None] + np.diff(spline.x)[:, None] * sub[None, :]).ravel()
    if spline.period == 0.0:
        lam = np.concatenate((lam, spline.x[-1:]))
    return lam, evaluate(spline, lam, 0)
