"""Moving frames along the path: the generalized Frenet-Serret frame (eq. 16) and a
rotation-minimizing frame, both with their first two λ-derivatives.

Both frames are built the same way: Gram-Schmidt on p − 1 *generator* vectors, then the last
vector completed by orientation (the generalized cross product, so that det[e_1 … e_p] = +1).
Every operation runs on truncated Taylor jets (value, first and second derivative), which gives
e, e' and e'' exactly.

* ``"frenet"``: generators σ', σ'', …, σ^(p−1). Completing e_p by orientation instead of
  Gram-Schmidt on σ^(p) keeps e_3 from flipping where the torsion changes sign, and e_2 from
  flipping at 2-D inflections (there e_2 is simply e_1 turned by +90°). It needs σ', …, σ^(p−1)
  independent: the part of Assumption 3.1 that the frame uses (for p = 2, only σ' ≠ 0).
* ``"rotation-minimizing"``: generators σ' and p − 2 smooth normal fields, parallel-transported
  along the curve by the double-reflection method on a fine grid and interpolated by a quintic.
  It needs only σ' ≠ 0, so straight strokes and inflections are fine. On closed paths the
  holonomy (the transported frame does not close up after one lap) is spread as a constant twist
  rate along the arc, so the frame is periodic.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy.spatial.transform import Rotation

from .spline import Spline, derivatives, evaluate, fit_quintic

FRAMES = ("frenet", "rotation-minimizing")
FRENET, ROTATION_MINIMIZING = 0, 1
_RMF_SAMPLES_PER_SEGMENT = 8


# ------------------------------------------------------------------ jet arithmetic


@nb.njit(cache=True, error_model="numpy")
def _det(a):
    n = a.shape[0]
    if n == 1:
        return a[0, 0]
    if n == 2:
        return a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    if n == 3:
        return (
            a[0, 0] * (a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1])
            - a[0, 1] * (a[1, 0] * a[2, 2] - a[1, 2] * a[2, 0])
            + a[0, 2] * (a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0])
        )
    m = a.copy()
    det = 1.0
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(m[r, c]) > abs(m[piv, c]):
                piv = r
        if m[piv, c] == 0.0:
            return 0.0
        if piv != c:
            for k in range(n):
                m[c, k], m[piv, k] = m[piv, k], m[c, k]
            det = -det
        det *= m[c, c]
        for r in range(c + 1, n):
            f = m[r, c] / m[c, c]
            for k in range(c, n):
                m[r, k] -= f * m[c, k]
    return det


@nb.njit(cache=True, error_model="numpy")
def _gcross(rows, out):
    """Generalized cross product of p − 1 rows in R^p: out·x = det[rows; x] for every x."""
    m, p = rows.shape
    if p == 2:
        out[0] = -rows[0, 1]
        out[1] = rows[0, 0]
        return
    if p == 3:
        out[0] = rows[0, 1] * rows[1, 2] - rows[0, 2] * rows[1, 1]
        out[1] = rows[0, 2] * rows[1, 0] - rows[0, 0] * rows[1, 2]
        out[2] = rows[0, 0] * rows[1, 1] - rows[0, 1] * rows[1, 0]
        return
    minor = np.empty((m, m))
    for k in range(p):
        for r in range(m):
            c2 = 0
            for c in range(p):
                if c != k:
                    minor[r, c2] = rows[r, c]
                    c2 += 1
        sign = 1.0 if (p - 1 + k) % 2 == 0 else -1.0
        out[k] = sign * _det(minor)


@nb.njit(cache=True, error_model="numpy")
def _complete_jet(E):
    """E[p−1] := generalized cross product of E[0..p−2], with its first two derivatives
    (multilinearity: (X)' = Σ X(…a_i'…), (X)'' = Σ X(…a_i''…) + 2 Σ_{i<j} X(…a_i'…a_j'…))."""
    p = E.shape[2]
    m = p - 1
    rows = np.empty((m, p))
    tmp = np.empty(p)
    # (element loops, not slice assignments: those compile a shape check with its message)
    _rows_of(E, -1, -1, rows, 0)
    _gcross(rows, tmp)
    for k in range(p):
        E[p - 1, 0, k] = tmp[k]
        E[p - 1, 1, k] = 0.0
        E[p - 1, 2, k] = 0.0
    for i in range(m):
        _rows_of(E, i, -1, rows, 1)
        _gcross(rows, tmp)
        for k in range(p):
            E[p - 1, 1, k] += tmp[k]
        _rows_of(E, i, -1, rows, 2)
        _gcross(rows, tmp)
        for k in range(p):
            E[p - 1, 2, k] += tmp[k]
        for j in range(i + 1, m):
            _rows_of(E, i, j, rows, 1)
            _gcross(rows, tmp)
            for k in range(p):
                E[p - 1, 2, k] += 2.0 * tmp[k]


@nb.njit(cache=True, error_model="numpy")
def _rows_of(E, i, j, rows, order):
    """rows[r] = E[r, order] for r in (i, j), E[r, 0] for the others."""
    for r in range(rows.shape[0]):
        d = order if (r == i or r == j) else 0
        for k in range(rows.shape[1]):
            rows[r, k] = E[r, d, k]


@nb.njit(cache=True, error_model="numpy")
def frame_jets(G, E):
    """Gram-Schmidt on generator jets ``G`` (p−1, 3, p), completion by orientation.

    Writes ``E`` (p, 3, p): ``E[j, d]`` is the d-th λ-derivative of e_{j+1}. Returns the
    smallest ratio ‖ē_j‖ / ‖g_j‖ (1 for orthogonal generators, 0 when they are dependent).
    """
    m = G.shape[0]
    p = G.shape[2]
    w = np.empty((3, p))
    worst = 1.0
    for j in range(m):
        for d in range(3):
            for k in range(p):
                w[d, k] = G[j, d, k]
        for i in range(j):
            c0 = 0.0
            c1 = 0.0
            c2 = 0.0
            for k in range(p):
                c0 += G[j, 0, k] * E[i, 0, k]
                c1 += G[j, 1, k] * E[i, 0, k] + G[j, 0, k] * E[i, 1, k]
                c2 += G[j, 2, k] * E[i, 0, k] + 2.0 * G[j, 1, k] * E[i, 1, k]
                c2 += G[j, 0, k] * E[i, 2, k]
            for k in range(p):
                w[0, k] -= c0 * E[i, 0, k]
                w[1, k] -= c1 * E[i, 0, k] + c0 * E[i, 1, k]
                w[2, k] -= c2 * E[i, 0, k] + 2.0 * c1 * E[i, 1, k] + c0 * E[i, 2, k]
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        g2 = 0.0
        for k in range(p):
            s0 += w[0, k] * w[0, k]
            s1 += 2.0 * w[0, k] * w[1, k]
            s2 += 2.0 * (w[1, k] * w[1, k] + w[0, k] * w[2, k])
            g2 += G[j, 0, k] * G[j, 0, k]
        if g2 > 0.0:
            worst = min(worst, np.sqrt(s0 / g2))
        else:
            worst = 0.0
        if s0 == 0.0:
            s0 = 1e-300
        r0 = s0**-0.5
        r1 = -0.5 * s0**-1.5 * s1
        r2 = 0.75 * s0**-2.5 * s1 * s1 - 0.5 * s0**-1.5 * s2
        for k in range(p):
            E[j, 0, k] = r0 * w[0, k]
            E[j, 1, k] = r1 * w[0, k] + r0 * w[1, k]
            E[j, 2, k] = r2 * w[0, k] + 2.0 * r1 * w[1, k] + r0 * w[2, k]
    _complete_jet(E)
    return worst


@nb.njit(cache=True, error_model="numpy")
def generator_jets(x, coeffs, period, mode, nx, ncoeffs, lam, sig, nsig, G):
    """Fill ``sig`` (6, p) with σ … σ^(5) at λ and ``G`` with the generator jets of the frame.

    ``nx``, ``ncoeffs``: the spline of the transported normals (rotation-minimizing only),
    stacked p − 2 normals of length p; ``nsig`` (3, (p−2)p) is scratch for it.
    """
    p = coeffs.shape[2]
    m = p - 1
    order = p + 1 if mode == FRENET else 3
    derivatives(x, coeffs, period, lam, order, sig)
    if mode == FRENET:
        for j in range(m):
            for d in range(3):
                for k in range(p):
                    G[j, d, k] = sig[j + 1 + d, k]
    else:
        for d in range(3):
            for k in range(p):
                G[0, d, k] = sig[1 + d, k]
        if m > 1:
            derivatives(nx, ncoeffs, period, lam, 2, nsig)
            for j in range(1, m):
                for d in range(3):
                    for k in range(p):
                        G[j, d, k] = nsig[d, (j - 1) * p + k]


# ------------------------------------------------------ rotation-minimizing normals


def transported_normals(spline: Spline) -> Spline | None:
    """Spline of p − 2 normals parallel-transported along ``spline`` (None when p = 2).

    Double reflection (Wang, Jüttler, Zheng, Liu 2008) on a grid of
    ``_RMF_SAMPLES_PER_SEGMENT`` points per segment, then a quintic through the normals.
    """
    p = spline.dim
    if p == 2:
        return None
    x = spline.x
    sub = np.linspace(0.0, 1.0, _RMF_SAMPLES_PER_SEGMENT + 1)[:-1]
    lam = (x[:-1, None] + np.diff(x)[:, None] * sub[None, :]).ravel()
    lam = np.concatenate((lam, [x[-1]]))
    pts = evaluate(spline, lam, 0)
    tan = evaluate(spline, lam, 1)
    tan /= np.linalg.norm(tan, axis=1, keepdims=True)
    normals = _double_reflection(pts, tan, _initial_normals(tan[0], p - 2))
    closed = spline.period > 0.0
    if closed:
        normals = _spread_holonomy(normals, tan, lam)
    values = normals.reshape(len(lam), -1)
    return fit_quintic(values, closed, params=lam)


def _initial_normals(t0: np.ndarray, count: int) -> np.ndarray:
    basis = [t0]
    for axis in np.argsort(np.abs(t0)):
        v = np.eye(len(t0))[axis]
        for b in basis:
            v = v - (v @ b) * b
        if np.linalg.norm(v) > 1e-6:
            basis.append(v / np.linalg.norm(v))
        if len(basis) == count + 1:
            break
    return np.array(basis[1:])


@nb.njit(cache=True, error_model="numpy")
def _double_reflection(pts, tan, r0):
    n, p = pts.shape
    m = r0.shape[0]
    out = np.empty((n, m, p))
    out[0] = r0
    for i in range(n - 1):
        v1 = pts[i + 1] - pts[i]
        c1 = v1 @ v1
        tl = tan[i] - (2.0 / c1) * (v1 @ tan[i]) * v1
        v2 = tan[i + 1] - tl
        c2 = v2 @ v2
        for j in range(m):
            rl = out[i, j] - (2.0 / c1) * (v1 @ out[i, j]) * v1
            if c2 > 1e-300:
                out[i + 1, j] = rl - (2.0 / c2) * (v2 @ rl) * v2
            else:
                out[i + 1, j] = rl
            # remove round-off drift: orthogonal to the tangent and to earlier normals
            r = out[i + 1, j] - (out[i + 1, j] @ tan[i + 1]) * tan[i + 1]
            for k in range(j):
                r = r - (r @ out[i + 1, k]) * out[i + 1, k]
            out[i + 1, j] = r / np.sqrt(r @ r)
    return out


def _spread_holonomy(normals: np.ndarray, tan: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Rotate the transported normals by a twist growing linearly in λ so the frame closes."""
    n, m, p = normals.shape
    basis = np.empty((n, p, m + 1))  # normal-space bases, completed by orientation
    for i in range(n):
        rows = np.vstack((tan[i], normals[i]))
        last = np.array([np.linalg.det(np.vstack((rows, np.eye(p)[k]))) for k in range(p)])
        basis[i] = np.column_stack((normals[i].T, last / np.linalg.norm(last)))
    mismatch = basis[0].T @ basis[-1]  # basis[-1] = basis[0] @ mismatch
    frac = (lam - lam[0]) / (lam[-1] - lam[0])
    if m + 1 == 2:
        angle = np.arctan2(mismatch[1, 0], mismatch[0, 0])
        c, s = np.cos(-angle * frac), np.sin(-angle * frac)
        rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    else:
        rotvec = Rotation.from_matrix(mismatch.T).as_rotvec()
        rot = Rotation.from_rotvec(frac[:, None] * rotvec[None, :]).as_matrix()
    fixed = np.einsum("npk,nkl->npl", basis, rot)
    fixed[-1] = basis[0]
    return np.ascontiguousarray(np.transpose(fixed[:, :, :m], (0, 2, 1)))
