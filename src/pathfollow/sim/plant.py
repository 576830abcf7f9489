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
    """The mobile manipulator as the controller models it, or with its arm's link masses and
    rotational inertias scaled (model error the controller does not know of).

    Args:
        robot: the controller's model.
        mass_scale: factor on every link mass (and so on its rotational inertia).
        inertia_scale: a further factor on every link's rotational inertia.
    """

    def __init__(self, robot: MobileManipulator, mass_scale: float = 1.0,
                 inertia_scale: float = 1.0):  # fmt: skip
        self.robot = robot
        self.n = robot.n
        self.ds = robot.base.delta_s
        self.size = 2 * self.n + 3 + self.ds
        arm = robot.arm
        model = arm.model
        if mass_scale != 1.0 or inertia_scale != 1.0:
            model = scaled_model(arm.model, mass_scale, inertia_scale)
        self._pin, self._model, self._data = arm._pin, model, model.createData()
        self._gain, self._damping = arm.actuator.gain, arm.actuator.damping
        base = robot.base
        self._kind, self._wheelbase = base.code, base.wheelbase
        self._S = np.zeros((3, base.delta_b))
        self._dS = np.zeros((base.delta_s, 3, base.delta_b))
        sigma_matrix(self._kind, self._wheelbase, np.zeros(base.delta_s), self._S, self._dS)

    def reset(self, state: RobotState) -> np.ndarray:
        """Start from ``state``; returns the state vector X."""
        self._X = self.pack(state)
        return self._X

    def advance(self, dt: float, u_m, gamma_b, gamma_s) -> np.ndarray:
        """Hold the inputs for dt [s] (one RK4 step); returns X."""
        self._X = self.rk4(self._X, dt, u_m, gamma_b, gamma_s)
        return self._X

    def pack(self, state: RobotState) -> np.ndarray:
        return np.concatenate((state.q, state.dq, state.base, state.psi))

    def unpack(self, X: np.ndarray) -> RobotState:
        n = self.n
        return RobotState(X[:n].copy(), X[n : 2 * n].copy(), X[2 * n : 2 * n + 3].copy(),
                          X[2 * n + 3 :].copy())  # fmt: skip

    def derivative(self, X, u_m, gamma_b, gamma_s) -> np.ndarray:
        """Ẋ for held inputs."""
        n = self.n
        self._update_sigma(X)
        drive = self._gain * u_m
        ddq = self._pin.aba(self._model, self._data, X[:n], X[n : 2 * n],
                            drive - self._damping * X[n : 2 * n])  # fmt: skip
        out = np.empty_like(X)
        base_rates(X, n, self._S, gamma_b, gamma_s, ddq, out)
        return out

    def rk4(self, X, dt, u_m, gamma_b, gamma_s) -> np.ndarray:
        """One classical Runge-Kutta step of dt [s] with the inputs held."""
        n = self.n
        held = np.concatenate((self._gain * u_m, self._damping, gamma_b, gamma_s))
        k = np.empty((4, len(X)))
        tau = held[:n] - self._damping * X[n : 2 * n]
        stage = X
        aba, model, data = self._pin.aba, self._model, self._data
        for i in range(4):
            ddq = aba(model, data, stage[:n], stage[n : 2 * n], tau)
            stage = rk4_advance(X, stage, ddq, k, i, dt, self._kind, self._wheelbase, held, tau)
        return stage

    def _update_sigma(self, X) -> None:
        if self.ds:  # Σ depends on the steering angles; otherwise it is constant
            n = self.n
            sigma_matrix(self._kind, self._wheelbase, X[2 * n + 3 :], self._S, self._dS)


def scaled_model(model, mass_scale: float, inertia_scale: float):
    """A copy of a Pinocchio model with every link's mass × ``mass_scale`` and its rotational
    inertia × ``mass_scale · inertia_scale`` (centres of mass unchanged)."""
    import pinocchio as pin

    out = model.copy()
    for i in range(1, out.njoints):
        body = out.inertias[i]
        out.inertias[i] = pin.Inertia(
            body.mass * mass_scale, body.lever, body.inertia * mass_scale * inertia_scale
        )
    return out


@nb.njit(cache=True)
def base_rates(X, n, S, gamma_b, gamma_s, ddq, out):
    """Fill Ẋ: q̇, q̈, (ẋ_b, θ̇) = R(θ) Σ γ_b (eq. 3), ψ̇ = γ_s (eq. 4)."""
    for i in range(n):
        out[i] = X[n + i]
        out[n + i] = ddq[i]
    th = X[2 * n + 2]
    c, s = np.cos(th), np.sin(th)
    sg = S @ gamma_b
    out[2 * n] = c * sg[0] - s * sg[1]
    out[2 * n + 1] = s * sg[0] + c * sg[1]
    out[2 * n + 2] = sg[2]
    for i in range(gamma_s.shape[0]):
        out[2 * n + 3 + i] = gamma_s[i]


@nb.njit(cache=True)
def rk4_advance(X, stage, ddq, k, i, dt, kind, wheelbase, held, tau):
    """k[i] from the stage state and its q̈; returns the next stage state (or, after k[3], the
    step's result) and writes the joint torque for the next stage into ``tau``.

    ``held`` packs the inputs held over the step: A u_m, the back-EMF damping, γ_b, γ_s.
    """
    n = ddq.shape[0]
    ds = stage.shape[0] - 2 * n - 3
    db = held.shape[0] - 2 * n - ds
    S = np.zeros((3, db))
    dS = np.zeros((ds, 3, db))
    sigma_matrix(kind, wheelbase, stage[2 * n + 3 :], S, dS)
    base_rates(stage, n, S, held[2 * n : 2 * n + db], held[2 * n + db :], ddq, k[i])
    if i == 3:
        return X + (dt / 6.0) * (k[0] + 2.0 * k[1] + 2.0 * k[2] + k[3])
    nxt = X + (dt if i == 2 else 0.5 * dt) * k[i]
    for j in range(n):
        tau[j] = held[j] - held[n + j] * nxt[n + j]
    return nxt
