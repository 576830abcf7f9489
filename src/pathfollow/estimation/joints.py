"""Joint angles and rates from encoder counts: a steady-state Kalman filter that predicts with
the commanded input through the arm's model.

Each joint's state is (q, q̇, d): angle, rate and a disturbance acceleration d, the part of q̈
the model does not know (heavier links, friction, the base's reaction), which walks. Over one
control period the model's acceleration a = q̈(q̂, q̇̂, u) (Pinocchio's ``aba``, the command
held) is taken as known:

    q⁻ = q + dt q̇ + ½ dt² (a + d),   q̇⁻ = q̇ + dt (a + d),   d⁻ = d;

the encoder reads q with the quantization noise of one count, σ_z² = res² / 12. The process
noise is an acceleration error σ_a [rad/s²] held over each period and the walk of d,
σ_d [rad/s²/√s]. The steady-state gain K (3,) solves the discrete Riccati equation once
(scipy); each step is then a prediction and ``x += K (z − q⁻)``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..errors import ConfigError


def steady_state_gain(dt: float, resolution: float, accel_noise: float,
                      disturbance_drift: float) -> np.ndarray:  # fmt: skip
    """K (3,) of the filter above for a period ``dt`` [s], one count ``resolution`` [rad],
    σ_a ``accel_noise`` [rad/s²] and σ_d ``disturbance_drift`` [rad/s²/√s]."""
    from scipy.linalg import solve_discrete_are

    F = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    H = np.array([[1.0, 0.0, 0.0]])
    g = np.array([0.5 * dt * dt, dt, 0.0])
    Q = accel_noise**2 * np.outer(g, g) + np.diag([0.0, 0.0, disturbance_drift**2 * dt])
    R = np.array([[resolution**2 / 12.0]])
    try:
        P = solve_discrete_are(F.T, H.T, Q, R)  # the a-priori covariance
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ConfigError("joint_accel_noise", accel_noise, "the joint filter has no steady "
                          f"state with these noise levels ({exc})") from None  # fmt: skip
    K = (P @ H.T / (H @ P @ H.T + R)).ravel()
    closed = (np.eye(3) - np.outer(K, H)) @ F
    if not np.all(np.isfinite(K)) or np.max(np.abs(np.linalg.eigvals(closed))) >= 1.0:
        raise ConfigError("joint_accel_noise", accel_noise, "the joint filter would be "
                          "unstable: give positive noise levels")  # fmt: skip
    return K


@nb.njit(cache=True, error_model="numpy")
def predict_joints(q, v, d, accel, dt):
    """One period's prediction of every joint's (q, q̇, d) with the model's ``accel``."""
    for i in range(q.shape[0]):
        a = accel[i] + d[i]
        q[i] += dt * v[i] + 0.5 * dt * dt * a
        v[i] += dt * a


@nb.njit(cache=True, error_model="numpy")
def correct_joints(q, v, d, z, gain, half_count):
    """The update with the encoder angles ``z``: x += K e. A count says the angle is within
    half a count of z: e is how far q⁻ is outside that interval (0 inside it), so that the
    steps of a coarse encoder are not fed back as motion."""
    for i in range(q.shape[0]):
        e = z[i] - q[i]
        if e > half_count:
            e -= half_count
        elif e < -half_count:
            e += half_count
        else:
            e = 0.0
        q[i] += gain[0] * e
        v[i] += gain[1] * e
        d[i] += gain[2] * e
