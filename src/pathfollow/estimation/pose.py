"""The base pose from wheel odometry and a gyro, with optional absolute fixes: an extended
Kalman filter on (x, y, θ).

Each period, the wheel odometry's own pose moves by a body-frame displacement (f, l) and a turn
τ_o; the gyro reads ω. Their turns are fused: the gyro's bias b is tracked by a scalar
steady-state filter on ω − τ_o / dt (the odometry does not drift in rate, the gyro's bias
does), and the heading increment is the variance-weighted mean of (ω − b̂) dt (angle random
walk σ_g [rad/√s]) and τ_o (2σ_o [rad/√s], the wheels' heading noise). The pose then moves by
(f, l) at the mid heading; its covariance grows by σ_o² dt in x and y and by the fused
increment's variance in θ. A fix (x, y, θ) with noise (σ_f, σ_f, 2σ_f) is an EKF update with
H = I.
"""

from __future__ import annotations

import math

import numba as nb


def bias_gain(dt: float, odometry_noise: float, gyro_noise: float, bias_drift: float) -> float:
    """Steady-state gain of the scalar filter on the gyro's bias: the bias walks by
    σ_b² dt a period, the rate difference ω − τ_o / dt is read with (4σ_o² + σ_g²) / dt."""
    q = bias_drift**2 * dt
    r = (4.0 * odometry_noise**2 + gyro_noise**2) / dt
    if q == 0.0:
        return 0.0
    prior = 0.5 * (q + math.sqrt(q * q + 4.0 * q * r))  # P⁻ = P + q with P = (1 − K) P⁻
    return prior / (prior + r)


def heading_weight(odometry_noise: float, gyro_noise: float) -> float:
    """The gyro's weight in the fused heading increment (1: the gyro alone)."""
    wheels, gyro = 4.0 * odometry_noise**2, gyro_noise**2
    return 1.0 if wheels + gyro == 0.0 else wheels / (wheels + gyro)


@nb.njit(cache=True, error_model="numpy")
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@nb.njit(cache=True, error_model="numpy")
def predict_pose(pose, P, bias, odometry_before, odometry, gyro, weight, bias_k, q_xy, q_turn,
                 dt):  # fmt: skip
    """One period of the wheel odometry (its pose went from ``odometry_before`` to
    ``odometry``) and the gyro's ``gyro`` [rad/s], into ``pose`` and its covariance ``P``;
    ``bias`` (1,) is the gyro's bias estimate."""
    c, s = math.cos(odometry_before[2]), math.sin(odometry_before[2])
    dx, dy = odometry[0] - odometry_before[0], odometry[1] - odometry_before[1]
    forward, lateral = c * dx + s * dy, -s * dx + c * dy
    turn_wheels = _wrap(odometry[2] - odometry_before[2])
    bias[0] += bias_k * ((gyro - turn_wheels / dt) - bias[0])
    turn = weight * (gyro - bias[0]) * dt + (1.0 - weight) * turn_wheels
    mid = pose[2] + 0.5 * turn
    cm, sm = math.cos(mid), math.sin(mid)
    pose[0] += cm * forward - sm * lateral
    pose[1] += sm * forward + cm * lateral
    pose[2] += turn
    # P ← F P Fᵀ + Q, F = I + (∂(x, y)/∂θ in the third column)
    fx, fy = -sm * forward - cm * lateral, cm * forward - sm * lateral
    p00, p01, p02 = P[0, 0], P[0, 1], P[0, 2]
    p11, p12, p22 = P[1, 1], P[1, 2], P[2, 2]
    P[0, 0] = p00 + 2.0 * fx * p02 + fx * fx * p22 + q_xy
    P[1, 1] = p11 + 2.0 * fy * p12 + fy * fy * p22 + q_xy
    P[0, 1] = p01 + fx * p12 + fy * p02 + fx * fy * p22
    P[0, 2] = p02 + fx * p22
    P[1, 2] = p12 + fy * p22
    P[2, 2] = p22 + q_turn
    P[1, 0], P[2, 0], P[2, 1] = P[0, 1], P[0, 2], P[1, 2]


@nb.njit(cache=True, error_model="numpy")
def correct_pose(pose, P, fix, r_xy, r_turn, work):
    """The EKF update with an absolute fix (x, y, θ): H = I, R = diag(r_xy, r_xy, r_turn);
    ``work`` is a (2, 3, 3) buffer."""
    inv, K = work[0], work[1]
    # S = P + R and its inverse by the adjugate
    s00, s01, s02 = P[0, 0] + r_xy, P[0, 1], P[0, 2]
    s11, s12, s22 = P[1, 1] + r_xy, P[1, 2], P[2, 2] + r_turn
    a00, a01, a02 = s11 * s22 - s12 * s12, s02 * s12 - s01 * s22, s01 * s12 - s02 * s11
    a11, a12, a22 = s00 * s22 - s02 * s02, s01 * s02 - s00 * s12, s00 * s11 - s01 * s01
    det = s00 * a00 + s01 * a01 + s02 * a02
    inv[0, 0], inv[0, 1], inv[0, 2] = a00 / det, a01 / det, a02 / det
    inv[1, 0], inv[1, 1], inv[1, 2] = a01 / det, a11 / det, a12 / det
    inv[2, 0], inv[2, 1], inv[2, 2] = a02 / det, a12 / det, a22 / det
    for i in range(3):  # K = P S⁻¹
        for j in range(3):
            K[i, j] = P[i, 0] * inv[0, j] + P[i, 1] * inv[1, j] + P[i, 2] * inv[2, j]
    e0, e1, e2 = fix[0] - pose[0], fix[1] - pose[1], _wrap(fix[2] - pose[2])
    for i in range(3):
        pose[i] += K[i, 0] * e0 + K[i, 1] * e1 + K[i, 2] * e2
    for i in range(3):  # P ← (I − K) P, kept symmetric
        for j in range(3):
            inv[i, j] = P[i, j] - (K[i, 0] * P[0, j] + K[i, 1] * P[1, j] + K[i, 2] * P[2, j])
    for i in range(3):
        for j in range(3):
            P[i, j] = 0.5 * (inv[i, j] + inv[j, i])
