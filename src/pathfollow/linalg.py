"""Small dense linear algebra inside the compiled step, without allocation.

numpy's ``linalg`` inside numba copies its operands and calls LAPACK: for the 2-12 unknowns
of a step that costs more than the arithmetic, and compiling it costs seconds.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, error_model="numpy")
def cholesky_solve(upper, rhs, chol):
    """rhs ← M⁻¹ rhs in place, M symmetric positive definite given by its upper triangle
    ``upper`` (N, N); ``chol`` (N, N) receives the lower Cholesky factor. A matrix that is not
    positive definite (a state gone non-finite) leaves NaN, which the step reports."""
    n = upper.shape[0]
    for j in range(n):
        d = upper[j, j]
        for k in range(j):
            d -= chol[j, k] * chol[j, k]
        d = np.sqrt(d) if d > 0.0 else np.nan
        chol[j, j] = d
        for i in range(j + 1, n):
            v = upper[j, i]
            for k in range(j):
                v -= chol[i, k] * chol[j, k]
            chol[i, j] = v / d
    # every column at once, row by row: independent chains, where column by column each row
    # waited on the one before (a sixth of TIAGo's step on its path, 12 % after; perf).
    # Each column's arithmetic is the same, in the same order. (Multiplied by the pivots'
    # reciprocals it was faster still, but the last bit of the answer changed, and with it
    # where the UR5 waits at the edge of its reach, tests/test_zoo.py: swinging at 2.9 rad/s)
    m = rhs.shape[1]
    for i in range(n):  # L z = b
        for k in range(i):
            lik = chol[i, k]
            for c in range(m):
                rhs[i, c] -= lik * rhs[k, c]
        for c in range(m):
            rhs[i, c] /= chol[i, i]
    for i in range(n - 1, -1, -1):  # Lᵀ x = z
        for k in range(i + 1, n):
            lki = chol[k, i]
            for c in range(m):
                rhs[i, c] -= lki * rhs[k, c]
        for c in range(m):
            rhs[i, c] /= chol[i, i]


@nb.njit(cache=True, error_model="numpy")
def subtract_symmetric_product(upper, x, out):
    """out ← out − M x, M symmetric given by its upper triangle ``upper`` (N, N)."""
    n = upper.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += (upper[i, j] if i <= j else upper[j, i]) * x[j]
        out[i] -= acc


@nb.njit("float64(float64[:], float64[:], float64, float64[:], float64[:])", cache=True,
         error_model="numpy")  # fmt: skip
def along(x, direction, step, ahead, behind):
    """``ahead``, ``behind`` ← x ± h·direction with h = ``step`` / max|direction|, so that the
    largest entry moves by ``step``; returns h (0, writing nothing, for a zero direction)."""
    top = 0.0
    for i in range(direction.shape[0]):
        top = max(top, abs(direction[i]))
    if not top > 0.0:
        return 0.0
    h = step / top
    for i in range(x.shape[0]):
        ahead[i] = x[i] + h * direction[i]
        behind[i] = x[i] - h * direction[i]
    return h


@nb.njit("void(float64[:], float64[:], float64[:], float64, float64[:])", cache=True,
         error_model="numpy")  # fmt: skip
def second_difference(ahead, at, behind, h, out):
    """``out`` ← (f(x + h d) − 2 f(x) + f(x − h d)) / h², from the three values: dᵀ∇²f d."""
    for i in range(out.shape[0]):
        out[i] = (ahead[i] - 2.0 * at[i] + behind[i]) / (h * h)
