"""The path-following controller: one step reads as the paper's block diagram (Fig. 2).

measurement → robot output kinematics (y, ẏ, a, B) → path chart (η, ξ, Dφ, drift) →
linearization (α, β) → outer loops (v) → redundancy (u, eq. 33) → command.

:class:`Controller` keeps the controller's own state: γ_b of the dynamic extension (eq. 8),
the PI integral, the warm-start λ* (which also counts laps) and the time. A user calls
``command = controller.step(measurement, dt)`` at the robot's rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import numpy.typing as npt

from ..errors import PathfollowError, ScenarioError, shown
from ..path import Path
from ..path.chart import chart_kernel
from ..robot.model import MobileManipulator, RobotState, output_kinematics
from .linearization import alpha_beta
from .loops import gains_from_poles, tangential_reference, transversal_gains, transversal_loop
from .redundancy import base_sigma_min, preferred_input, resolve, steering_weights
from .robust import lyapunov_redesign, robust_parameters


@dataclass
class ControllerConfig:
    """Tuning of the controller. Angles in radians, speeds in m/s.

    Attributes:
        speed: η2ref [m/s], a constant, or a profile ``[[t0, v0], [t1, v1], …]`` (piecewise
            linear in time [s]); in position mode its magnitude is the cruise speed.
        target_eta: when set, position mode: stop at this arc length η1 [m].
        transversal_poles: the two poles of every ξ chain [1/s] (PF1); three poles add
            integral action on ξ (:mod:`pathfollow.control.loops`).
        tangential_poles: the two poles of the PI speed loop [1/s] (PF2).
        stop_gain: k_stop [1/s] of the brake onto a target or an open path's end.
        rho: damping ρ of the dynamic extension (eq. 8), <= 0 [1/s].
        weights: W of eq. (30): its diagonal (N + δb + δs,) or the full matrix.
        joint_intervals: (N, 2) preferred joint intervals of eq. (31) [rad]; rows left None
            take the arm's limits.
        input_limits: u_max of eq. (31) per arm input (u_min = −u_max); default the
            actuator's limits.
        posture_damping: optional −k_d q̇ added to r(x) per joint (0 = the paper's eq. 31).
        damping_threshold: ε, the damped inverse acts when λ_min(βW⁻¹βᵀ) < ε².
        robust_bound: ϱ of the Lyapunov-redesign term on the transversal loop [m/s²]
            (0 = off; :mod:`pathfollow.control.robust`).
        boundary_layer: ε_b of that term, where it turns from unit vector to linear.
        approach_speed: when > 0, the speed [m/s] at which the output closes in on a path it
            is far from (:mod:`pathfollow.control.loops`); 0 = the linear loop everywhere.
    """

    speed: float | list = 0.1
    target_eta: float | None = None
    transversal_poles: tuple[float, ...] = (-2.0, -3.0)
    tangential_poles: tuple[float, float] = (-2.0, -3.0)
    stop_gain: float = 0.5
    rho: float = -10.0
    weights: npt.ArrayLike | None = None
    joint_intervals: list | None = None
    input_limits: npt.ArrayLike | None = None
    posture_damping: npt.ArrayLike | None = None
    damping_threshold: float = 1e-3
    robust_bound: float = 0.0
    boundary_layer: float = 0.01
    approach_speed: float = 0.0


#: What the robot reports each step: q [rad], q̇ [rad/s], base pose (x, y, θ) [m, rad] and
#: the steering angles ψ [rad] (empty unless car-like); the same record as the robot state.
Measurement = RobotState


class Command:
    """One step's output: what to send, and the diagnostics of the step.

    ``u_m`` goes to the arm, ``gamma_b`` to the base as its velocity command, ``gamma_s`` to
    the steering; ``u`` = (u_m, u_b, γ_s) is eq. (33)'s input. From :meth:`Controller.step`,
    ``gamma_b`` is the dynamic-extension state (eq. 8) half a period ahead, so that held over
    the period it equals the mean of the ramp eq. (8) asks for (the hold's error in the base
    velocity drops from O(dt) to O(dt²)).

    Diagnostics: ``lam`` (λ*), ``eta`` [m], ``eta_dot`` [m/s], ``xi`` [m], ``xi_dot`` [m/s],
    ``v`` (the outer loops' v), ``eta_ref`` [m/s], ``sigma_min_beta``, ``in_tube``,
    ``tube_margin`` (1 − κξ for the Frenet frame); ``diagnostics`` is the flat array behind
    them (layout: :func:`diag_layout`).
    """

    __slots__ = ("_db", "_lay", "_n", "diagnostics", "gamma_b", "u")

    def __init__(self, u, gamma_b, diagnostics, layout, n, db):
        self.u, self.gamma_b, self.diagnostics = u, gamma_b, diagnostics
        self._lay, self._n, self._db = layout, n, db

    def _get(self, name: str) -> np.ndarray:
        return self.diagnostics[self._lay[name]]

    @property
    def u_m(self) -> np.ndarray:
        return self.u[: self._n]

    @property
    def gamma_s(self) -> np.ndarray:
        return self.u[self._n + self._db :]

    @property
    def v(self) -> np.ndarray:
        return self._get("v")

    @property
    def xi(self) -> np.ndarray:
        return self._get("xi")

    @property
    def xi_dot(self) -> np.ndarray:
        return self._get("xi_dot")

    @property
    def lam(self) -> float:
        return float(self.diagnostics[0])

    @property
    def eta(self) -> float:
        return float(self.diagnostics[1])

    @property
    def eta_dot(self) -> float:
        return float(self.diagnostics[2])

    @property
    def eta_ref(self) -> float:
        return float(self._get("eta_ref")[0])

    @property
    def sigma_min_beta(self) -> float:
        return float(self._get("sigma_min")[0])

    @property
    def in_tube(self) -> bool:
        return bool(self._get("in_tube")[0] > 0.5)

    @property
    def tube_margin(self) -> float:
        return float(self._get("tube_margin")[0])

    def __repr__(self) -> str:
        return (
            f"Command(u={np.array2string(self.u, precision=4)}, "
            f"gamma_b={np.array2string(self.gamma_b, precision=4)}, eta={self.eta:.4f}, "
            f"xi={np.array2string(self.xi, precision=5)}, in_tube={self.in_tube})"
        )


class MeasurementError(PathfollowError):
    """A measurement or a step length the controller cannot use; its state is unchanged."""


_F64 = np.dtype(np.float64)
_FIELDS = ("q", "dq", "base", "psi")
_FIELD_MEANING = {
    "q": "{n} joint positions [rad]",
    "dq": "{n} joint rates [rad/s]",
    "base": "the base pose (x [m], y [m], θ [rad])",
    "psi": "{n} steering angle(s) [rad] (none for a {base} base)",
}


def diag_layout(p: int) -> dict[str, slice]:
    m = p - 1
    sizes = [("lam", 1), ("eta", 1), ("eta_dot", 1), ("xi", m), ("xi_dot", m), ("v", p),
             ("sigma_min", 1), ("in_tube", 1), ("tube_margin", 1), ("eta_ref", 1),
             ("integral_rate", 1), ("mu2", 1), ("y", p), ("ydot", p), ("alpha", p),
             ("integral_next", 1), ("sigma_min_base", 1), ("xi_integral", m)]  # fmt: skip
    out, start = {}, 0
    for name, size in sizes:
        out[name] = slice(start, start + size)
        start += size
    out["size"] = slice(start, start)
    return out


class Controller:
    """Path-following controller for ``robot`` on ``path`` (paper Sec. 4)."""

    def __init__(self, robot: MobileManipulator, path: Path, config: ControllerConfig):
        if path.dim != robot.p:
            raise ScenarioError(
                f"path.waypoints: have {path.dim} coordinates but robot.output_dim is {robot.p}"
            )
        self.robot, self.path, self.config = robot, path, config
        n, ni = robot.n, robot.n_inputs
        self.k0, self.k1, self.k2 = transversal_gains(config.transversal_poles,
                                                      "transversal_poles")  # fmt: skip
        ki, kp = gains_from_poles(config.tangential_poles, "tangential_poles")
        self.kp, self.ki = kp, ki
        if not config.rho <= 0.0:
            raise ScenarioError(f"rho: got {config.rho}; the damping of eq. (8) must be <= 0")
        if not (math.isfinite(config.approach_speed) and config.approach_speed >= 0.0):
            raise ScenarioError(
                f"controller.approach_speed: got {config.approach_speed}; expected a speed >= 0 "
                "[m/s] (0: the linear loop everywhere)"
            )
        _scalar(config.stop_gain, "stop_gain", "a positive gain [1/s]", lambda v: v > 0)
        _scalar(config.damping_threshold, "damping_threshold", "a positive ε", lambda v: v > 0)
        _scalar(config.boundary_layer, "boundary_layer", "a positive ε_b", lambda v: v > 0)
        _scalar(config.robust_bound, "robust_bound", "a bound >= 0 [m/s²]", lambda v: v >= 0)
        if config.target_eta is not None:
            _scalar(config.target_eta, "target_eta", "a finite arc length [m]", lambda v: True)
        self._profile = np.vstack(_speed_profile(config.speed))  # rows: t [s], η2ref [m/s]
        self._w_inv = np.linalg.inv(_weights(config.weights, ni))
        self._q_min, self._q_max = _intervals(config.joint_intervals, robot)
        lim = robot.arm.actuator.limit if config.input_limits is None else config.input_limits
        self._u_max = _vector(lim, n, "input_limits", positive=True)
        self._u_min = -self._u_max
        if config.posture_damping is None:
            self._kd = _default_posture_damping(robot, self._q_min, self._q_max, self._u_max)
        else:
            self._kd = _vector(config.posture_damping, n, "posture_damping", nonneg=True)
        # rows: q_min, q_max, u_min, u_max, k_d (eq. 31)
        self._limits = np.vstack((self._q_min, self._q_max, self._u_min, self._u_max, self._kd))
        if config.target_eta is not None:
            target, mode = float(config.target_eta), 1
            if not path.closed and not 0.0 <= target <= path.length:
                raise ScenarioError(
                    f"target_eta: got {target:g}; on an open path the arc length η1 runs from "
                    f"0 to its length, {path.length:.4g} m"
                )
        elif not path.closed:
            target, mode = path.length, 2
        else:
            target, mode = 0.0, 0
        base = robot.base
        self._par = np.array([config.rho, self.k1, self.k2, kp, ki, target, mode,
                              config.stop_gain, config.damping_threshold**2,
                              base.steering_limit, base.steering_rate_limit,
                              *robust_parameters(config.robust_bound, config.boundary_layer,
                                                 self.k1, self.k2, self.k0),
                              self.k0, config.approach_speed,
                              path.length if path.closed and mode == 1 else 0.0])  # fmt: skip
        self._chart_args = path.kernel_args()
        self._layout = diag_layout(robot.p)
        self._u = np.empty(ni)
        self._diag = np.empty(self._layout["size"].start)
        self._gamma_out = np.empty((2, robot.base.delta_b))
        self._ext = np.array([1.0, 0.0, 1.0, 0.0, -1.0])
        self._no_xi_integral = np.zeros(robot.p - 1)
        self._no_extension = np.array([1.0, 0.0, 1.0, 0.0, 0.0])
        self._i_next = self._layout["integral_next"].start
        self._sizes = ((n,), (3,), (robot.base.delta_s,))  # q and dq, base pose, ψ
        self._finite = True
        self._xi_int_next = self._layout["xi_integral"]
        self.reset()

    # ------------------------------------------------------------------ state

    def reset(self, gamma_b: npt.ArrayLike | None = None, t: float = 0.0) -> None:
        """Forget the warm start; set γ_b (default zero), the integrals to 0 and the time."""
        db = self.robot.base.delta_b
        self.gamma_b = np.zeros(db) if gamma_b is None else _vector(gamma_b, db, "gamma_b")
        self.integral = 0.0
        self.xi_integral = np.zeros(self.robot.p - 1)
        self.t = float(t)
        self.lam: float | None = None

    def step(self, measurement: Measurement, dt: float) -> Command:
        """One control step of length dt [s]: compute u, then advance the controller's state
        (γ_b by eq. 8 with u_b held, exactly; the integrals; the warm start; the time).

        Raises:
            MeasurementError: a measurement of the wrong shape or type, or not finite; dt not
                a positive finite number. The controller's state is then left as it was.
        """
        m, f64, (sq, sb, sp) = measurement, _F64, self._sizes
        try:  # the fast path: float64 vectors of the robot's sizes (checked in ~0.3 µs)
            fits = (
                m.q.dtype == f64 and m.dq.dtype == f64 and m.base.dtype == f64
                and m.psi.dtype == f64 and m.q.shape == sq and m.dq.shape == sq
                and m.base.shape == sb and m.psi.shape == sp and self.lam is not None
            )  # fmt: skip
        except AttributeError:  # not arrays (lists, say), or not a measurement at all
            fits = False
        if not fits:
            measurement = self._checked(measurement)
        extension = self._extension(dt)
        try:
            diag = self.evaluate_raw(
                measurement,
                self.gamma_b,
                self.integral,
                self.t,
                self.lam,
                extension,
                self.xi_integral,
            )
        except np.linalg.LinAlgError:  # a non-finite measurement reached the mass matrix
            diag = None
        if diag is None or not self._finite:
            raise self._not_finite(measurement)
        out = self._gamma_out
        command = Command(self._u.copy(), out[0].copy(), diag.copy(), self._layout,
                          self.robot.n, self.robot.base.delta_b)  # fmt: skip
        self.gamma_b = out[1].copy()
        self.integral = float(diag[self._i_next])
        if self.k0:
            self.xi_integral = diag[self._xi_int_next].copy()
        self.t += dt
        self.lam = float(diag[0])
        return command

    def _extension(self, dt: float) -> np.ndarray:
        """[a, b] for τ = dt/2 and τ = dt, with γ_b(t + τ) = a γ_b(t) + b u_b the exact solution
        of eq. (8) for u_b held; then dt."""
        if self._ext[4] != dt:
            number = not isinstance(dt, bool) and isinstance(dt, int | float | np.floating)
            if not (number and math.isfinite(dt) and dt > 0.0):
                raise MeasurementError(f"dt: got {dt!r}; expected the step's length [s] > 0")
            rho = self.config.rho
            for i, tau in enumerate((0.5 * dt, dt)):
                decay = math.exp(rho * tau)
                self._ext[2 * i] = decay
                self._ext[2 * i + 1] = (decay - 1.0) / rho if rho != 0.0 else tau
            self._ext[4] = dt
        return self._ext

    def evaluate(
        self,
        state: RobotState,
        gamma_b: np.ndarray,
        integral: float,
        t: float,
        guess: float | None,
        xi_integral: np.ndarray | None = None,
    ) -> Command:
        """The control law at one state, without touching the controller's own state.

        Raises:
            MeasurementError: a state of the wrong shape or not finite.
        """
        state = self._checked(state, "state")
        gamma_b = _vector(gamma_b, self.robot.base.delta_b, "gamma_b")
        if xi_integral is not None:
            xi_integral = _vector(xi_integral, self.robot.p - 1, "xi_integral")
        diag = self.evaluate_raw(state, gamma_b, integral, t, guess, None, xi_integral)
        return Command(self._u.copy(), np.array(gamma_b, dtype=float), diag.copy(),
                       self._layout, self.robot.n, self.robot.base.delta_b)  # fmt: skip

    def _checked(self, m: Measurement, what: str = "measurement") -> Measurement:
        """``m`` as contiguous float64 vectors of the robot's sizes, all finite (a copy), or a
        :class:`MeasurementError` naming the field. The step's fast path skips this while
        the fields already are such vectors; their finiteness is then checked by the
        kernel, at no cost (its inputs all reach u)."""
        try:
            q, dq, base, psi = m.q, m.dq, m.base, m.psi
        except AttributeError:
            raise MeasurementError(
                f"{what}: got {type(m).__name__}; expected Measurement(q, dq, base, psi)"
            ) from None
        sizes = (self._sizes[0], *self._sizes)
        fields = []
        for name, value, size in zip(_FIELDS, (q, dq, base, psi), sizes, strict=True):
            meaning = _FIELD_MEANING[name].format(n=size[0], base=self.robot.base.kind)
            try:
                if np.iscomplexobj(value) or isinstance(value, str | bytes):
                    raise TypeError
                arr = np.ascontiguousarray(value, dtype=float)
            except (TypeError, ValueError):
                raise MeasurementError(
                    f"{what}.{name}: got {shown(value)}; expected {meaning}"
                ) from None
            if arr.shape != size:
                raise MeasurementError(f"{what}.{name}: got shape {arr.shape}; expected {meaning}")
            fields.append(arr)
        checked = RobotState(*fields)
        self._check_finite(checked, what)
        return checked

    def _check_finite(self, m: Measurement, what: str = "measurement") -> None:
        for name in _FIELDS:
            value = getattr(m, name)
            if not np.all(np.isfinite(value)):
                raise MeasurementError(
                    f"{what}.{name}: got {shown(value)}; every entry must be finite"
                )

    def _not_finite(self, m: Measurement) -> MeasurementError:
        self._check_finite(m)  # names the field if the measurement is at fault
        return MeasurementError(
            "measurement: the control law is not finite at this state (q, dq, base, psi = "
            f"{shown(m.q)}, {shown(m.dq)}, {shown(m.base)}, {shown(m.psi)})"
        )

    def evaluate_raw(
        self, state, gamma_b, integral, t, guess, extension=None, xi_integral=None
    ) -> np.ndarray:
        """The control law into ``self._u`` and the flat diagnostics array (see diag_layout).

        ``integral`` is the speed loop's ∫(η2 − η2ref), ``xi_integral`` the ∫ξ1 of the
        transversal chains (zeros if None; used with three transversal poles). With
        ``extension`` (from :meth:`_extension`), also the controller's next states:
        ``self._gamma_out`` rows (γ_b to send, γ_b after the step), the integrals in the
        diagnostics.
        """
        if xi_integral is None:
            xi_integral = self._no_xi_integral
        if guess is None:
            guess = self.path.project(self.robot.output(state))
        terms = self.robot.terms(state)
        self._finite = control_kernel(
            *self._chart_args, *terms, state.q, state.psi, gamma_b, float(integral), xi_integral,
            float(t), float(guess),
            self._par, self._profile, self._limits, self._w_inv,
            self._no_extension if extension is None else extension,
            self._u, self._diag, self._gamma_out,
        )  # fmt: skip
        return self._diag

    @property
    def layout(self) -> dict[str, slice]:
        return self._layout


@nb.njit(cache=True)
def control_kernel(
    px, pc, parc, pper, pmode, pnx, pnc,
    h, rot, axis, J, jdq, mass, nle, gain, damping, dq, mount_R, mount_t, base, S, dS,
    q, psi, gamma_b, integral, xi_int, t, guess,
    par, profile, limits, w_inv, ext, u, diag, gamma_out,
):  # fmt: skip
    """One evaluation of the control law; writes u (eq. 33), the diagnostics, and the
    controller's states after ext[4] seconds: γ_b to send (half a period ahead) and γ_b next
    into ``gamma_out``, the integrals into the diagnostics."""
    rho, k1, k2, kp, ki = par[0], par[1], par[2], par[3], par[4]
    target, has_target, k_stop, eps2 = par[5], int(par[6]), par[7], par[8]
    p = pc.shape[2]
    m = p - 1
    ni = u.shape[0]
    y = np.empty(p)
    yd = np.empty(p)
    a = np.empty(p)
    B = np.empty((p, ni))
    output_kinematics(
        h, rot, axis, J, jdq, mass, nle, gain, damping, dq, mount_R, mount_t, base, S, dS,
        gamma_b, rho, y, yd, a, B,
    )  # fmt: skip
    ch = np.empty(3 + 2 * m + p * p + p + 2)
    chart_kernel(px, pc, parc, pper, pmode, pnx, pnc, y, yd, guess, ch)
    jac = ch[3 + 2 * m : 3 + 2 * m + p * p].reshape((p, p))
    drift = ch[3 + 2 * m + p * p : 3 + 2 * m + p * p + p]
    alpha, beta = alpha_beta(jac, drift, a, B)

    eta, eta_dot = ch[1], ch[2]
    ref, ref_dot = tangential_reference(
        t, eta, eta_dot, profile[0], profile[1], target, has_target, k_stop, par[18]
    )
    err = eta_dot - ref
    v = np.empty(p)
    v[0] = ref_dot - kp * err - ki * integral
    hold = transversal_loop(xi_int, ch[3 : 3 + m], ch[3 + m : 3 + 2 * m], par[16], k1, k2,
                               par[17], v[1:])  # fmt: skip
    if par[11] > 0.0:
        lyapunov_redesign(xi_int, ch[3 : 3 + m], ch[3 + m : 3 + 2 * m], par[11:16], v[1:])

    r = np.empty(ni)
    steer = par[9:11]
    preferred_input(q, dq, limits[0], limits[1], limits[2], limits[3], limits[4], psi, steer, r)
    if psi.shape[0] > 0:
        w_inv = steering_weights(w_inv, psi, steer[0])
    sigma_min, mu2 = resolve(beta, alpha, v, r, w_inv, eps2, u)
    sigma_base = base_sigma_min(beta, q.shape[0])

    diag[0] = ch[0]
    diag[1] = eta
    diag[2] = eta_dot
    for j in range(2 * m):
        diag[3 + j] = ch[3 + j]
    o = 3 + 2 * m
    for j in range(p):
        diag[o + j] = v[j]
    o += p
    diag[o] = sigma_min
    diag[o + 1] = ch[3 + 2 * m + p * p + p]
    diag[o + 2] = ch[3 + 2 * m + p * p + p + 1]
    diag[o + 3] = ref
    diag[o + 4] = err
    diag[o + 5] = mu2
    o += 6
    for j in range(p):
        diag[o + j] = y[j]
        diag[o + p + j] = yd[j]
        diag[o + 2 * p + j] = alpha[j]
    diag[o + 3 * p] = integral + ext[4] * err
    diag[o + 3 * p + 1] = sigma_base
    for j in range(m):
        diag[o + 3 * p + 2 + j] = xi_int[j] + (0.0 if hold else ext[4] * ch[3 + j])
    n = q.shape[0]
    for j in range(gamma_b.shape[0]):
        gamma_out[0, j] = ext[0] * gamma_b[j] + ext[1] * u[n + j]
        gamma_out[1, j] = ext[2] * gamma_b[j] + ext[3] * u[n + j]
    finite = np.isfinite(eta) and np.isfinite(eta_dot)
    for j in range(ni):
        finite = finite and np.isfinite(u[j])
    return finite


def _default_posture_damping(robot, q_min, q_max, u_max) -> np.ndarray:
    """Critical damping of eq. (31)'s pull toward the preferred posture, for torque inputs.

    With torque inputs and no joint friction, eq. (31) alone acts in the null space as an
    undamped spring of stiffness k = 2 u_max / (q_max − q_min) (the paper's reference [9]
    relies on viscous friction); k_d = 2 √(k M_ii) at the middle posture damps it. Voltage
    inputs are damped by the motors' back-EMF already: 0 there.
    """
    act = robot.arm.actuator
    if act.unit != "N·m":
        return np.zeros(robot.n)
    import pinocchio as pin

    arm = robot.arm
    mass = pin.crba(arm.model, arm.model.createData(), 0.5 * (q_min + q_max))
    stiffness = 2.0 * u_max / (q_max - q_min)
    return 2.0 * np.sqrt(stiffness * np.diag(mass))


def _speed_profile(speed) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(speed, int | float | np.floating | np.integer) and not isinstance(speed, bool):
        value = float(speed)
        if not math.isfinite(value):
            raise ScenarioError(f"controller.speed: got {speed!r}; expected a finite speed [m/s]")
        return np.array([0.0]), np.array([value])
    arr = _array(speed, "controller.speed")
    if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 1:
        raise ScenarioError(
            f"controller.speed: got {shown(speed)}; expected a speed [m/s] or [[t, v], ...] rows"
        )
    if np.any(np.diff(arr[:, 0]) <= 0.0):
        raise ScenarioError(
            f"controller.speed: got times {shown(arr[:, 0])}; profile times must increase strictly"
        )
    return arr[:, 0].copy(), arr[:, 1].copy()


def _weights(weights, n: int) -> np.ndarray:
    if weights is None:
        return np.eye(n)
    W = _array(weights, "W")
    if W.ndim == 1:
        if W.shape != (n,):
            raise ScenarioError(
                f"W: got {W.size} numbers; expected {n} (the diagonal of W: one weight per "
                f"input u = (u_m, u_b, γ_s)) or a {n}×{n} matrix"
            )
        bad = np.flatnonzero(~(W > 0.0))
        if len(bad):
            i = int(bad[0])
            raise ScenarioError(f"W[{i}]: got {float(W[i])}; every weight must be positive")
        W = np.diag(W)
    if W.shape != (n, n):
        raise ScenarioError(
            f"W: got a {'×'.join(str(d) for d in W.shape)} array; expected {n} numbers (the "
            f"diagonal) or a {n}×{n} matrix"
        )
    if not np.allclose(W, W.T) or np.linalg.eigvalsh(0.5 * (W + W.T))[0] <= 0.0:
        raise ScenarioError("W: the matrix must be symmetric positive definite")
    return W


def _array(value, name: str) -> np.ndarray:
    """``value`` as a finite real array, or a :class:`ScenarioError` naming ``name``."""
    try:
        if np.iscomplexobj(value):
            raise TypeError("complex")
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name}: got {shown(value)}; expected real numbers") from None
    if not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{name}: got {shown(value)}; every entry must be finite")
    return arr


def _scalar(value, name: str, what: str, ok) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ScenarioError(f"{name}: got {value!r}; expected {what}")
    if not (math.isfinite(value) and ok(value)):
        raise ScenarioError(f"{name}: got {float(value)}; expected {what}")


def _intervals(intervals, robot: MobileManipulator) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = robot.arm.lower.copy(), robot.arm.upper.copy()
    if intervals is not None:
        if len(intervals) != robot.n:
            raise ScenarioError(
                f"joint_intervals: got {len(intervals)} rows; the arm has "
                f"{robot.n} joints ({', '.join(robot.arm.joint_names)})"
            )
        for i, row in enumerate(intervals):
            if row is None:
                continue
            a, b = _vector(row, 2, f"joint_intervals[{i}]")
            if not a < b:
                raise ScenarioError(
                    f"joint_intervals[{i}] ({robot.arm.joint_names[i]}): got [{a:g}, {b:g}] rad "
                    f"= [{math.degrees(a):g}, {math.degrees(b):g}]°; need lower < upper"
                )
            low, high = robot.arm.lower[i], robot.arm.upper[i]
            if not low <= 0.5 * (a + b) <= high:
                raise ScenarioError(
                    f"joint_intervals[{i}] ({robot.arm.joint_names[i]}): got [{a:g}, {b:g}] rad; "
                    f"its middle, the preferred angle, is outside the joint's limits "
                    f"[{low:.4g}, {high:.4g}] rad"
                )
            lo[i], hi[i] = a, b
    if not np.all(np.isfinite(lo) & np.isfinite(hi)) or np.any(hi <= lo):
        raise ScenarioError(
            "joint_intervals: the arm's limits are not finite; give an interval for every joint"
        )
    return lo, hi


def _vector(value, n: int, name: str, positive: bool = False, nonneg: bool = False) -> np.ndarray:
    arr = _array(value, name).ravel()
    if arr.shape != (n,):
        raise ScenarioError(f"{name}: got {shown(value)}; expected {n} finite numbers")
    bad = np.flatnonzero(~(arr > 0.0) if positive else ~(arr >= 0.0) if nonneg else arr != arr)
    if len(bad):
        i = int(bad[0])
        what = "positive" if positive else ">= 0"
        raise ScenarioError(f"{name}[{i}]: got {float(arr[i])}; every entry must be {what}")
    return arr
