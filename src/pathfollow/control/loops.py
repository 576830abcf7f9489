"""The outer loops on the linearized dynamics (paper Sec. 4): η̈1 = v_η, ξ̈1 = v_ξ.

* Transversal (PF1): v_ξ = −k1 ξ1 − k2 ξ2 on every ξ chain, gains from two chosen poles;
  with three poles, integral action too: v_ξ = −k0 ∫ξ1 − k1 ξ1 − k2 ξ2. In a nominal
  simulation the closed loop *is* ξ̈ + k2 ξ̇ + k1 ξ (+ k0 ∫ξ) = 0. The integral removes the
  steady error a constant mismatch δ leaves (δ/k1 with the PD alone).
  With an approach speed v_a the law is written as a velocity loop,
  v_ξ = −k2 (ξ̇ − w) − k0 ∫ξ with w = −k1 ξ / k2, and w is clipped to ‖w‖ <= v_a: far from
  the path the output closes in at v_a instead of asking the base for a transient it cannot
  make; near it nothing changes. While clipped and closing in, ∫ξ holds (no wind-up); if a
  mismatch keeps the output from closing in, ∫ξ builds and pushes it in.
* Tangential (PF2): a PI loop on the speed, v_η = η̇2ref − kp e − ki ∫e with e = η2 − η2ref,
  which is the experiment's loop (poles of s² + kp s + ki). The reference η2ref is
  - a speed [m/s], constant or a piecewise-linear profile over time, or
  - in position mode, ``clip(k_stop (η_target − η1), ±speed)``: the output cruises, then
    brakes exponentially onto η_target and stops there (the paper's "desired position").
  On an open path the end is always a target: η2ref = min(η2ref, k_stop (η_end − η1)), so
  the end is reached gracefully; with a negative speed (backwards) the start is:
  η2ref = max(η2ref, −k_stop η1). The same brake stops the output wherever its path leaves
  the heights a wheeled base's tool reaches (:class:`Reference`'s ``exits`` and ``entries``,
  from :func:`pathfollow.control.reach.height_stops`), in any mode.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from ..errors import ConfigError
from ..settings import MAX_MAGNITUDE, expected

#: How the tangential reference ends (:func:`tangential_reference`): it does not (a closed
#: path followed for ever), it stops at a target η1, or at an open path's end.
CRUISE, STOP_AT_TARGET, STOP_AT_END = 0, 1, 2


def _pole_array(poles, name: str, what: str) -> np.ndarray:
    try:
        if np.iscomplexobj(poles):
            raise TypeError
        arr = np.array(poles, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ConfigError(name, poles, f"expected {what}", repr(poles)) from None
    if np.any(np.abs(arr) > MAX_MAGNITUDE):  # (inf too: a pole's product would overflow)
        raise ConfigError(name, arr, f"expected {expected(what, arr.tolist())}")
    return arr


def gains_from_poles(poles, name: str) -> tuple[float, float]:
    """(k1, k2) with s² + k2 s + k1 = (s − p1)(s − p2); both poles real and negative."""
    what = "two negative real poles [1/s]"
    arr = _pole_array(poles, name, what)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)) or np.any(arr >= 0.0):
        raise ConfigError(name, arr, f"expected {what}")
    return float(arr[0] * arr[1]), float(-(arr[0] + arr[1]))


def transversal_gains(poles, name: str) -> tuple[float, float, float]:
    """(k0, k1, k2) with s³ + k2 s² + k1 s + k0 = (s − p1)(s − p2)(s − p3) for three poles,
    or k0 = 0 and s² + k2 s + k1 = (s − p1)(s − p2) for two; all real and negative."""
    what = "two negative real poles [1/s] (a PD loop) or three (with integral action)"
    arr = _pole_array(poles, name, what)
    if arr.shape not in ((2,), (3,)) or not np.all(np.isfinite(arr)) or np.any(arr >= 0.0):
        raise ConfigError(name, arr, f"expected {what}")
    coeffs = np.poly(arr)  # monic, highest power first
    if len(arr) == 2:
        return 0.0, float(coeffs[2]), float(coeffs[1])
    return float(coeffs[3]), float(coeffs[2]), float(coeffs[1])


@nb.njit(cache=True, error_model="numpy")
def transversal_loop(xi_int, xi, xi_dot, k0, k1, k2, approach_speed, v_xi) -> bool:
    """v_ξ of every chain into ``v_xi``; True when ∫ξ should hold: the approach speed clips
    the reference and the output is closing in (so the integral does not wind up on the way,
    but still builds when a mismatch keeps the output from closing in)."""
    m = xi.shape[0]
    if approach_speed <= 0.0:
        for j in range(m):
            v_xi[j] = -k0 * xi_int[j] - k1 * xi[j] - k2 * xi_dot[j]
        return False
    norm2, closing = 0.0, 0.0
    for j in range(m):
        norm2 += xi[j] * xi[j]
        closing += xi[j] * xi_dot[j]
    scale = 1.0
    reach = approach_speed * k2 / k1  # |ξ| where k1 |ξ| / k2 = the approach speed
    if norm2 > reach * reach:
        scale = reach / np.sqrt(norm2)
    for j in range(m):
        v_xi[j] = -k0 * xi_int[j] - k2 * xi_dot[j] - k1 * scale * xi[j]
    return scale < 1.0 and closing < 0.0


class Reference(NamedTuple):
    """The tangential reference: the speed profile (rows t [s], η2ref [m/s]) and how it ends."""

    profile_t: np.ndarray
    profile_v: np.ndarray
    mode: int  # CRUISE, STOP_AT_TARGET or STOP_AT_END
    target: float  # η1 to stop at [m]
    lap: float  # the loop's length when the target is a place on a closed path [m], else 0
    kind: int = 0  # FOLLOW_PATH, or TRACK_TRAJECTORY: the point σ(s(t)) (control/tracking.py)
    #: η1 [m] where the output stops moving forward (backward: ``entries``), whatever the mode:
    #: where its path leaves the heights the tool reaches on a wheeled base (control/reach.py)
    exits: np.ndarray = np.zeros(0)
    entries: np.ndarray = np.zeros(0)
    period: float = 0.0  # a closed path's length [m], the stops' period; 0 on an open one


@nb.njit(cache=True, error_model="numpy")
def speed_reference(t, prof_t, prof_v):
    """Piecewise-linear speed profile at t: (η2ref [m/s], η̇2ref [m/s²]); held past its ends."""
    n = prof_t.shape[0]
    if n == 1 or t <= prof_t[0]:
        return prof_v[0], 0.0
    if t >= prof_t[n - 1]:
        return prof_v[n - 1], 0.0
    i = 0
    while prof_t[i + 1] < t:
        i += 1
    slope = (prof_v[i + 1] - prof_v[i]) / (prof_t[i + 1] - prof_t[i])
    return prof_v[i] + slope * (t - prof_t[i]), slope


#: a stop up to this far [m] behind the output still counts as ahead (:func:`stop_gap`): the
#: output that overshoots it a little is brought back, not sent on to the next
STOP_SLACK = 0.05


@nb.njit(cache=True, error_model="numpy")
def tangential_reference(t, eta, eta_dot, reference, k_stop):
    """η2ref and its time derivative for a :class:`Reference`: :func:`mode_reference`, then
    the brake onto the nearest of its stops in the direction it runs (:func:`stop_gap`), the
    same brake as onto an open path's end, where that asks less."""
    ref, ref_dot = mode_reference(t, eta, eta_dot, reference, k_stop)
    if ref > 0.0 and reference.exits.shape[0] > 0:
        brake = k_stop * stop_gap(eta, reference.exits, reference.period, 1.0)
        if brake < ref:
            return brake, -k_stop * eta_dot
    elif ref < 0.0 and reference.entries.shape[0] > 0:
        brake = -k_stop * stop_gap(eta, reference.entries, reference.period, -1.0)
        if brake > ref:
            return brake, -k_stop * eta_dot
    return ref, ref_dot


@nb.njit(cache=True, error_model="numpy")
def stop_gap(eta, stops, period, sign):
    """The distance [m] along the path from η1 to the nearest of ``stops`` ahead of it
    (``sign`` 1: η1 increasing; −1: decreasing), one up to :data:`STOP_SLACK` behind counting
    as ahead (a negative gap); on a closed path (``period`` > 0) the stops repeat every lap.
    +inf when there is none."""
    best = np.inf
    for s in stops:
        gap = sign * (s - eta)
        if period > 0.0:
            gap -= period * np.floor((gap + STOP_SLACK) / period)
        if gap >= -STOP_SLACK and gap < best:
            best = gap
    return best


@nb.njit(cache=True, error_model="numpy")
def mode_reference(t, eta, eta_dot, reference, k_stop):
    """η2ref and its time derivative for a :class:`Reference`, with the brake onto its target.

    With mode STOP_AT_TARGET (position mode) the reference is clip(k_stop(target − η1), ±v);
    with STOP_AT_END (an open path, ``target`` its length) it is min(v, k_stop(target − η1))
    while v >= 0 and max(v, −k_stop η1) while v < 0: the end it runs to is the one it stops
    at, its start when it runs backwards. On a closed path with
    ``lap`` > 0 the target is a place on the loop: target − η1 is taken modulo the lap into
    [−lap/2, lap/2), the short way round.
    """
    ref, ref_dot = speed_reference(t, reference.profile_t, reference.profile_v)
    mode, target, lap = reference.mode, reference.target, reference.lap
    if mode == CRUISE:
        return ref, ref_dot
    gap = target - eta
    if lap > 0.0:
        gap -= lap * np.floor(gap / lap + 0.5)
    brake = k_stop * gap
    cruise = abs(ref)
    if mode == STOP_AT_TARGET:
        if brake > cruise:
            return cruise, 0.0
        if brake < -cruise:
            return -cruise, 0.0
        return brake, -k_stop * eta_dot
    if ref >= 0.0:  # forward: the brake onto the end
        if brake < ref:
            return brake, -k_stop * eta_dot
        return ref, ref_dot
    brake = -k_stop * eta  # backward (a negative speed): the brake onto the start, η1 = 0
    if brake > ref:
        return brake, -k_stop * eta_dot
    return ref, ref_dot
