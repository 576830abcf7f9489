"""Trajectory tracking on the same robot, linearization and gains: the alternative a path
follower is measured against (``[controller] reference = "trajectory"``).

A trajectory tracker is given a point that moves along the path on a clock, σ(s(t)) with
s(t) = s(0) + ∫ η2ref dt (the speed profile of the path follower, the same brake onto a target
or an open end, applied to s instead of η1), and servos the end-effector to it, as MoveIt Servo
or a holistic QP controller driven by timed targets would. The error e = y − σ(s) is taken in
the path's frame at the point, (T, N_1 … N_m), and each component gets the gains the path
follower gives the coordinate of the same name (:mod:`pathfollow.control.loops`):

    ÿ_d = σ̈(s(t)) − T (kp ⟨T, ė⟩ + ki ⟨T, e⟩) − Σ_j N_j (k0 ∫⟨N_j, e⟩ + k1 ⟨N_j, e⟩ + k2 ⟨N_j, ė⟩)

(the tangential PI loop on the speed, whose integral is the distance along the path, and the
transversal loop with its integral). The chart turns ÿ_d into the outputs' accelerations,
v = Dφ ÿ_d + D²φ[ẏ, ẏ], and from there the step is the path follower's: eq. (33), the limits.

On the path and on time both laws give the same u. They part when the robot is held up: the
tracker's point runs on, e grows along the path, and on a bend ⟨N, e⟩ is no longer small, so
the tracker leaves the path to cut toward the point; the path follower's cross-track loop sees
only the distance from the path.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..path.chart import frame_kernel
from ..path.spline import arc_length, derivatives
from .loops import tangential_reference

#: what ``[controller] reference`` may be, and the step's constants for them
REFERENCES = ("path", "trajectory")
FOLLOW_PATH, TRACK_TRAJECTORY = 0, 1


@nb.njit(cache=True, error_model="numpy")
def point_at_arc_length(path, s, guess, sig):
    """The spline parameter λ whose arc length is ``s`` [m] (Newton's method from ``guess``),
    with σ, σ', σ'' there written into ``sig`` (3, p)."""
    lam = guess
    for _ in range(8):
        derivatives(path.x, path.coeffs, path.period, lam, 2, sig)
        speed = 0.0
        for k in range(sig.shape[1]):
            speed += sig[1, k] * sig[1, k]
        step = (arc_length(path.x, path.coeffs, path.arc, path.period, lam) - s) / math.sqrt(speed)
        lam -= step
        if abs(step) < 1e-12:
            break
    derivatives(path.x, path.coeffs, path.period, lam, 2, sig)
    return lam


@nb.njit(cache=True, error_model="numpy")
def tracking_loop(path, reference, gains, t, s, guess, y, ydot, jacobian, drift, e_integral,
                  v, normal_error):  # fmt: skip
    """The tracker's v (p,) at time t for the point at arc length ``s``; ``jacobian`` (p·p,
    row-major) and ``drift`` are the chart's Dφ and D²φ[ẏ, ẏ] at y. Writes v and the normal
    errors ⟨N_j, e⟩ (m,) (what ∫ integrates); returns (ṡ = η2ref, its rate, λ of the point)."""
    p = y.shape[0]
    ref, _ = tangential_reference(t, s, 0.0, reference, gains.k_stop)
    ref, ref_dot = tangential_reference(t, s, ref, reference, gains.k_stop)  # (brake rate)
    sig = np.empty((3, p))
    lam = point_at_arc_length(path, s, guess, sig)
    E = np.empty((p, 3, p))
    frame_kernel(path, lam, E)
    s11, s12 = 0.0, 0.0
    for k in range(p):
        s11 += sig[1, k] * sig[1, k]
        s12 += sig[1, k] * sig[2, k]
    n1 = math.sqrt(s11)
    lamdot = ref / n1
    lamdd = (ref_dot - (s12 / n1) * lamdot * lamdot) / n1
    e = np.empty(p)
    ed = np.empty(p)
    acc = np.empty(p)  # ÿ_d
    for k in range(p):
        e[k] = y[k] - sig[0, k]
        ed[k] = ydot[k] - sig[1, k] * lamdot
        acc[k] = sig[2, k] * lamdot * lamdot + sig[1, k] * lamdd
    for j in range(p):
        along, rate = 0.0, 0.0
        for k in range(p):
            along += E[j, 0, k] * e[k]
            rate += E[j, 0, k] * ed[k]
        if j == 0:
            pull = gains.kp * rate + gains.ki * along
        else:
            normal_error[j - 1] = along
            pull = gains.k0 * e_integral[j - 1] + gains.k1 * along + gains.k2 * rate
        for k in range(p):
            acc[k] -= E[j, 0, k] * pull
    for i in range(p):
        total = drift[i]
        for k in range(p):
            total += jacobian[i * p + k] * acc[k]
        v[i] = total
    return ref, ref_dot, lam
