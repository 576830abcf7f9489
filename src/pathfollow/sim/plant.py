"""The nominal plant: the controller's own model (eqs. 1, 3, 4), integrated by RK4.

State X = (q, q̇, x_b, θ, ψ); inputs u_m (arm), γ_b (base velocity command, held by the base as
the Husky's low-level loop does), γ_s (steering rate).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..robot.base import sigma_matrix
from ..robot.model import MobileManipulator, RobotState


class NominalPlant:
    """The mobile manipulator exactly as the controller models it."""

    def __init__(self, robot: MobileManipulator):
        self.robot = robot
        self.n = robot.n
        self.ds = robot.base.delta_s
        self.size = 2 * self.n + 3 + self.ds
        arm = robot.arm
        self._pin, self._model, self._data = arm._pin, arm.model, arm.model.createData()
        self._gain, self._damping = arm.actuator.gain, arm.actuator.damping
        base = robot.base
        self._kind, self._wheelbase = base.code, base.wheelbase
        self._S = np.zeros((3, base.delta_b))
        self._dS = np.zeros((base.delta_s, 3, base.delta_b))

    def pack(self, state: RobotState) -> np.ndarray:
        return np.concatenate((state.q, state.dq, state.base, state.psi))

    def unpack(self, X: np.ndarray) -> RobotState:
        n = self.n
        return RobotState(X[:n].copy(), X[n : 2 * n].copy(), X[2 * n : 2 * n + 3].copy(),
                          X[2 * n + 3 :].copy())  # fmt: skip

    def derivative(self, X, u_m, gamma_b, gamma_s) -> np.ndarray:
        """Ẋ for held inputs."""
        n = self.n
        q, dq = X[:n], X[n : 2 * n]
        tau = self._gain * u_m - self._damping * dq
        ddq = self._pin.aba(self._model, self._data, q, dq, tau)
        out = np.empty_like(X)
        sigma_matrix(self._kind, self._wheelbase, X[2 * n + 3 :], self._S, self._dS)
        base_rates(X, n, self._S, gamma_b, gamma_s, dq, ddq, out)
        return out

    def rk4(self, X, dt, u_m, gamma_b, gamma_s) -> np.ndarray:
        """One classical Runge-Kutta step of dt [s] with the inputs held."""
        k1 = self.derivative(X, u_m, gamma_b, gamma_s)
        k2 = self.derivative(X + 0.5 * dt * k1, u_m, gamma_b, gamma_s)
        k3 = self.derivative(X + 0.5 * dt * k2, u_m, gamma_b, gamma_s)
        k4 = self.derivative(X + dt * k3, u_m, gamma_b, gamma_s)
        return X + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@nb.njit(cache=True)
def base_rates(X, n, S, gamma_b, gamma_s, dq, ddq, out):
    """Fill Ẋ: q̇, q̈, (ẋ_b, θ̇) = R(θ) Σ γ_b (eq. 3), ψ̇ = γ_s (eq. 4)."""
    for i in range(n):
        out[i] = dq[i]
        out[n + i] = ddq[i]
    th = X[2 * n + 2]
    c, s = np.cos(th), np.sin(th)
    sg = S @ gamma_b
    out[2 * n] = c * sg[0] - s * sg[1]
    out[2 * n + 1] = s * sg[0] + c * sg[1]
    out[2 * n + 2] = sg[2]
    for i in range(gamma_s.shape[0]):
        out[2 * n + 3 + i] = gamma_s[i]
