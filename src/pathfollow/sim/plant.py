"""The nominal plant: the controller's own model (eqs. 1, 3, 4), integrated by RK4.

State X = (q, q̇, x_b, θ, ψ); inputs u_m (arm), γ_b (base velocity command, held by the base as
the Husky's low-level loop does), γ_s (steering rate).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba as nb
import numpy as np

from ..compiled import bind
from ..robot.base import sigma_matrix
from ..robot.model import MobileManipulator, RobotState, world_from_base


class HeldInputs(NamedTuple):
    """The inputs held over one step: the joint drive A u_m [N·m], the back-EMF damping D,
    γ_b and γ_s."""

    drive: np.ndarray
    damping: np.ndarray
    gamma_b: np.ndarray
    gamma_s: np.ndarray


class NominalPlant:
    """The mobile manipulator as the controller models it, or with its arm's link masses and
    rotational inertias scaled (model error the controller does not know of). A
    :class:`~pathfollow.sim.interface.ContinuousPlant`.

    Args:
        robot: the controller's model.
        mass_scale: factor on every link mass (and so on its rotational inertia).
        inertia_scale: a further factor on every link's rotational inertia.
    """

    def __init__(self, robot: MobileManipulator, mass_scale: float = 1.0,
                 inertia_scale: float = 1.0):  # fmt: skip
        self.robot = robot
        self.layout = robot.state_layout
        self.failure: str | None = None
        arm = robot.arm
        model = arm.model
        if mass_scale != 1.0 or inertia_scale != 1.0:
            model = scaled_model(arm.model, mass_scale, inertia_scale)
        import pinocchio as pin

        self._aba, self._model, self._data = pin.aba, model, model.createData()
        self._gain, self._damping = arm.actuator.gain, arm.actuator.damping
        self._work = robot.work()
        self._X = np.zeros(self.layout.size)
        self._rk4: Any = None

    def reset(self, state: RobotState) -> np.ndarray:
        """Start from ``state``; returns the state vector X."""
        self._X = self.layout.pack(state)
        return self._X

    def state(self) -> np.ndarray:
        return self._X

    def tool_position(self) -> np.ndarray:
        """The end-effector in the world [m]: the model's forward kinematics at X."""
        state = self.layout.unpack(self._X, copy=False)
        return world_from_base(state.base, self.robot.ee_in_base(state.q))

    def advance(self, dt: float, u_m, gamma_b, gamma_s) -> np.ndarray:
        """Hold the inputs for dt [s] (one RK4 step); returns X."""
        self._X = self.rk4(self._X, dt, u_m, gamma_b, gamma_s)
        return self._X

    def derivative(self, X, u_m, gamma_b, gamma_s) -> np.ndarray:
        """Ẋ for held inputs."""
        lay = self.layout
        dq = X[lay.dq]
        ddq = self._aba(self._model, self._data, X[lay.q], dq,
                        self._gain * u_m - self._damping * dq)  # fmt: skip
        out = np.empty_like(X)
        base_rates(X, self.robot.data, self._work, gamma_b, gamma_s, ddq, out)
        return out

    def rk4(self, X, dt, u_m, gamma_b, gamma_s) -> np.ndarray:
        """One classical Runge-Kutta step of dt [s] with the inputs held."""
        lay = self.layout
        held = HeldInputs(self._gain * u_m, self._damping, np.ascontiguousarray(gamma_b, float),
                          np.ascontiguousarray(gamma_s, float))  # fmt: skip
        rates = np.empty((4, len(X)))
        tau = held.drive - self._damping * X[lay.dq]
        stage = X
        aba, model, data = self._aba, self._model, self._data
        robot, work = self.robot.data, self._work
        for i in range(4):
            ddq = aba(model, data, stage[lay.q], stage[lay.dq], tau)
            args = (X, stage, ddq, rates, i, dt, robot, work, held, tau)
            if self._rk4 is None:
                self._rk4 = bind(rk4_stage, *args, loose=(0, 1, 2))
            stage = self._rk4(*args)
        return stage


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
def base_rates(X, robot, work, gamma_b, gamma_s, ddq, out):
    """Fill Ẋ: q̇, q̈, (ẋ_b, θ̇) = R(θ) Σ(ψ) γ_b (eq. 3), ψ̇ = γ_s (eq. 4)."""
    n = ddq.shape[0]
    S = work.sigma
    sigma_matrix(robot.base_kind, robot.wheelbase, X[2 * n + 3 :], S, work.dsigma)
    for i in range(n):
        out[i] = X[n + i]
        out[n + i] = ddq[i]
    th = X[2 * n + 2]
    c, s = np.cos(th), np.sin(th)
    sg0, sg1, sg2 = 0.0, 0.0, 0.0
    for k in range(gamma_b.shape[0]):
        sg0 += S[0, k] * gamma_b[k]
        sg1 += S[1, k] * gamma_b[k]
        sg2 += S[2, k] * gamma_b[k]
    out[2 * n] = c * sg0 - s * sg1
    out[2 * n + 1] = s * sg0 + c * sg1
    out[2 * n + 2] = sg2
    for i in range(gamma_s.shape[0]):
        out[2 * n + 3 + i] = gamma_s[i]


@nb.njit(cache=True)
def rk4_stage(X, stage, ddq, rates, i, dt, robot, work, held, tau):
    """Stage i of RK4: its rates from the stage state and its q̈; returns the next stage's
    state (or, after the fourth, the step's result) and writes the joint torque for the next
    stage into ``tau``. ``held`` is a :class:`HeldInputs`."""
    n = ddq.shape[0]
    base_rates(stage, robot, work, held.gamma_b, held.gamma_s, ddq, rates[i])
    nx = X.shape[0]
    out = np.empty(nx)
    if i == 3:
        for j in range(nx):
            out[j] = X[j] + (dt / 6.0) * (rates[0, j] + 2.0 * rates[1, j] + 2.0 * rates[2, j]
                                          + rates[3, j])  # fmt: skip
        return out
    h = dt if i == 2 else 0.5 * dt
    for j in range(nx):
        out[j] = X[j] + h * rates[i, j]
    for j in range(n):
        tau[j] = held.drive[j] - held.damping[j] * out[n + j]
    return out
