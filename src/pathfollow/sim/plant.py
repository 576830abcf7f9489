"""The nominal plant: the controller's own model (eqs. 1, 3, 4), integrated by RK4 in steps of
at most :data:`MAX_STEP`.

State X = (q, q̇, x_b, θ, ψ); inputs u_m (arm), γ_b (base velocity command, held by the base as
the Husky's low-level loop does), γ_s (steering rate).
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np
from numba.experimental import structref

from ..compiled import StructType, bind
from ..robot.arm import joints_view
from ..robot.base import sigma_matrix
from ..robot.model import MobileManipulator, RobotState, world_from_base
from .interface import HeldInputs, check_period, check_scale, checked_state

#: the longest RK4 step [s]: a held period longer than this is ⌈period / MAX_STEP⌉ equal steps
#: (at 1 kHz and faster, one step a period, as before). One RK4 step of the whole period
#: misses the held inputs' motion by a part in 10³ of q̇ a period at 10 ms (example1, from a
#: rest of 0.3 rad/s; against 64 steps), by 2 % at 20 ms and more than the motion itself at
#: 50 ms, where example1 at 20 Hz "diverged" in 0.4 s: the plant's error, not the step's.
MAX_STEP = 1e-3


@structref.register
class IntegratorType(StructType):
    pass


class Integrator(structref.StructRefProxy):
    """The buffers of one RK4 step of the nominal plant, passed to the compiled stages as one
    pointer: the base's kind and wheelbase and buffers for Σ(ψ) and ∂Σ/∂ψ, the step's start X,
    the current stage's state, the four stages' rates, the q, q̇ and joint torque Pinocchio's
    ``aba`` reads and the q̈ it writes (a view of its data), the held inputs (A, D, A u_m, γ_b,
    γ_s), an external joint torque (a push, held over the step) and the result."""


_INTEGRATOR_FIELDS = ["base_kind", "wheelbase", "sigma", "dsigma", "start", "stage", "rates", "q",
                      "dq", "tau", "ddq", "gain", "damping", "drive", "gamma_b", "gamma_s",
                      "external", "result"]  # fmt: skip
structref.define_proxy(Integrator, IntegratorType, _INTEGRATOR_FIELDS)


@nb.njit(cache=True, error_model="numpy")
def _new_integrator(base_kind, wheelbase, sigma, dsigma, start, stage, rates, q, dq, tau, ddq,
                    gain, damping, drive, gamma_b, gamma_s, external, result):  # fmt: skip
    return Integrator(base_kind, wheelbase, sigma, dsigma, start, stage, rates, q, dq, tau, ddq,
                      gain, damping, drive, gamma_b, gamma_s, external, result)  # fmt: skip


class NominalPlant:
    """The mobile manipulator as the controller models it, or with its arm's link masses and
    rotational inertias scaled (model error the controller does not know of). A
    :class:`~pathfollow.sim.interface.ContinuousPlant`.

    Args:
        robot: the controller's model.
        mass_scale: factor on every link mass (and so on its rotational inertia).
        inertia_scale: a further factor on every link's rotational inertia.
    """

    engine = "model"  # (the scenario's plant.engine)

    def __init__(self, robot: MobileManipulator, mass_scale: float = 1.0,
                 inertia_scale: float = 1.0):  # fmt: skip
        self.robot = robot
        self.layout = robot.state_layout
        self._dt = math.nan  # the last hold checked (NaN: none yet)
        self._steps, self._step = 1, math.nan  # its RK4 steps, and their length [s]
        self.failure: str | None = None
        self.notes: list[str] = []  # (the controller's own model: nothing to say)
        check_scale("mass_scale", mass_scale)
        check_scale("inertia_scale", inertia_scale)
        arm = robot.arm
        model = arm.model
        if mass_scale != 1.0 or inertia_scale != 1.0:
            model = scaled_model(arm.model, mass_scale, inertia_scale)
        import pinocchio as pin

        self._aba, self._model, self._data = pin.aba, model, model.createData()
        self._world = pin.Convention.WORLD  # (the faster of aba's two conventions)
        self._gain, self._damping = arm.actuator.gain, arm.actuator.damping
        self._work = robot.work()
        self._X = np.zeros(self.layout.size)
        self._inputs = HeldInputs(robot.n, robot.base.delta_b, robot.base.delta_s)
        self._external = np.zeros(robot.n)  # a push's joint torques [N·m or N]
        self._jacobian_data = arm.model.createData()
        n, nx, base = robot.n, self.layout.size, robot.base
        self._buffers = (np.zeros(n), np.zeros(n), np.zeros(n))  # a stage's q, q̇, torque
        self._result = np.zeros(nx)
        self._integrator = _new_integrator(
            robot.data.base_kind, robot.data.wheelbase, self._work.sigma, self._work.dsigma,
            np.zeros(nx), np.zeros(nx), np.zeros((4, nx)),
            *self._buffers, self._data.ddq, np.ascontiguousarray(self._gain, float),
            np.ascontiguousarray(self._damping, float), np.zeros(n), np.zeros(base.delta_b),
            np.zeros(base.delta_s), self._external, self._result,
        )  # fmt: skip
        self._rk4: Any = None
        self._start: Any = None
        self._braked = False
        self._still = (np.zeros(base.delta_b), np.zeros(base.delta_s))  # γ_b, γ_s when braked
        self._force: np.ndarray | None = None

    def brake(self, held: bool) -> None:
        """Hold the wheels (the base cannot move: its rates are zero whatever γ_b and γ_s
        say) or release them (:mod:`pathfollow.sim.disturbance`)."""
        self._braked = bool(held)

    def push(self, force: np.ndarray | None) -> None:
        """A force [N] (3,) on the end-effector in the world frame from now on, or none: the
        joint torques Jᵀ f, J the tool's position Jacobian at the start of each step."""
        self._force = None if force is None else np.array(force, dtype=float)
        if self._force is None:
            self._external[:] = 0.0
        else:
            self._push_torque(self._X)  # (and again at the start of each step)

    def _push_torque(self, X: np.ndarray) -> None:
        """The push's joint torques Jᵀ f at X into the stages' external torque."""
        import pinocchio as pin

        lay, arm, robot = self.layout, self.robot.arm, self.robot
        q = X[lay.q]
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J = joints_view(pin.computeFrameJacobian(arm.model, self._jacobian_data, q, arm.frame_id,
                                                 lwa))[:3]  # fmt: skip
        th = X[lay.theta]
        c, s = math.cos(th), math.sin(th)
        yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        in_arm = (yaw @ robot.data.mount_rotation).T @ self._force  # world → the arm's root
        self._external[:] = J.T @ in_arm

    def reset(self, state: RobotState) -> np.ndarray:
        """Start from ``state`` (a ConfigError naming a field of the wrong size, or not
        finite); returns the state vector X."""
        self._X = self.layout.pack(checked_state(self.layout, state))
        return self._X

    def state(self) -> np.ndarray:
        return self._X

    def tool_position(self) -> np.ndarray:
        """The end-effector in the world [m]: the model's forward kinematics at X."""
        state = self.layout.unpack(self._X, copy=False)
        return world_from_base(state.base, self.robot.ee_in_base(state.q))

    def tool_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The end-effector's position [m] and rotation in the world: the model's forward
        kinematics at X."""
        return self.robot.tool_pose(self.layout.unpack(self._X, copy=False))

    def advance(self, dt: float, u_m, gamma_b, gamma_s) -> np.ndarray:
        """Hold the inputs for dt [s] (RK4 steps of at most :data:`MAX_STEP`, equal, adding
        up to dt); returns X."""
        if dt != self._dt:
            check_period(dt)
            self._dt = dt
            self._steps = max(1, math.ceil(dt / MAX_STEP - 1e-9))
            self._step = dt / self._steps
        u_m, gamma_b, gamma_s = self._inputs.checked(u_m, gamma_b, gamma_s)
        if self._braked:
            gamma_b, gamma_s = self._still
        if self._force is not None:
            self._push_torque(self._X)
        X = self._X
        for _ in range(self._steps):
            X = self.rk4(X, self._step, u_m, gamma_b, gamma_s)
        self._X = X
        return X

    def derivative(self, X, u_m, gamma_b, gamma_s) -> np.ndarray:
        """Ẋ for held inputs (and the push, as it was at the last step's start)."""
        u_m, gamma_b, gamma_s = self._inputs.checked(u_m, gamma_b, gamma_s)
        lay = self.layout
        dq = X[lay.dq]
        ddq = self._aba(self._model, self._data, X[lay.q], dq,
                        self._gain * u_m + self._external - self._damping * dq)  # fmt: skip
        out = np.empty_like(X)
        robot, work = self.robot.data, self._work
        base_rates(X, robot.base_kind, robot.wheelbase, work.sigma, work.dsigma, gamma_b, gamma_s,
                   ddq, out)  # fmt: skip
        return out

    def rk4(self, X, dt, u_m, gamma_b, gamma_s) -> np.ndarray:
        """One classical Runge-Kutta step of dt [s] with the inputs held; a new array."""
        plan, (q, dq, tau) = self._integrator, self._buffers
        if self._rk4 is None:  # bound to the argument types once
            self._start = bind(rk4_start, plan, X, u_m, gamma_b, gamma_s, loose=(1, 2, 3, 4))
            self._rk4 = bind(rk4_stage, plan, 0, dt)
        self._start(plan, X, u_m, gamma_b, gamma_s)
        aba, model, data, stage, world = self._aba, self._model, self._data, self._rk4, self._world
        for i in range(4):
            aba(model, data, q, dq, tau, world)  # q̈ into data.ddq, which the stage reads
            stage(plan, i, dt)
        return self._result.copy()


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


@nb.njit(cache=True, error_model="numpy")
def base_rates(X, base_kind, wheelbase, S, dS, gamma_b, gamma_s, ddq, out):
    """Fill Ẋ: q̇, q̈, (ẋ_b, θ̇) = R(θ) Σ(ψ) γ_b (eq. 3), ψ̇ = γ_s (eq. 4); ``S`` and ``dS`` are
    buffers for Σ(ψ) and ∂Σ/∂ψ. (Scalars and arrays, not the robot's records: a record of
    arrays costs a reference count per array, four times a step.)"""
    n = ddq.shape[0]
    sigma_matrix(base_kind, wheelbase, X[2 * n + 3 :], S, dS)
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


@nb.njit(cache=True, error_model="numpy")
def rk4_start(it, X, u_m, gamma_b, gamma_s):
    """Hold the inputs (A u_m, γ_b, γ_s) and set the first stage at X."""
    n = u_m.shape[0]
    for j in range(X.shape[0]):
        it.start[j] = X[j]
        it.stage[j] = X[j]
    for j in range(n):
        it.drive[j] = it.gain[j] * u_m[j] + it.external[j]
        it.q[j] = X[j]
        it.dq[j] = X[n + j]
        it.tau[j] = it.drive[j] - it.damping[j] * X[n + j]
    for j in range(gamma_b.shape[0]):
        it.gamma_b[j] = gamma_b[j]
    for j in range(gamma_s.shape[0]):
        it.gamma_s[j] = gamma_s[j]


@nb.njit(cache=True, error_model="numpy")
def rk4_stage(it, i, dt):
    """Stage i of RK4 from its q̈ (Pinocchio's ``aba`` at the stage, in ``it.ddq``): its rates,
    then the next stage's state, q, q̇ and torque, or after the fourth stage the step's
    result."""
    ddq = it.ddq
    n = ddq.shape[0]
    X, stage, rates = it.start, it.stage, it.rates
    base_rates(stage, it.base_kind, it.wheelbase, it.sigma, it.dsigma, it.gamma_b, it.gamma_s,
               ddq, rates[i])  # fmt: skip
    nx = X.shape[0]
    if i == 3:
        for j in range(nx):
            it.result[j] = X[j] + (dt / 6.0) * (rates[0, j] + 2.0 * rates[1, j]
                                                + 2.0 * rates[2, j] + rates[3, j])  # fmt: skip
        return
    h = dt if i == 2 else 0.5 * dt
    for j in range(nx):
        stage[j] = X[j] + h * rates[i, j]
    for j in range(n):
        it.q[j] = stage[j]
        it.dq[j] = stage[n + j]
        it.tau[j] = it.drive[j] - it.damping[j] * stage[n + j]
