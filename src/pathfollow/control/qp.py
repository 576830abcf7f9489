"""A small dense QP, solved inside the compiled step: the dual active-set method of Goldfarb
and Idnani (1983), the method of quadprog.

    minimize ½ xᵀHx + gᵀx   subject to   E x = f (me rows),   C x <= d (mc rows)

The method starts from the equality-constrained minimum, which for the step is eq. (33)'s
solution, and adds the most violated inequality one at a time (dropping one whose multiplier
would turn negative), so every iterate is optimal for the rows it holds: with no row violated
it returns the start unchanged, and with one or two active it needs one or two iterations. It
proves infeasibility when a violated row cannot be reached (no primal step, no row to drop).

Why not a field solver: daqp (also a dual active-set method) solves these problems in about
4 µs, but a call from Python costs 12 µs (setup and the call itself) and leaves the compiled
step; here a solve of the step's size (10-12 unknowns, 2-6 active rows) costs 1-4 µs and
allocates nothing. The tests check it against daqp on random problems.

Each iteration refactors the active set's Gram matrix N_Aᵀ H⁻¹ N_A (at most the number of
unknowns rows, so at most 12 × 12): simpler than the paper's QR updates, and at this size as
fast.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numba.experimental import structref

from ..compiled import Buffers, StructType, buffers

#: :func:`solve_qp`'s outcomes: INACCURATE when the answer fails the final check (rows so
#: nearly dependent that the active set's Gram matrix lost the solution's accuracy)
SOLVED, INFEASIBLE, ITERATION_LIMIT, INACCURATE = 0, 1, 2, 3
#: the final check's tolerance, per row, relative to (1 + |rhs|)
CHECK_TOLERANCE = 1e-6


@structref.register
class QPWorkType(StructType):
    pass


class QPWork(Buffers):
    """Buffers of :func:`solve_qp` for nv unknowns, me equalities and mc inequalities
    (:func:`qp_work`). A numba structref, not a record of arrays: a call passes it at the
    cost of one reference count, where a record of its 16 arrays costs 16 on each side of
    every call that hands it on (TIAGo's step with limits binding made about 770 atomic
    counts, a third of its time, before this record and those that hold it were structrefs;
    217 after: docs/architecture.md).

    Fields: chol (nv, nv), H's lower Cholesky factor; x (nv,), the solution; multipliers
    (me + mc,), each row's (0 when inactive); active (nv,) int, the active rows (equalities
    first); active_lam (nv + 1,), their multipliers; normals (nv, nv + 1), the active rows'
    normals nᵀ x >= b as columns; hinv_n (nv, nv + 1), H⁻¹ N; gram and gram_chol (nv + 1,
    nv + 1), Nᵀ H⁻¹ N and its factor; r (nv + 1,), the dual step direction; z (nv,), the
    primal one; hp (nv,), H⁻¹ n_p; first and last (mc,) int, the columns each inequality row
    can be non-zero in, [first, last) (every column by default; a caller whose rows are
    sparse by construction narrows them: fewer flops); previous (nv,) int and
    previous_count (1,) int, the inequalities active at the last solve, offered first next
    time (a warm start: a limit that binds tends to bind at the next step too)."""


_QP_FIELDS = ["chol", "x", "multipliers", "active", "active_lam", "normals", "hinv_n", "gram",
              "gram_chol", "r", "z", "hp", "first", "last", "previous",
              "previous_count"]  # fmt: skip
structref.define_proxy(QPWork, QPWorkType, _QP_FIELDS)


@nb.njit(cache=True, error_model="numpy")
def _new_qp_work(chol, x, multipliers, active, active_lam, normals, hinv_n, gram, gram_chol, r,
                 z, hp, first, last, previous, previous_count):  # fmt: skip
    return QPWork(chol, x, multipliers, active, active_lam, normals, hinv_n, gram, gram_chol, r,
                  z, hp, first, last, previous, previous_count)  # fmt: skip


def qp_work(nv: int, me_max: int, mc: int) -> QPWork:
    """:func:`solve_qp`'s buffers for nv unknowns, up to me_max equalities and mc
    inequalities."""
    k = nv + 1
    return buffers(_new_qp_work, _QP_FIELDS, np.zeros((nv, nv)), np.zeros(nv),
                   np.zeros(me_max + mc), np.zeros(nv, np.int64), np.zeros(k), np.zeros((nv, k)),
                   np.zeros((nv, k)), np.zeros((k, k)), np.zeros((k, k)), np.zeros(k),
                   np.zeros(nv), np.zeros(nv), np.zeros(mc, np.int64), np.full(mc, nv, np.int64),
                   np.zeros(nv, np.int64), np.zeros(1, np.int64))  # fmt: skip


@nb.njit(cache=True, error_model="numpy")
def _cholesky(A, k, L):
    """Lower Cholesky factor of A's leading k × k block into L; False if not positive
    definite."""
    for j in range(k):
        d = A[j, j]
        for m in range(j):
            d -= L[j, m] * L[j, m]
        if not d > 0.0:
            return False
        d = np.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, k):
            v = A[i, j]
            for m in range(j):
                v -= L[i, m] * L[j, m]
            L[i, j] = v / d
    return True


@nb.njit(cache=True, error_model="numpy")
def _chol_solve(L, k, b):
    """b ← (L Lᵀ)⁻¹ b for the leading k × k factor L."""
    for i in range(k):
        v = b[i]
        for m in range(i):
            v -= L[i, m] * b[m]
        b[i] = v / L[i, i]
    for i in range(k - 1, -1, -1):
        v = b[i]
        for m in range(i + 1, k):
            v -= L[m, i] * b[m]
        b[i] = v / L[i, i]


@nb.njit(cache=True, error_model="numpy")
def solve_qp(H, g, E, f, me, C, d, mc, tol, max_iter, work):
    """Minimize ½xᵀHx + gᵀx subject to the first ``me`` rows of E x = f and the first ``mc``
    rows of C x <= d (a row whose d is +inf is ignored). H must be positive definite; a row
    counts as violated beyond ``tol`` × (1 + |d_i|). Writes ``work.x`` and, for each
    inequality, its multiplier (>= 0) in ``work.multipliers[me:]``; returns (outcome,
    iterations), outcome one of SOLVED, INFEASIBLE, ITERATION_LIMIT, INACCURATE.

    One function, its steps written out: a helper taking the work record costs more, in
    reference counting its arrays, than an iteration's arithmetic."""
    nv = g.shape[0]
    L, x, lam = work.chol, work.x, work.multipliers
    active, alam, N, Y = work.active, work.active_lam, work.normals, work.hinv_n
    G, GL, r, z, hp = work.gram, work.gram_chol, work.r, work.z, work.hp
    first, last = work.first, work.last
    previous, previous_count = work.previous, work.previous_count
    for i in range(lam.shape[0]):
        lam[i] = 0.0
    if not _cholesky(H, nv, L):
        for j in range(nv):
            x[j] = np.nan
        return INFEASIBLE, 0
    for j in range(nv):  # the unconstrained minimum −H⁻¹g
        x[j] = -g[j]
    _chol_solve(L, nv, x)
    k, iters, entered = 0, 0, 0
    offered = 0  # of the previous solve's active rows
    worst = 0.0
    while True:
        # the row to enter: the equalities first, each once (none leaves); then the most
        # violated inequality, until none is
        if entered < me:
            p = entered
            entered += 1
            s = -f[p]
            for j in range(nv):
                s += E[p, j] * x[j]
            sign = -1.0 if s > 0.0 else 1.0  # E x − f > 0: enter as −E x >= −f
        else:
            p, worst, sign = -1, 0.0, 1.0
            while offered < previous_count[0] and p < 0:  # last time's active rows
                i = previous[offered]
                offered += 1
                if i >= mc or d[i] == np.inf:
                    continue
                acc = d[i]
                for j in range(first[i], last[i]):
                    acc -= C[i, j] * x[j]
                if acc / (1.0 + abs(d[i])) < -tol:
                    member = False
                    for a in range(k):
                        member = member or active[a] == me + i
                    if not member:
                        p = me + i
        if p < 0 and entered >= me:
            for i in range(mc):
                if d[i] == np.inf:
                    continue
                acc = d[i]
                for j in range(first[i], last[i]):
                    acc -= C[i, j] * x[j]
                s = acc / (1.0 + abs(d[i]))
                if s < -tol and s < worst:
                    member = False
                    for a in range(k):
                        member = member or active[a] == me + i
                    if not member:
                        p, worst = me + i, s
            if p < 0:
                _scatter(lam, active, alam, k, me)
                count = 0
                for a in range(k):
                    if active[a] >= me:
                        previous[count] = active[a] - me  # (an inequality's index)
                        count += 1
                previous_count[0] = count
                return _checked(E, f, me, C, d, mc, x, first, last), iters
        # Goldfarb-Idnani's step 2: make row p active, dropping active inequalities whose
        # multipliers reach zero on the way
        lam_p = 0.0
        while True:
            iters += 1
            if iters > max_iter:
                _scatter(lam, active, alam, k, me)
                return ITERATION_LIMIT, iters
            s = 0.0  # nᵀx − b of row p as it enters (< 0), and its normal into N[:, k]
            for j in range(nv):
                nj = sign * E[p, j] if p < me else -C[p - me, j]
                hp[j] = nj
                N[j, k] = nj
                s += nj * x[j]
            s -= sign * f[p] if p < me else -d[p - me]
            _chol_solve(L, nv, hp)  # H⁻¹ n_p
            for a in range(k):  # r = (NᵀH⁻¹N)⁻¹ Nᵀ H⁻¹ n_p over the active rows
                acc = 0.0
                for j in range(nv):
                    acc += N[j, a] * hp[j]
                r[a] = acc
            if k > 0:
                if not _cholesky(G, k, GL):
                    _scatter(lam, active, alam, k, me)
                    return INFEASIBLE, iters
                _chol_solve(GL, k, r)
            zn, hn = 0.0, 0.0  # z = H⁻¹n_p − H⁻¹N r, the primal direction
            for j in range(nv):
                acc = hp[j]
                for a in range(k):
                    acc -= Y[j, a] * r[a]
                z[j] = acc
                zn += acc * N[j, k]
                hn += hp[j] * N[j, k]
            t1, drop = np.inf, -1  # the dual step: an active inequality's multiplier hits 0
            for a in range(k):
                if active[a] >= me and r[a] > 0.0:
                    ratio = alam[a] / r[a]
                    if ratio < t1:
                        t1, drop = ratio, a
            independent = k < nv and zn > 1e-12 * hn  # (nv active rows span every direction)
            if p < me and not independent:  # an equality that depends on the ones before
                if abs(s) <= tol * (1.0 + abs(f[p])):
                    break  # consistent: nothing to add
                _scatter(lam, active, alam, k, me)
                return INFEASIBLE, iters
            t2 = -s / zn if independent else np.inf
            t = min(t1, t2)
            if t == np.inf:  # n_p depends on the active rows and none can leave
                _scatter(lam, active, alam, k, me)
                return INFEASIBLE, iters
            if t2 < np.inf:
                for j in range(nv):
                    x[j] += t * z[j]
            for a in range(k):
                alam[a] -= t * r[a]
            lam_p += t
            if t == t2:  # row p is active now
                active[k] = p
                alam[k] = lam_p
                for j in range(nv):
                    Y[j, k] = hp[j]
                for a in range(k + 1):
                    acc = 0.0
                    for j in range(nv):
                        acc += N[j, a] * hp[j]
                    G[a, k] = acc
                    G[k, a] = acc
                k += 1
                break
            for a in range(drop, k - 1):  # drop the row whose multiplier reached 0; again
                active[a] = active[a + 1]
                alam[a] = alam[a + 1]
                for j in range(nv):
                    N[j, a] = N[j, a + 1]
                    Y[j, a] = Y[j, a + 1]
            k -= 1
            for a in range(k):
                for b in range(a, k):
                    acc = 0.0
                    for j in range(nv):
                        acc += N[j, a] * Y[j, b]
                    G[a, b] = acc
                    G[b, a] = acc


@nb.njit(cache=True, error_model="numpy")
def _checked(E, f, me, C, d, mc, x, first, last):
    """SOLVED if x meets every row to :data:`CHECK_TOLERANCE`, else INACCURATE."""
    nv = x.shape[0]
    for i in range(me):
        acc = -f[i]
        for j in range(nv):
            acc += E[i, j] * x[j]
        if abs(acc) > CHECK_TOLERANCE * (1.0 + abs(f[i])):
            return INACCURATE
    for i in range(mc):
        if d[i] == np.inf:
            continue
        acc = -d[i]
        for j in range(first[i], last[i]):
            acc += C[i, j] * x[j]
        if acc > CHECK_TOLERANCE * (1.0 + abs(d[i])):
            return INACCURATE
    return SOLVED


@nb.njit(cache=True, error_model="numpy")
def _scatter(lam, active, alam, k, me):
    """The active inequalities' multipliers ``alam`` into ``lam`` (the rest 0)."""
    for i in range(me, lam.shape[0]):
        lam[i] = 0.0
    for a in range(k):
        if active[a] >= me:
            lam[active[a]] = alam[a]
