"""Redundancy resolution (paper eqs. 30-33).

Among all u with β u + α = v, take the one nearest r(x) in the W-norm:

    u = β†(v − α) + (I − β†β) r = r + β†(v − α − β r),   β† = W⁻¹βᵀ(βW⁻¹βᵀ)⁻¹      (eq. 33)

r(x) biases each arm input toward the middle of its (possibly artificial) joint interval
(eq. 31) and is zero for the base inputs (eq. 32). A steering rate γ_s is biased the same way
toward the middle of the steering range, as the paper suggests for steering limits:
r = −(γ_s,max / ψ_max) ψ. Near rank loss of β the inverse is damped:
βW⁻¹βᵀ + μ²I with μ² = max(0, ε² − λ_min(βW⁻¹βᵀ)), exact whenever λ_min >= ε².

With ``controller.carry_rate`` > 0 the base's entries of r(x) carry the arm instead of eq.
(32)'s zero (:func:`carry`): with r_b = 0 the base moves only as far as eq. (31)'s pull on the
arm drags it, and on a long path the arm stretched to the edge of its reach while its base
fell behind (docs/robots.md says what the carry gains and where it fails).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np
from numba.experimental import structref

from ..compiled import Buffers, StructType, buffers
from ..linalg import cholesky_solve
from .qp import _cholesky


class Limits(NamedTuple):
    """The intervals of eq. (31): preferred joint intervals [rad], input bounds, the optional
    joint-rate damping k_d, the steering range ψ_max [rad] with its rate scale [rad/s], and
    the base's carry (:func:`carry`)."""

    q_min: np.ndarray
    q_max: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    posture_damping: np.ndarray
    steering_limit: float
    steering_rate_limit: float
    #: h*, the tool's place in the base frame at the preferred posture, (x, y) [m], which
    #: :func:`carry` keeps it near; its rate c [1/s] (0: eq. 32's zero) and k_v [1/s]
    carry_target: np.ndarray
    carry_rate: float
    carry_speed_rate: float


@nb.njit(cache=True, error_model="numpy")
def preferred_input(q, dq, psi, limits, r):
    """r(x) of eqs. (31)-(32) for :class:`Limits`, plus an optional joint-rate term −k_d q̇;
    the steering entries biased toward ψ = 0: r = −(γ_s,max / ψ_max) ψ."""
    n = q.shape[0]
    lo, hi = limits.q_min, limits.q_max
    for i in range(n):
        slope = (limits.u_max[i] - limits.u_min[i]) / (hi[i] - lo[i])
        r[i] = -slope * (q[i] - lo[i]) + limits.u_max[i] - limits.posture_damping[i] * dq[i]
    ds = psi.shape[0]
    for i in range(n, r.shape[0] - ds):
        r[i] = 0.0
    for i in range(ds):
        r[r.shape[0] - ds + i] = -(limits.steering_rate_limit / limits.steering_limit) * psi[i]


@nb.njit(cache=True, error_model="numpy")
def carry(limits, base, gamma_b, psi, wheelbase, rho, y, ydot, n, r):
    """The base's entries of r(x) (``r[n:]``, replacing eq. (32)'s zero and, on a car-like
    base, the steering's pull toward ψ = 0) that keep the tool near h*, its place in the base
    frame at the preferred posture (``limits.carry_target``): the base's speeds are pulled
    toward those under which the point h*, fixed on the base, moves as the tool does plus
    c (h − h*), with h the tool's position relative to the base and ḣ the tool's velocity,
    both in the base frame (x forward), c = ``limits.carry_rate`` [1/s]:

    * forward speed v* = ḣ_x + c e_x + ω h*_y (e = h − h*, ω the base's yaw rate), within
      ±(:data:`CARRY_SPEED_SHARE` ‖ẏ‖ + :data:`CARRY_SPEED_FLOOR`); an omni base's lateral
      speed v_y* = ḣ_y + c e_y − ω h*_x;
    * a base that cannot move sideways turns h* toward the tool instead:
      ω* = (ḣ_y + c e_y) h*_x / (h*_x² + ℓ²), ℓ = :data:`CARRY_LEVER` (→ (ḣ_y + c e_y) / h*_x
      for a long lever, damped for a short one): diff-drive's yaw rate directly; a car-like
      base's steering toward ψ* = atan(ω* L v / (v² + v₀²)) (ω = v tan ψ / L with the speed
      regularized at v₀ = :data:`CARRY_CRAWL` so that ψ* is 0 at rest, within ±ψ_max), at
      the steering pull's own rate γ_s,max / ψ_max.

    Each velocity input follows its target at the rate k_v = ``limits.carry_speed_rate``:
    r_b = k_v (γ* − γ_b) − ρ γ_b, the input of eq. (8) (γ̇_b = ρ γ_b + u_b) under which γ_b
    approaches γ* at that rate. Writes nothing when c is 0 or the base is fixed; the step
    (:mod:`~pathfollow.control.step`) does not call it while the speed governor holds the
    output back (a limit bound it: the arm has no room left for the base's motion). Lengths
    in m, speeds in m/s and rad/s; ``base`` (x, y, θ), ``y``/``ydot`` the output and its
    rate."""
    db = gamma_b.shape[0]
    c, kv = limits.carry_rate, limits.carry_speed_rate
    if c <= 0.0 or db == 0:
        return
    cs, sn = np.cos(base[2]), np.sin(base[2])
    dx, dy = y[0] - base[0], y[1] - base[1]
    hx, hy = limits.carry_target[0], limits.carry_target[1]
    ex = cs * dx + sn * dy - hx  # e = h − h*, in the base frame
    ey = -sn * dx + cs * dy - hy
    vx = cs * ydot[0] + sn * ydot[1]  # ḣ, which the base's motion must match
    vy = -sn * ydot[0] + cs * ydot[1]
    if db == 1:  # car-like: forward speed; yaw rate v tan ψ / L
        omega = gamma_b[0] * np.tan(psi[0]) / wheelbase
    elif db == 2:  # diff-drive: forward speed, yaw rate
        omega = gamma_b[1]
    else:  # omni: v_x, v_y, yaw rate
        omega = gamma_b[2]
    # (the forward target capped: CARRY_SPEED_SHARE says why)
    cap = CARRY_SPEED_SHARE * np.sqrt(ydot[0] * ydot[0] + ydot[1] * ydot[1]) + CARRY_SPEED_FLOOR
    v_star = min(max(vx + c * ex + omega * hy, -cap), cap)
    r[n] = kv * (v_star - gamma_b[0]) - rho * gamma_b[0]
    if db == 3:
        r[n + 1] = kv * (vy + c * ey - omega * hx - gamma_b[1]) - rho * gamma_b[1]
        return
    # turning at ω moves h* sideways at ω h*_x: the yaw rate that best gives the lateral
    # target, damped where that lever is short (a least squares regularized at CARRY_LEVER)
    omega_star = (vy + c * ey) * hx / (hx * hx + CARRY_LEVER * CARRY_LEVER)
    if db == 2:
        r[n + 1] = kv * (omega_star - omega) - rho * omega
    elif psi.shape[0] == 1:
        v = gamma_b[0]
        psi_star = np.arctan(omega_star * wheelbase * v / (v * v + CARRY_CRAWL * CARRY_CRAWL))
        psi_star = min(max(psi_star, -limits.steering_limit), limits.steering_limit)
        r[n + 1] = (limits.steering_rate_limit / limits.steering_limit) * (psi_star - psi[0])


#: the carry's rate c [1/s] on a car-like base when the scenario gives none
#: (``controller.carry_rate``; the other bases keep eq. (32)'s zero). Of the robot zoo's 28
#: car-like cells (docs/robots.md) 13 followed with eq. (32)'s zero, the base dragged through
#: the null space of β while the arm stretched to its reach; with the carry (capped, yielding
#: while a limit holds the output back, control/step.py) 17 follow and none leaves its path.
#: On a diff-drive or omni base every zoo cell follows either way, and on MuJoCo PR2's
#: diff-drive chassis tipped over with it (docs/controller.md has the measurements)
CARRY_RATE = 0.5
#: k_v = CARRY_SPEED_RATIO · c: the base's speeds follow their targets at twice the carry's
#: rate, which damps e's second-order response at ζ = √(k_v / 4c) ≈ 0.71
CARRY_SPEED_RATIO = 2.0
#: ℓ [m]: the lever h*_x below which the carry's yaw target is damped, ω* = b h*_x / (h*_x² +
#: ℓ²) for a lateral target b (b / h*_x for a long lever): with b / h*_x, Bravo 7's tool
#: 0.07 m ahead of its diff-drive base's axle asked for its yaw bound, and on MuJoCo's chassis
#: a joint passed its velocity limit by 379 %
CARRY_LEVER = 0.2
#: v₀ [m/s] that regularizes the car-like steering's target at low speed
CARRY_CRAWL = 0.01
#: the carry's forward speed target is at most CARRY_SPEED_SHARE ‖ẏ‖ + CARRY_SPEED_FLOOR [m/s]
#: (ẏ the tool's velocity): a car-like base at its steering lock turns only as fast as it
#: drives, and the carry asked SO-101's to shuttle at 0.5 m/s under a tool at 0.1 m/s until
#: the arm, cancelling the base's motion at the tool, could not, and the path gave way by
#: 2.8 mm (the zoo's car-like S-curve). At a share of 1 or 2 the same 18 car-like cells
#: followed (before the carry yielded to a limit, control/step.py)
CARRY_SPEED_SHARE = 2.0
CARRY_SPEED_FLOOR = 0.05


def default_carry_rate(base) -> float:
    """c [1/s] for a scenario that gives no ``controller.carry_rate``: :data:`CARRY_RATE` on a
    car-like base (``base.kind``), 0 (eq. 32) on the others."""
    return CARRY_RATE if base.kind == "car-like" else 0.0


@structref.register
class RedundancyWorkType(StructType):
    pass


class RedundancyWork(Buffers):
    """Scratch space of :func:`resolve`, allocated once per controller (a structref).

    Fields: bw (p, ni), βW⁻¹; gram (p, p), βW⁻¹βᵀ, then its Cholesky factor's workspace;
    chol (p, p); rhs (p, 1); eig (p, p), Jacobi's working copy; w_inv (ni, ni), W⁻¹ with the
    steering barrier of :func:`steering_weights`; base_gram (3, 3), the Gram matrix of β's
    base and steering columns."""


_REDUNDANCY_FIELDS = ["bw", "gram", "chol", "rhs", "eig", "w_inv", "base_gram"]
structref.define_proxy(RedundancyWork, RedundancyWorkType, _REDUNDANCY_FIELDS)


@nb.njit(cache=True, error_model="numpy")
def _new_redundancy(*fields):
    return RedundancyWork(*fields)


def redundancy_work(p: int, ni: int) -> RedundancyWork:
    return buffers(_new_redundancy, _REDUNDANCY_FIELDS, np.zeros((p, ni)), np.zeros((p, p)),
                   np.zeros((p, p)), np.zeros((p, 1)), np.zeros((p, p)), np.zeros((ni, ni)),
                   np.zeros((3, 3)))  # fmt: skip


#: the closed form's λ_min of a 3 × 3 matrix is used when at least this share of the spread
#: of its eigenvalues (their standard deviation): below, Jacobi's rotations instead
CUBIC_TRUSTED = 1e-4


@nb.njit(cache=True, error_model="numpy")
def smallest_eigenvalue(S, k, scratch):
    """λ_min of the leading k × k block of a symmetric matrix: closed form for k <= 3 (for
    k = 3 unless λ_min is below :data:`CUBIC_TRUSTED` of the spread), cyclic Jacobi
    rotations otherwise (``scratch`` (≥k, ≥k) is overwritten)."""
    if k == 1:
        return S[0, 0]
    if k == 2:
        mean = 0.5 * (S[0, 0] + S[1, 1])
        half = 0.5 * (S[0, 0] - S[1, 1])
        return mean - np.sqrt(half * half + S[0, 1] * S[0, 1])
    if k == 3:
        # trigonometric solution of the characteristic cubic (Smith 1961)
        off = S[0, 1] ** 2 + S[0, 2] ** 2 + S[1, 2] ** 2
        mean = (S[0, 0] + S[1, 1] + S[2, 2]) / 3.0
        d0, d1, d2 = S[0, 0] - mean, S[1, 1] - mean, S[2, 2] - mean
        spread = np.sqrt((d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * off) / 6.0)
        if spread < 1e-300:
            return mean
        b00, b11, b22 = d0 / spread, d1 / spread, d2 / spread
        b01, b02, b12 = S[0, 1] / spread, S[0, 2] / spread, S[1, 2] / spread
        det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
        det += b02 * (b01 * b12 - b11 * b02)
        half_det = min(max(0.5 * det, -1.0), 1.0)
        phi = np.arccos(half_det) / 3.0
        low = mean + 2.0 * spread * np.cos(phi + 2.0 * np.pi / 3.0)
        if low >= CUBIC_TRUSTED * spread:
            return low
        # near rank loss the cubic's roots are known only to about √ε times the spread (the
        # arccos of a cosine near ±1): 1.0 for a β whose λ_min was 0 and whose spread was 3e8;
        # Jacobi's rotations find it to about ε times the largest
    return _jacobi_smallest(S, k, scratch)


@nb.njit(cache=True, error_model="numpy")
def _jacobi_smallest(S, k, A):
    """λ_min by cyclic Jacobi rotations (Golub & Van Loan, Alg. 8.5.3) on a copy in A."""
    for i in range(k):
        for j in range(k):
            A[i, j] = S[i, j]
    for _ in range(50):
        off = 0.0
        scale = 0.0
        for i in range(k):
            scale += A[i, i] * A[i, i]
            for j in range(i + 1, k):
                off += A[i, j] * A[i, j]
        if off <= 1e-30 * scale or off == 0.0:
            break
        for i in range(k - 1):
            for j in range(i + 1, k):
                if A[i, j] == 0.0:
                    continue
                tau = (A[j, j] - A[i, i]) / (2.0 * A[i, j])
                t = (1.0 if tau >= 0.0 else -1.0) / (abs(tau) + np.sqrt(1.0 + tau * tau))
                c = 1.0 / np.sqrt(1.0 + t * t)
                s = t * c
                for r in range(k):  # A ← A G (columns i, j)
                    ai, aj = A[r, i], A[r, j]
                    A[r, i] = c * ai - s * aj
                    A[r, j] = s * ai + c * aj
                for r in range(k):  # A ← Gᵀ A (rows i, j)
                    ai, aj = A[i, r], A[j, r]
                    A[i, r] = c * ai - s * aj
                    A[j, r] = s * ai + c * aj
    low = A[0, 0]
    for i in range(1, k):
        low = min(low, A[i, i])
    return low


@nb.njit(cache=True, error_model="numpy", inline="always")
def _copy_square(source, out):
    """``source`` (ni, ni) into ``out`` (the two may be one array); returns ni."""
    ni = source.shape[0]
    for i in range(ni):
        for j in range(ni):
            out[i, j] = source[i, j]
    return ni


@nb.njit(cache=True, error_model="numpy")
def steering_weights(w_inv, psi, psi_max, out):
    """W⁻¹ into ``out`` with each steering rate's weight raised as its angle nears ±ψ_max: its
    weight is divided by 1 − (ψ/ψ_max)² (floored at 1e-3), so steering further costs more.

    The paper's bias (eq. 31 applied to ψ) alone does not keep ψ inside its limits once the
    output needs steering; this barrier does (a test checks it on a car-like base).
    """
    ni = _copy_square(w_inv, out)
    ds = psi.shape[0]
    for i in range(ds):
        frac = psi[i] / psi_max
        f = max(1.0 - frac * frac, 1e-3)
        k = ni - ds + i
        s = np.sqrt(f)
        for j in range(ni):
            out[k, j] *= s
            out[j, k] *= s
    return out


@nb.njit(cache=True, error_model="numpy")
def inertia_weights(w_inv, mass, scale, out):
    """W⁻¹ into ``out`` with its arm block M(q) · ``scale`` (``mass`` M (n, n) at the state, its
    upper triangle read, as ``crba`` fills it; the base's and steering's entries as ``w_inv``
    has them; ``out`` may be ``w_inv``).

    With W's arm block M⁻¹ / ``scale``, eq. (30)'s cost ‖u − r‖²_W is (q̈ − q̈_r)ᵀ M (q̈ − q̈_r)
    / ``scale`` for torque inputs (q̈ = M⁻¹(u − h), q̈_r the acceleration r would give): the
    joint accelerations nearest eq. (31)'s in the kinetic-energy metric (Gauss's principle of
    least constraint), so that the motion the path leaves free is the dynamically consistent
    null space's (Khatib's operational space formulation), where the posture's damping −k_d q̇
    takes kinetic energy out and nothing else puts it in. With W = I instead, the cheapest
    input is a light wrist's torque, its null-space motion is not that one, and arms held at
    a barrier kept it going: TIAGo's wrists swung at 1.6-1.8 rad/s and its base at 0.13 m/s
    while its tool waited on its path at the edge of its reach (docs/controller.md)."""
    _copy_square(w_inv, out)
    n = mass.shape[0]
    for i in range(n):
        for j in range(i, n):  # (M's upper triangle: crba fills no more)
            out[i, j] = out[j, i] = mass[i, j] * scale
    return out


@nb.njit(cache=True, error_model="numpy")
def base_sigma_min(beta, n, gram):
    """Smallest singular value of β's base and steering columns (0 without a base): zero
    when the base alone cannot move the output in every direction it has, e.g. a car-like
    base at rest, whose steering column vanishes. ``gram`` (3, 3) is scratch."""
    k = beta.shape[1] - n
    if k == 0:
        return 0.0
    p = beta.shape[0]
    for i in range(k):
        for j in range(k):
            acc = 0.0
            for r in range(p):
                acc += beta[r, n + i] * beta[r, n + j]
            gram[i, j] = acc
    return np.sqrt(max(smallest_eigenvalue(gram, k, gram), 0.0))


@nb.njit(cache=True, error_model="numpy")
def resolve(beta, alpha, v, r, w_inv, eps2, work, u):
    """Eq. (33) with damping; writes u and returns (σ_min(β), μ²). ``work``: a
    :class:`RedundancyWork`."""
    p, ni = beta.shape
    bw, S, L, rhs = work.bw, work.gram, work.chol, work.rhs
    for i in range(p):  # βW⁻¹
        for j in range(ni):
            acc = 0.0
            for k in range(ni):
                acc += beta[i, k] * w_inv[k, j]
            bw[i, j] = acc
    _times_transposed(bw, beta, S)  # βW⁻¹βᵀ
    for i in range(p):  # v − α − β r
        acc = v[i] - alpha[i]
        for k in range(ni):
            acc -= beta[i, k] * r[k]
        rhs[i, 0] = acc
    shifted = work.eig  # S − ε²I: it has a Cholesky factor iff λ_min(S) > ε² (p³/6
    for i in range(p):  # multiplications, where an eigenvalue costs Jacobi sweeps)
        for j in range(p):
            shifted[i, j] = S[i, j]
        shifted[i, i] -= eps2
    mu2 = 0.0
    if not _cholesky(shifted, p, L):  # λ_min ≤ ε²: damp by what it lacks
        lam_min = smallest_eigenvalue(S, p, work.eig)
        mu2 = eps2 - lam_min if lam_min < eps2 else 0.0
        mu2 = _factorable_shift(S, p, mu2, eps2, shifted, L)
    for i in range(p):
        S[i, i] += mu2
    cholesky_solve(S, rhs, L)  # rhs ← the Lagrange multipliers
    for j in range(ni):  # u = r + (βW⁻¹)ᵀ multipliers
        acc = r[j]
        for i in range(p):
            acc += bw[i, j] * rhs[i, 0]
        u[j] = acc
    _times_transposed(beta, beta, S)  # ββᵀ, for σ_min(β)
    sig2 = smallest_eigenvalue(S, p, work.eig)
    return np.sqrt(max(sig2, 0.0)), mu2


@nb.njit(cache=True, error_model="numpy")
def _factorable_shift(S, p, mu2, eps2, shifted, L):
    """The least of μ², 2μ², 4μ² ... (from at least ε², and one part in 10¹⁵ of S's largest
    diagonal entry, once μ² is found too small) for which S + μ²I has a Cholesky factor in
    floating point. λ_min(S) is known only to about 1e-16 ‖S‖, and where S's entries span many
    decades (a row of β scaled up near the chart's tube edge, another near zero: an arm held
    straight up at the centre of its loop) S + μ²I with μ² from that λ_min is not positive
    definite to the last bit: its factor was NaN, and so was the step."""
    top = 0.0
    for i in range(p):
        top = max(top, S[i, i])
    for _ in range(64):
        for i in range(p):
            for j in range(p):
                shifted[i, j] = S[i, j]
            shifted[i, i] += mu2
        if _cholesky(shifted, p, L):
            return mu2
        mu2 = max(2.0 * mu2, eps2, 1e-15 * top)
    return mu2


@nb.njit(cache=True, error_model="numpy")
def _times_transposed(a, b, S):
    """S = a bᵀ for a product known to be symmetric (its upper triangle, mirrored)."""
    p, ni = a.shape
    for i in range(p):
        for j in range(i, p):
            acc = 0.0
            for k in range(ni):
                acc += a[i, k] * b[j, k]
            S[i, j] = acc
            S[j, i] = acc
