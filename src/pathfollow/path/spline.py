"""The C⁴ quintic through the waypoints, and its fast evaluation.

scipy fits the spline (``make_interp_spline``, k = 5); we then keep one polynomial per segment,
``σ(λ) = Σ_k C[i, k] (λ − x_i)^k``, and evaluate it with Horner's rule in compiled code, so a
control step makes no scipy call. The parameter is re-set to cumulative arc length a few times,
so that ``‖σ'‖ ≈ 1`` and λ reads in metres; arc length itself (η1, eq. 15) is still integrated
exactly, by Gauss-Legendre quadrature.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy.interpolate import make_interp_spline

DEGREE = 5
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(8)
_REPARAMETRIZATIONS = 3


@dataclass(frozen=True)
class Spline:
    """Piecewise quintic: knots ``x`` (n+1,), coefficients ``coeffs`` (n, 6, p) in ascending
    powers of ``λ − x_i``, cumulative arc length ``arc`` (n+1,) [m], ``period`` (0 when open)."""

    x: np.ndarray
    coeffs: np.ndarray
    arc: np.ndarray
    period: float

    @property
    def dim(self) -> int:
        return int(self.coeffs.shape[2])

    @property
    def length(self) -> float:
        """Arc length of the whole curve (one lap when closed) [m]."""
        return float(self.arc[-1])


def fit_quintic(points: np.ndarray, closed: bool, params: np.ndarray | None = None) -> Spline:
    """Interpolating C⁴ quintic through ``points`` (M, p), parametrized by arc length.

    Open curves take ``σ''' = σ'''' = 0`` at both ends (three points give the parabola through
    them); two points take ``σ'' = σ''' = 0``, the straight segment. Closed curves are periodic
    (the last point repeats the first). ``params``, when given, fixes the parameter instead of
    re-setting it to arc length (used for splines that are not the path itself).
    """
    if params is not None:
        return _fit_once(params, points, closed, with_arc=False)
    chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
    knots = np.concatenate(([0.0], np.cumsum(chords)))
    spline = _fit_once(knots, points, closed, with_arc=True)
    for _ in range(_REPARAMETRIZATIONS):
        spline = _fit_once(spline.arc.copy(), points, closed, with_arc=True)
    return spline


def _fit_once(knots: np.ndarray, points: np.ndarray, closed: bool, with_arc: bool) -> Spline:
    p = points.shape[1]
    if closed:
        bc: object = "periodic"
    else:
        zero = np.zeros(p)
        low = (2, 3) if len(points) == 2 else (3, 4)
        bc = ([(low[0], zero), (low[1], zero)], [(low[0], zero), (low[1], zero)])
    bspline = make_interp_spline(knots, points, k=DEGREE, bc_type=bc)
    starts = knots[:-1]
    coeffs = np.empty((len(starts), DEGREE + 1, p))
    for k in range(DEGREE + 1):
        coeffs[:, k, :] = bspline(starts, nu=k) / math.factorial(k)
    period = float(knots[-1] - knots[0]) if closed else 0.0
    arc = segment_arc_lengths(knots, coeffs) if with_arc else np.zeros(len(knots))
    return Spline(knots.astype(float), coeffs, arc, period)


def segment_arc_lengths(knots: np.ndarray, coeffs: np.ndarray) -> np.ndarray:
    """Cumulative arc length at each knot [m], 8-point Gauss-Legendre on every segment."""
    h = np.diff(knots)
    t = 0.5 * h[:, None] * (_GL_NODES[None, :] + 1.0)  # (n, 8)
    deriv = np.zeros((*t.shape, coeffs.shape[2]))
    for k in range(DEGREE, 0, -1):
        deriv = deriv * t[..., None] + k * coeffs[:, None, k, :]
    speed = np.linalg.norm(deriv, axis=2)
    seg = 0.5 * h * (speed @ _GL_WEIGHTS)
    return np.concatenate(([0.0], np.cumsum(seg)))


# ---------------------------------------------------------------- compiled evaluation


@nb.njit(cache=True, error_model="numpy")
def wrap(x: np.ndarray, period: float, lam: float) -> float:
    """λ taken into ``[x_0, x_0 + period)`` for closed curves; unchanged for open ones."""
    if period > 0.0:
        return lam - period * math.floor((lam - x[0]) / period)
    return lam


@nb.njit(cache=True, error_model="numpy")
def segment(x: np.ndarray, lam: float) -> int:
    """Index i of the segment with ``x_i <= λ < x_{i+1}`` (end segments extend outward)."""
    n = x.shape[0] - 1
    if lam <= x[0]:
        return 0
    if lam >= x[n]:
        return n - 1
    lo, hi = 0, n
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if x[mid] <= lam:
            lo = mid
        else:
            hi = mid
    return lo


@nb.njit(cache=True, error_model="numpy")
def derivatives(x, coeffs, period, lam, order, out):
    """Write σ(λ), σ'(λ), …, σ^(order)(λ) into ``out[0..order]`` (rows of length p)."""
    lam = wrap(x, period, lam)
    i = segment(x, lam)
    t = lam - x[i]
    p = coeffs.shape[2]
    for d in range(order + 1):
        for j in range(p):
            acc = 0.0
            for k in range(DEGREE, d - 1, -1):
                fac = 1.0
                for m in range(k - d + 1, k + 1):
                    fac *= m
                acc = acc * t + fac * coeffs[i, k, j]
            out[d, j] = acc


@nb.njit(cache=True, error_model="numpy")
def arc_length(x, coeffs, arc, period, lam):
    """Arc length from ``x_0`` to λ [m] (eq. 15); on closed curves it counts whole laps."""
    laps = 0.0
    if period > 0.0:
        laps = math.floor((lam - x[0]) / period)
        lam = lam - laps * period
    i = segment(x, lam)
    t = lam - x[i]
    p = coeffs.shape[2]
    total = 0.0
    for g in range(_GL_NODES.shape[0]):
        tg = 0.5 * t * (_GL_NODES[g] + 1.0)
        s2 = 0.0
        for j in range(p):
            acc = 0.0
            for k in range(DEGREE, 0, -1):
                acc = acc * tg + k * coeffs[i, k, j]
            s2 += acc * acc
        total += _GL_WEIGHTS[g] * math.sqrt(s2)
    return laps * arc[arc.shape[0] - 1] + arc[i] + 0.5 * t * total


def evaluate(spline: Spline, lam: np.ndarray, order: int) -> np.ndarray:
    """σ^(order) at many parameters at once (vectorized numpy, for set-up and plotting)."""
    lam = np.asarray(lam, dtype=float)
    if spline.period > 0.0:
        lam = lam - spline.period * np.floor((lam - spline.x[0]) / spline.period)
    i = np.clip(np.searchsorted(spline.x, lam, side="right") - 1, 0, len(spline.x) - 2)
    t = (lam - spline.x[i])[..., None]
    acc = np.zeros((*lam.shape, spline.dim))
    for k in range(DEGREE, order - 1, -1):
        acc = acc * t + math.perm(k, order) * spline.coeffs[i, k, :]
    return acc
