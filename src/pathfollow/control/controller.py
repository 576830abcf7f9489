"""The path-following controller, as a user calls it: ``command = controller.step(m, dt)``.

One step is the paper's block diagram (Fig. 2), compiled in :mod:`pathfollow.control.step`:
measurement → robot output kinematics (y, ẏ, a, B) → path chart (η1, η2, ξ1, ξ2, Dφ, drift)
→ linearization (α, β) → outer loops (v) → redundancy (u, eq. 33) → command.

:class:`Controller` checks the configuration, builds the records the step reads, and keeps
the :class:`ControllerState`: γ_b of the dynamic extension (eq. 8), the integrals, the
warm-start λ* (which also counts laps) and the time.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from ..compiled import bind
from ..errors import (
    ConfigError,
    PathfollowError,
    float_vector,
    is_duration,
    shown,
    shown_point,
)
from ..layout import size as record_size
from ..layout import slices
from ..linalg import subtract_symmetric_product
from ..path import Path
from ..path.path import MAX_COORDINATE
from ..robot.arm import joints_view
from ..robot.model import MobileManipulator, RobotState, world_from_base
from ..settings import MAX_MAGNITUDE, expected, is_number, setting
from .constrained import check_work, constrained_work
from .limits import LimitsConfig, hard_limits, limit_names, needs_holding
from .loops import (
    CRUISE,
    STOP_AT_END,
    STOP_AT_TARGET,
    Reference,
    gains_from_poles,
    transversal_gains,
)
from .obstacles import (
    Obstacle,
    obstacle_data,
    obstacle_work,
    pair_names,
    path_blocked,
    robot_distances,
)
from .reach import HEIGHT_MARGIN, HeightStops, height_stops, nearest_reach
from .redundancy import CARRY_SPEED_RATIO, Limits, default_carry_rate
from .robust import robust_parameters
from .step import (
    DIAGNOSTICS,
    FINITE,
    LIMITED,
    NOT_FINITE,
    Gains,
    StateArrays,
    control_law,
    limited_law,
    make_plan,
    obstacle_stage,
    step_work,
    variant,
)
from .tracking import FOLLOW_PATH, REFERENCES, TRACK_TRAJECTORY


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
        weights: W of eq. (30): its diagonal (N + δb + δs,), the full matrix, "identity",
            or "inertia" (the arm's block M(q)⁻¹ at every step, scaled; the base's the
            identity: :func:`~pathfollow.control.redundancy.inertia_weights`), or a table
            {"arm": one of those names or None, "base": the base's diagonal}; None:
            "inertia" for torque inputs, the identity for voltage inputs (the paper's).
        joint_intervals: (N, 2) preferred joint intervals of eq. (31) [rad]; rows left None
            take the arm's limits.
        input_limits: u_max of eq. (31) per arm input (u_min = −u_max); default the
            actuator's limits.
        posture_damping: optional −k_d q̇ added to r(x) per joint (0 = the paper's eq. 31).
        carry_rate: c [1/s] of the base's entries of r(x), which keep the tool near its place
            in the base frame at the preferred posture
            (:func:`~pathfollow.control.redundancy.carry`); 0: eq. (32)'s zero. None (the
            default): ``redundancy.CARRY_RATE`` (0.5) on a car-like base, 0 on the others.
        damping_threshold: ε, the damped inverse acts when λ_min(βW⁻¹βᵀ) < ε².
        robust_bound: ϱ of the Lyapunov-redesign term on the transversal loop [m/s²]
            (0 = off; :mod:`pathfollow.control.robust`).
        boundary_layer: ε_b of that term, where it turns from unit vector to linear.
        approach_speed: when > 0, the speed [m/s] at which the output closes in on a path it
            is far from (:mod:`pathfollow.control.loops`); 0 = the linear loop everywhere.
        posture: where no joint interval is given, centre eq. (31)'s intervals on the model's
            reference posture ("reference", example-robot-data's SRDF state; the middle of
            the limits for a model without one) or on the middle of the limits ("middle").
        reference: "path" (path following) or "trajectory" (track the point σ(s(t)) on a
            clock, s = ∫η2ref dt, with the same gains: :mod:`pathfollow.control.tracking`).
        clearance, link_radius, base_height: the obstacles' barriers (the distance kept, the
            arm's capsules, the base's prism: :mod:`pathfollow.control.obstacles`) [m].
        limits: the hard limits the step keeps (:class:`~pathfollow.control.limits.LimitsConfig`;
            scenario table ``[limits]``).
    """

    speed: float | list = setting(
        0.1, "speed", "η2ref [m/s], or a profile [[t, v], ...] over time [s, m/s]"
    )
    target_eta: float | None = setting(
        None, "number", "position mode: stop at this arc length η1 [m]"
    )
    transversal_poles: tuple[float, ...] = setting(
        (-4.0, -5.0), "numbers", "two negative poles of each ξ chain [1/s]; three add ∫ξ action"
    )
    tangential_poles: tuple[float, float] = setting(
        (-2.0, -3.0), "numbers", "two negative poles of the PI speed loop [1/s]"
    )
    stop_gain: float = setting(
        0.5, "positive", "gain of the brake onto a target or an open end [1/s]"
    )
    rho: float = setting(-10.0, "number", "damping ρ <= 0 of the dynamic extension, eq. (8) [1/s]")
    weights: npt.ArrayLike | str | None = setting(
        None, "weights",
        'weights of eq. (30): "inertia", "identity", diagonal, full matrix, or {arm, base}',
        key="W",
    )  # fmt: skip
    joint_intervals: list | None = setting(
        None, "intervals", "preferred interval per joint name [°], eq. (31)",
        key="joint_intervals_deg",
    )  # fmt: skip
    input_limits: npt.ArrayLike | None = setting(
        None, "positives", "u_max per arm input for eq. (31) (default: actuators)"
    )
    posture_damping: npt.ArrayLike | None = setting(
        None, "nonnegs", "extra −k_d q̇ in r(x) per joint (default 0)"
    )
    carry_rate: float | None = setting(
        None, "nonneg", "c [1/s] at which the base brings the tool back to its place in the "
        "base frame at the preferred posture (r(x)'s base entries; 0: eq. 32's zero; default "
        "0.5 on a car-like base, 0 on the others)",
    )  # fmt: skip
    damping_threshold: float = setting(1e-3, "positive", "ε of the damped inverse of βW⁻¹βᵀ")
    robust_bound: float = setting(0.0, "nonneg", "ϱ of the Lyapunov-redesign term [m/s²] (0 = off)")
    boundary_layer: float = setting(0.01, "positive", "ε_b of the Lyapunov-redesign term")
    approach_speed: float = setting(
        0.0, "nonneg", "closing speed onto a far path [m/s] (0 = linear)"
    )
    posture: str = setting(
        "reference", "string", "eq. (31)'s preferred posture where joint_intervals_deg gives "
        "none: 'reference' (the model's reference posture, else the middle of the limits) or "
        "'middle' (of the limits)",
    )  # fmt: skip
    reference: str = setting(
        "path", "string", "'path': follow the path (η2 tracks the speed; no clock on where the "
        "output is); 'trajectory': track the timed point σ(s(t)), s = ∫η2ref dt, with the same "
        "gains (the alternative path following is measured against)",
    )  # fmt: skip
    clearance: float = setting(
        0.05, "nonneg", "the distance every part of the robot keeps from an obstacle [m]"
    )
    link_radius: float = setting(
        0.05, "positive", "radius of the capsules round the arm's links, for obstacles [m]"
    )
    base_height: float = setting(0.4, "positive", "height of the base's prism, for obstacles [m]")
    limits: LimitsConfig = field(default_factory=LimitsConfig)

    def __post_init__(self) -> None:
        """The checks that need no robot and no path (the rest: :class:`Controller`)."""
        if self.reference not in REFERENCES:
            valid = ", ".join(map(repr, REFERENCES))
            raise ConfigError("reference", self.reference, f"valid references are {valid}")
        if self.posture not in POSTURES:
            raise ConfigError("posture", self.posture, f"valid postures are {', '.join(POSTURES)}")
        if not (is_number(self.rho) and self.rho <= 0.0):
            raise ConfigError("rho", self.rho, expected("the damping of eq. (8) must be <= 0",
                                                        self.rho))  # fmt: skip
        if not (is_number(self.approach_speed) and self.approach_speed >= 0.0):
            raise ConfigError(
                "approach_speed",
                self.approach_speed,
                expected("expected a speed >= 0 [m/s] (0: the linear loop everywhere)",
                         self.approach_speed),
            )  # fmt: skip
        _scalar(self.stop_gain, "stop_gain", "a positive gain [1/s]", lambda v: v > 0)
        _scalar(self.damping_threshold, "damping_threshold", "a positive ε", lambda v: v > 0)
        _scalar(self.boundary_layer, "boundary_layer", "a positive ε_b", lambda v: v > 0)
        _scalar(self.robust_bound, "robust_bound", "a bound >= 0 [m/s²]", lambda v: v >= 0)
        _scalar(self.clearance, "clearance", "a distance >= 0 [m]", lambda v: v >= 0)
        _scalar(self.link_radius, "link_radius", "a positive radius [m]", lambda v: v > 0)
        _scalar(self.base_height, "base_height", "a positive height [m]", lambda v: v > 0)
        if self.target_eta is not None:
            _scalar(self.target_eta, "target_eta", "a finite arc length [m]", lambda v: True)


#: W by name (:attr:`ControllerConfig.weights`)
WEIGHT_NAMES = ("inertia", "identity")
#: eq. (31)'s preferred posture by default (:attr:`ControllerConfig.posture`)
POSTURES = ("reference", "middle")
#: a middle posture this badly conditioned (σ_min / σ_max of the tool's position Jacobian) is
#: not preferred: "reference" then takes the best-conditioned posture near it
SINGULAR_POSTURE = 0.2
#: nor is one the arm holds against gravity only with more than this share of a joint's
#: effort bound (the rest is for moving): "reference" then takes one it holds with less (below
#: the holding rows' share, limits.HOLDING_ROWS_SHARE, which keeps the arm where it holds)
HOLDING_SHARE = 0.8
#: with obstacles and no ``[limits] base_speed`` / ``base_acceleration`` given, the base's
#: speeds and accelerations are bounded by these ([m/s or m/s², rad/s or rad/s²] for its
#: linear and yaw inputs; a Husky's and a TIAGo base's order): an unbounded base lets a
#: barrier ask it for any acceleration, which the QP, the base being cheap in W, grants
OBSTACLE_BASE_SPEED = (1.0, 1.5)
OBSTACLE_BASE_ACCELERATION = (1.0, 2.0)
#: a path whose spline strays from the straight line between two waypoints by more than this
#: share of their distance (and :data:`OVERSHOOT_DISTANCE`) is named in the run's notes
#: (:meth:`~pathfollow.path.path.Path.overshoot`: the built-in and zoo paths stray by at most
#: 0.12 of a segment, a square through its four corners by 0.21, a six-waypoint raster by 1.9)
OVERSHOOT_SHARE = 0.25
OVERSHOOT_DISTANCE = 1e-3  # [m]
#: the velocity rows' correction for what the last period's prediction missed is at most
#: this share of the joint's velocity limit (a measurement that jumps is not a drift)
DRIFT_SHARE = 0.1


#: What the robot reports each step: q [rad], q̇ [rad/s], base pose (x, y, θ) [m, rad] and
#: the steering angles ψ [rad] (empty unless car-like); the same record as the robot state.
Measurement = RobotState


class ControllerState:
    """The controller's own state, advanced by each :meth:`Controller.step` (in place, by the
    compiled step: the numbers live in :attr:`arrays`, a :class:`StateArrays`).

    Attributes:
        gamma_b: γ_b, the base velocity inputs as states of the dynamic extension (eq. 8).
        speed_integral: ∫(η2 − η2ref) dt of the speed loop (PF2) [m].
        xi_integral: ∫ξ1 dt of the transversal chains (three transversal poles) [m·s].
        t: the time [s] (the speed profile's clock).
        s_ref: with reference "trajectory", the tracked point's arc length s(t) [m] (set from
            the closest point at the first step).
        lam: λ*, the warm start of the projection [m]; None before the first step (then the
            search is global). It grows lap after lap on a closed path.

    Reading ``gamma_b`` or ``xi_integral`` gives a copy.
    """

    __slots__ = ("arrays",)

    def __init__(
        self, gamma_b: npt.ArrayLike, speed_integral: float = 0.0,
        xi_integral: npt.ArrayLike = (), t: float = 0.0, lam: float | None = None,
    ):  # fmt: skip
        self.arrays = StateArrays(
            np.array(gamma_b, dtype=float).ravel(), np.array(xi_integral, dtype=float).ravel(),
            np.array([speed_integral], dtype=float), np.array([t], dtype=float),
            np.array([np.nan if lam is None else lam], dtype=float), np.zeros(1),
            np.full(1, np.nan), np.zeros(1), np.full(1, np.nan), np.full(1, -1.0),
        )  # fmt: skip

    @property
    def gamma_b(self) -> np.ndarray:
        return self.arrays.gamma_b.copy()

    @gamma_b.setter
    def gamma_b(self, value: npt.ArrayLike) -> None:
        self.arrays.gamma_b[:] = value

    @property
    def xi_integral(self) -> np.ndarray:
        return self.arrays.xi_integral.copy()

    @xi_integral.setter
    def xi_integral(self, value: npt.ArrayLike) -> None:
        self.arrays.xi_integral[:] = value

    @property
    def speed_integral(self) -> float:
        return float(self.arrays.speed_integral[0])

    @speed_integral.setter
    def speed_integral(self, value: float) -> None:
        self.arrays.speed_integral[0] = value

    @property
    def t(self) -> float:
        return float(self.arrays.t[0])

    @t.setter
    def t(self, value: float) -> None:
        self.arrays.t[0] = value

    @property
    def s_ref(self) -> float:
        return float(self.arrays.s_ref[0])

    @s_ref.setter
    def s_ref(self, value: float) -> None:
        self.arrays.s_ref[0] = value
        self.arrays.mu_ref[0] = np.nan  # (its spline parameter: found again from the start)

    @property
    def lam(self) -> float | None:
        lam = float(self.arrays.lam[0])
        return None if math.isnan(lam) else lam

    @lam.setter
    def lam(self, value: float | None) -> None:
        self.arrays.lam[0] = np.nan if value is None else value

    def copy(self) -> ControllerState:
        out = ControllerState(self.gamma_b, xi_integral=self.xi_integral)
        for name in StateArrays._fields:  # every number, the tracker's and the hold's too
            getattr(out.arrays, name)[:] = getattr(self.arrays, name)
        return out

    def __repr__(self) -> str:
        return (f"ControllerState(gamma_b={self.gamma_b.tolist()}, speed_integral="
                f"{self.speed_integral:g}, xi_integral={self.xi_integral.tolist()}, t={self.t:g},"
                f" lam={self.lam})")  # fmt: skip


_DIAG_FIELDS = {f.name: f for f in DIAGNOSTICS}


@dataclass(frozen=True)
class CommandLayout:
    """Where each part of a :class:`Command` sits in its flat record: the diagnostics
    (:data:`~pathfollow.control.step.DIAGNOSTICS`), then u, then γ_b to send."""

    fields: dict[str, slice]
    diagnostics: slice
    u: slice
    u_m: slice
    u_b: slice
    gamma_s: slice
    gamma_b: slice

    @classmethod
    def of(cls, p: int, n: int, db: int, ds: int) -> CommandLayout:
        nd = record_size(DIAGNOSTICS, p)
        ni = n + db + ds
        return cls(slices(DIAGNOSTICS, p), slice(0, nd), slice(nd, nd + ni), slice(nd, nd + n),
                   slice(nd + n, nd + n + db), slice(nd + n + db, nd + ni),
                   slice(nd + ni, nd + ni + db))  # fmt: skip


class Command:
    """One step's output: what to send, and the step's diagnostics.

    ``u_m`` goes to the arm, ``gamma_b`` to the base as its velocity command, ``gamma_s`` to
    the steering; ``u`` = (u_m, u_b, γ_s) is eq. (33)'s input. From :meth:`Controller.step`,
    ``gamma_b`` is the dynamic-extension state (eq. 8) half a period ahead, so that held over
    the period it equals the mean of the ramp eq. (8) asks for (the hold's error in the base
    velocity drops from O(dt) to O(dt²)).

    Every field of :data:`pathfollow.control.step.DIAGNOSTICS` is an attribute, in the paper's
    names: ``eta1`` [m], ``eta2`` [m/s], ``xi1`` [m], ``xi2`` [m/s], ``v_eta``, ``v_xi``,
    ``eta2_ref`` [m/s], ``sigma_min_beta``, ``in_tube``, ``tube_margin``, ``lam`` … (one
    number for a field of size 1, an array otherwise); ``diagnostics`` is the flat array.
    """

    __slots__ = ("_layout", "record")

    def __init__(self, record: np.ndarray, layout: CommandLayout):
        self.record, self._layout = record, layout  # one flat copy of the step's output

    @property
    def diagnostics(self) -> np.ndarray:
        return self.record[self._layout.diagnostics]

    @property
    def u(self) -> np.ndarray:
        """(u_m, u_b, γ_s), eq. (33)'s input."""
        return self.record[self._layout.u]

    @property
    def gamma_b(self) -> np.ndarray:
        """The base velocity command [m/s, rad/s] (γ_b half a period ahead, see above)."""
        return self.record[self._layout.gamma_b]

    def __getattr__(self, name: str) -> Any:
        spec = _DIAG_FIELDS.get(name)
        if spec is None:
            raise AttributeError(
                f"Command has no {name!r}; its diagnostics are {', '.join(_DIAG_FIELDS)}"
            )
        value = self.record[self._layout.fields[name]]
        if spec.size != "1":
            return value
        return bool(value[0] > 0.5) if spec.flag else float(value[0])

    def __dir__(self):
        return [*super().__dir__(), *_DIAG_FIELDS]

    @property
    def u_m(self) -> np.ndarray:
        """The arm's inputs (volts or N·m, per the actuator)."""
        return self.record[self._layout.u_m]

    @property
    def u_b(self) -> np.ndarray:
        """u_b, the input of the dynamic extension (eq. 8)."""
        return self.record[self._layout.u_b]

    @property
    def gamma_s(self) -> np.ndarray:
        """The steering rates [rad/s] (car-like bases)."""
        return self.record[self._layout.gamma_s]

    def __repr__(self) -> str:
        return (
            f"Command(u={np.array2string(self.u, precision=4)}, "
            f"gamma_b={np.array2string(self.gamma_b, precision=4)}, eta1={self.eta1:.4f}, "
            f"xi1={np.array2string(self.xi1, precision=5)}, in_tube={self.in_tube})"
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
_LOOSE = (2, 3, 4, 5)  # control_law's arguments that may be views: q, q̇, base, ψ
_LIMITED_LOOSE = (2, 3, 4)  # limited_law's: q, q̇, ψ
_OBSTACLE_LOOSE = (2, 3, 4, 5)  # obstacle_stage's: q, q̇, base, ψ


class SentInputs(NamedTuple):
    """What the last :meth:`Controller.step` sends, as views of the controller's own buffer
    that every step overwrites: for a loop that hands them on before the next step, at no
    cost (a :class:`Command` is the step's copy, to keep)."""

    u_m: np.ndarray  # the arm's inputs (volts or N·m)
    gamma_b: np.ndarray  # the base velocity command [m/s, rad/s]
    gamma_s: np.ndarray  # the steering rates [rad/s]


class Controller:
    """Path-following controller for ``robot`` on ``path`` (paper Sec. 4).

    Attributes:
        state: the :class:`ControllerState` (γ_b, the integrals, the time, the warm start).
        sent: the last step's :class:`SentInputs` (views each step overwrites).
        gains, reference, limits: the records the compiled step reads
            (:class:`~pathfollow.control.step.Gains`, :class:`~pathfollow.control.loops.Reference`,
            :class:`~pathfollow.control.redundancy.Limits`: q_min/q_max are eq. (31)'s
            preferred intervals).
    """

    def __init__(self, robot: MobileManipulator, path: Path, config: ControllerConfig,
                 obstacles: list[Obstacle] | None = None):  # fmt: skip
        for name, value, kind in (("robot", robot, MobileManipulator), ("path", path, Path),
                                  ("config", config, ControllerConfig)):  # fmt: skip
            if not isinstance(value, kind):
                raise ConfigError(name, value, f"expected a {kind.__name__}")
        if path.dim != robot.p:
            raise ConfigError("path", path, f"expected a path in R^{robot.p}, the robot's output "
                              f"dimension p (output_dim): {robot.p} coordinates a waypoint",
                              f"a path in R^{path.dim}")  # fmt: skip
        self.robot, self.path, self.config = robot, path, config
        n, ni = robot.n, robot.n_inputs
        k0, k1, k2 = transversal_gains(config.transversal_poles, "transversal_poles")
        ki, kp = gains_from_poles(config.tangential_poles, "tangential_poles")
        self.gains = Gains(
            float(config.rho), k0, k1, k2, kp, ki, float(config.stop_gain),
            float(config.damping_threshold) ** 2, float(config.approach_speed),
            robust_parameters(config.robust_bound, config.boundary_layer, k1, k2, k0),
        )  # fmt: skip
        self.reference = _reference(config, path)
        lim = robot.arm.actuator.limit if config.input_limits is None else config.input_limits
        u_max = _vector(lim, n, "input_limits", positive=True)
        effort = np.abs(robot.arm.actuator.gain) * u_max  # [N·m or N] at rest
        #: the input bounds the user gave, as efforts at rest (None: the actuators' own)
        self._given_effort = None if config.input_limits is None else effort
        q_min, q_max = _intervals(
            config.joint_intervals, robot, config.posture, effort, config.limits.position_margin
        )
        middle = _middle_inertia(robot, q_min, q_max)
        if _inertia_weighted(config.weights, robot):  # W⁻¹'s arm block M(q) / median M_ii:
            # a joint of typical inertia weighs about what a base input does (W's base block
            # is the identity), as with the constant W = I
            self.gains = self.gains._replace(inertia_weight=1.0 / float(np.median(middle)))
        if config.posture_damping is None:
            kd = _default_posture_damping(robot, middle, q_min, q_max, u_max)
        else:
            kd = _vector(config.posture_damping, n, "posture_damping", nonneg=True)
        base = robot.base
        carry_rate = default_carry_rate(base) if config.carry_rate is None else config.carry_rate
        # h*: where the tool sits in the base frame at the preferred posture
        target = robot.mount.to_base(robot.arm.position(0.5 * (q_min + q_max)))[:2]
        self.limits = Limits(q_min, q_max, -u_max, u_max, kd, float(base.steering_limit),
                             float(base.steering_rate_limit), np.array(target, float),
                             float(carry_rate), CARRY_SPEED_RATIO * float(carry_rate))  # fmt: skip
        arm = robot.arm
        steering = base.delta_s > 0
        limits_config = config.limits
        if obstacles:  # a barrier asks the base for what it can give: bound it by default
            limits_config = dataclasses.replace(
                limits_config,
                base_speed=_given_or(limits_config.base_speed,
                                     _base_bounds(base, OBSTACLE_BASE_SPEED)),
                base_acceleration=_given_or(limits_config.base_acceleration,
                                            _base_bounds(base, OBSTACLE_BASE_ACCELERATION)),
            )  # fmt: skip
        elif base.delta_b and not base.ideal:
            # a real base's speeds and accelerations are bounded (robot.base.BaseKind)
            limits_config = dataclasses.replace(
                limits_config,
                base_speed=_given_or(limits_config.base_speed, list(base.spec.speed)),
                base_acceleration=_given_or(
                    limits_config.base_acceleration, list(base.spec.acceleration)
                ),
            )
        # an arm too weak for its own weight somewhere keeps the holding rows (limits.py)
        holding = config.limits.enabled and needs_holding(arm, effort)
        self.hard_limits = hard_limits(
            limits_config, arm.lower, arm.upper, np.array(arm.model.velocityLimit, float),
            -u_max, u_max, base.delta_b, base.steering_limit if steering else np.inf,
            base.steering_rate_limit if steering else np.inf, arm.joint_names, arm.prismatic,
            np.abs(arm.actuator.gain) if holding else None,
        )  # fmt: skip
        #: the name of each limit row (the diagnostics' ``binding_limit`` indexes it)
        self.limit_names = limit_names(arm.joint_names, base.spec.gamma_names, base.delta_s,
                                       holding)  # fmt: skip
        #: the obstacles the robot keeps ``config.clearance`` from (control/obstacles.py)
        self.obstacles = list(obstacles or [])
        if self.obstacles and not config.limits.enabled:
            raise ConfigError("enabled", False, "obstacles are rows of the limits' QP: they "
                              "need the limits on", "false")  # fmt: skip
        fixed = base.kind == "fixed"
        self.obstacle_data = obstacle_data(
            self.obstacles, config.clearance, self.hard_limits.rate,
            None if fixed else (float(base.footprint[0]), float(base.footprint[1])),
            config.base_height, config.link_radius, arm,
        )  # fmt: skip
        self._obstacle_work = obstacle_work(len(self.obstacles), n, base.delta_b, base.delta_s,
                                            joints_view(arm.data.J),
                                            joints_view(arm.data.dJ))  # fmt: skip
        for j, start, stop in path_blocked(self.obstacle_data, path):
            o = self.obstacles[j]
            raise ConfigError(
                f"obstacles[{j + 1}]",
                o.shape,
                shown_value=f"a {o.shape} at {list(o.center)}",
                requirement=f"the path itself runs through its keep-out (the clearance "
                f"{config.clearance:g} m and a link's radius {config.link_radius:g} m round it)"
                f" for η1 in [{start:.3f}, {stop:.3f}] m: move the obstacle or the path",
            )
        self.limit_names += pair_names(self.obstacles, n)
        #: what the controller changed of what it was asked, in words (the run's diagnosis)
        self.notes: list[str] = []
        share, away, i = path.overshoot()
        if share > OVERSHOOT_SHARE and away > OVERSHOOT_DISTANCE:
            self.notes.append(
                f"the path strays {away:.3g} m from the straight line between waypoints[{i}] "
                f"and waypoints[{i + 1}] ({share:.2g} times their distance): the quintic "
                "through few waypoints overshoots where the path turns sharply; add waypoints "
                "along its straight stretches, or round its corners with more (path.waypoints)"
            )
        self.notes += _assumed_limits_notes(arm, given_inputs=config.input_limits is not None,
                                            given_speeds=config.limits.joint_velocity)  # fmt: skip
        #: the most η2ref may ask [m/s]: what the base can carry (:func:`base_capacity`)
        self.speed_cap = math.inf
        if self.hard_limits.enabled and self.reference.kind == FOLLOW_PATH and robot.p <= 3:
            self.speed_cap = base_capacity(base, self.hard_limits.gamma_max)
            asked = float(np.max(np.abs(self.reference.profile_v)))
            if asked > self.speed_cap:
                t, v = capped_profile(self.reference.profile_t, self.reference.profile_v,
                                      self.speed_cap)  # fmt: skip
                self.reference = self.reference._replace(profile_t=t, profile_v=v)
                self.notes.append(
                    f"controller.speed asks up to {asked:g} m/s; the base's speed bounds carry "
                    f"the tool at most {self.speed_cap:.3g} m/s along the path (limits."
                    "base_speed, less limits.velocity_margin), so η2ref is held to that "
                    "(faster, the arm runs ahead of the base until a limit pushes the tool off "
                    "the path)"
                )
        #: where the path leaves the heights the tool reaches (a wheeled base; None: nowhere)
        self.height_stops = self._stop_out_of_reach()
        self.w_inv = np.linalg.inv(_weights(config.weights, ni, n))
        self._work, output = step_work(robot.p, ni, robot.work(), base.delta_b)
        self._constrained = constrained_work(n, base.delta_b, base.delta_s, robot.p, self.w_inv,
                                             len(self._obstacle_work.h), holding)  # fmt: skip
        # the velocity rows' correction (limits.velocity_drift): at most a tenth of the limit
        bound = np.zeros(n)
        finite = np.isfinite(self.hard_limits.dq_limit)
        bound[finite] = DRIFT_SHARE * self.hard_limits.dq_limit[finite]
        self._check, self._last_period, holding_buffers = check_work(n, bound)
        self._state = ControllerState(np.zeros(base.delta_b), 0.0, np.zeros(robot.p - 1))
        self._lam = self._state.arrays.lam  # (the step reads it first, each time)
        self._trial = ControllerState(np.zeros(base.delta_b), 0.0, np.zeros(robot.p - 1)).arrays
        self._plan = make_plan(
            path.data, robot.data, self.gains, self.reference, self.limits, self.hard_limits,
            self._check, self._constrained, self.w_inv, self._work, arm.mass, arm.nle,
            arm.joint_jacobians, arm.support, arm.tool_frame, self._state.arrays, self._trial,
            self.obstacle_data, self._obstacle_work,
        )  # fmt: skip
        self._layout = CommandLayout.of(robot.p, n, base.delta_b, base.delta_s)
        self._output = output[: self._layout.gamma_b.stop]
        lay = self._layout
        self.sent = SentInputs(self._output[lay.u_m], self._output[lay.gamma_b],
                               self._output[lay.gamma_s])  # fmt: skip
        #: u = (u_m, u_b, γ_s) of the last step, eq. (33)'s input: a view each step overwrites
        self.last_u = self._output[lay.u]
        # Pinocchio's pass the law reads; with obstacles, J̇ too (their rows read data.dJ)
        terms = arm.all_terms if self.obstacles else arm.law_terms
        self._law_terms = terms
        if holding:  # the holding rows' terms too, after the law's own pass

            def law_and_holding_terms(q: np.ndarray, dq: np.ndarray) -> None:
                terms(q, dq)
                arm.holding_terms(q, dq, *holding_buffers)

            self._law_terms = law_and_holding_terms
        self._sizes = ((n,), (3,), (robot.base.delta_s,))  # q and dq, base pose, ψ
        # what the compiled law leaves out: the tracker's branch, the obstacles' check
        self._tracking, self._with_obstacles = variant(
            self.reference.kind == TRACK_TRAJECTORY, bool(self.obstacles)
        )
        self._kernel: Any = None
        self._limited: Any = None
        self._obstacle_kernel: Any = None
        self._subtract: Any = None
        self._dt = math.nan  # the last step length checked (NaN: none yet, never equal)
        self.reset()

    # ------------------------------------------------------------------ state

    def reset(self, gamma_b: npt.ArrayLike | None = None, t: float = 0.0) -> None:
        """Forget the warm start; set γ_b (default zero), the integrals to 0 and the time."""
        db = self.robot.base.delta_b
        gamma = np.zeros(db) if gamma_b is None else _vector(gamma_b, db, "gamma_b")
        st = self._state
        st.gamma_b, st.xi_integral = gamma, 0.0
        st.speed_integral, st.t, st.lam = 0.0, float(t), None
        st.arrays.mu_ref[0] = np.nan  # the tracked point: the closest one at the first step
        st.arrays.base_held[0] = 0.0
        st.arrays.speed_bound[0] = np.nan
        st.arrays.speed_bound_row[0] = -1.0
        self._last_period[:] = np.nan  # no period before

    @property
    def base_held(self) -> bool:
        """Whether the base has reported that it cannot move (held wheels, a brake, an
        emergency stop): then the arm alone follows (β's base and steering columns are zero,
        γ_b is 0 and u_b, γ_s are 0), and the limits slow the output on the path where the arm
        cannot go on alone. Setting it True sets γ_b to 0 (the base stands still)."""
        return bool(self._state.arrays.base_held[0])

    @base_held.setter
    def base_held(self, held: bool) -> None:
        if not isinstance(held, bool | np.bool_):
            raise ConfigError("base_held", held, "expected true or false")
        arrays = self._state.arrays
        if held and not arrays.base_held[0]:
            arrays.gamma_b[:] = 0.0
        arrays.base_held[0] = 1.0 if held else 0.0

    @property
    def state(self) -> ControllerState:
        """The controller's own :class:`ControllerState` (the step advances it in place; set
        its fields to change it)."""
        return self._state

    @property
    def diagnostics_slices(self) -> dict[str, slice]:
        """Where each of :data:`~pathfollow.control.step.DIAGNOSTICS` sits in
        ``Command.diagnostics``."""
        return self._layout.fields

    def step(self, measurement: Measurement, dt: float,
             disturbance: np.ndarray | None = None) -> Command:  # fmt: skip
        """One control step of length dt [s]: compute u, then advance the controller's state
        (γ_b by eq. 8 with u_b held, exactly; the integrals; the warm start; the time).

        ``disturbance``: a joint acceleration [rad/s²] (n,) float64 the model misses, as an
        estimator has it (:attr:`pathfollow.estimation.Estimator.disturbance`): it enters the
        model as the torque M d, so the linearization cancels it.

        Raises:
            MeasurementError: a measurement of the wrong shape or type, or not finite; dt not
                a positive finite number. The controller's state is then left as it was.
        """
        lam = self._lam
        known = lam[0] == lam[0]  # λ* known (not NaN): a warm start
        fits = known and self._fits(measurement)  # the first step: every check
        m = measurement if fits else self._checked(measurement)
        if dt != self._dt:
            _check_dt(dt)
            self._dt = dt
        if disturbance is not None and (
            not isinstance(disturbance, np.ndarray) or disturbance.shape != self._sizes[0]
            or disturbance.dtype != _F64
        ):  # fmt: skip
            raise MeasurementError(f"disturbance: got {shown(disturbance)}; expected "
                                   f"{self.robot.n} joint accelerations (float64)")  # fmt: skip
        if not known:
            lam[0] = self.path.start_parameter(self.robot.output(m))
        self._law_terms(m.q, m.dq)  # Pinocchio's pass, which the law reads
        if disturbance is not None:
            arm = self.robot.arm
            if self._subtract is None:  # bound to the argument types once
                self._subtract = bind(subtract_symmetric_product, arm.mass, disturbance, arm.nle,
                                      loose=(1,))  # fmt: skip
            self._subtract(arm.mass, disturbance, arm.nle)  # Cq̇ + G − M d
        if self.obstacles:
            self._run_obstacles(False, m, dt)
        kernel = self._kernel
        status = (
            self._run_law(False, m, dt) if kernel is None
            else kernel(self._plan, False, m.q, m.dq, m.base, m.psi, dt, self._tracking,
                        self._with_obstacles)
        )  # fmt: skip
        if status != FINITE:
            if status == LIMITED:
                status = self._run_limited(False, m, dt)
            if status == NOT_FINITE:
                if not known:
                    lam[0] = np.nan
                raise self._not_finite(m)
        return Command(self._output.copy(), self._layout)

    def check_start(self, state: RobotState) -> None:
        """Refuse a start where the robot overlaps an obstacle, whose base is beyond the
        coordinates a path may have, ±1e6 m, or with a joint more than a turn (a revolute
        joint) or a metre (a prismatic one) outside its range (ConfigError). A start outside
        by less comes back (the position barrier's recovery); one a million turns out (1e9°)
        came back past the velocity limit."""
        arm = self.robot.arm
        q = np.asarray(state.q, dtype=float)
        reach = np.where(arm.prismatic, MAX_START_OUTSIDE_M, MAX_START_OUTSIDE_RAD)
        beyond = arm.start_outside(q, reach)
        if beyond:
            raise ConfigError("initial.q_deg", arm.shown_positions(q), beyond)
        if self.hard_limits is not None and self._given_effort is not None:
            share = arm.holding_share(q, self._given_effort)
            if share > 1.0:
                raise ConfigError(
                    "input_limits", [float(v) for v in np.asarray(self.config.input_limits)],
                    f"at its start the arm needs {share:.3g} times these bounds to hold itself "
                    "against gravity (each joint's |G_i(q)| over its bound's effort): the hard "
                    "input limits cannot keep it from falling past its velocity limits",
                )  # fmt: skip
        self._check_reach(np.asarray(state.base, dtype=float), q)
        far = np.abs(np.asarray(state.base, dtype=float)[:2]) > MAX_COORDINATE
        if far.any():
            raise ConfigError("initial.base", list(state.base[:2]), "expected a position within "
                              f"±{MAX_COORDINATE:g} m, the bound on a path's coordinates "
                              "(initial.ee_xy places the base too)")  # fmt: skip
        if not self.obstacles:
            return
        distance = robot_distances(self.obstacle_data, self.robot, 0.0, state.q, state.base)
        for j, d in enumerate(distance):
            if d < 0.0:
                o = self.obstacles[j]
                raise ConfigError(
                    f"obstacles[{j + 1}]", o.shape,
                    shown_value=f"a {o.shape} at {list(o.center)}",
                    requirement=f"it overlaps the robot at the start by {-d:.3f} m (the base's "
                    "prism or an arm capsule): move it or the start",
                )  # fmt: skip

    def _stop_out_of_reach(self) -> HeightStops | None:
        """On a wheeled base with hard limits, where the path leaves the heights the tool
        reaches inside the joints' limits (less their margins, and
        :data:`~pathfollow.control.reach.HEIGHT_MARGIN`): the reference stops the output
        there, on the path, as at an open path's end (:func:`~pathfollow.control.loops.
        tangential_reference`), and the run's notes say where. Without it the output ran on
        until the arm's barriers stopped it, and an arm whose limits let it straighten (a UR
        arm's ±2π) lost rank at its highest and left its path by 9.5-18.9 mm there."""
        hard, robot = self.hard_limits, self.robot
        if (not hard.enabled or robot.base.kind == "fixed" or robot.p != 3
                or self.reference.kind != FOLLOW_PATH):  # fmt: skip
            return None
        q = 0.5 * (self.limits.q_min + self.limits.q_max)
        stops = height_stops(robot, self.path, q, hard.q_lower, hard.q_upper)
        if stops is None:
            return None
        period = self.path.length if self.path.closed else 0.0
        self.reference = self.reference._replace(exits=stops.exits, entries=stops.entries,
                                                 period=period)  # fmt: skip
        ahead, behind = (", ".join(f"{v:.3g}" for v in sorted(at))
                         for at in (stops.exits, stops.entries))  # fmt: skip
        if ahead and behind:  # (each is where the output stops, running that way)
            where = f"at η1 = {ahead} m (run backward, at {behind} m)"
        else:
            where = f"at η1 = {ahead} m" if ahead else f"run backward, at η1 = {behind} m"
        self.notes.append(
            f"the path leaves the heights the tool reaches {where} (it runs "
            f"{stops.edges} over the ground, {HEIGHT_MARGIN * 1e3:g} mm inside the highest or "
            "lowest found with the joints inside their limits less their margins): the output "
            "stops there, on the path, and waits (a wheeled base moves in the plane only)"
        )
        return stops

    def _check_reach(self, base: np.ndarray, q: np.ndarray) -> None:
        """Refuse a path no point of which the tool can reach (ConfigError "path"): on a
        wheeled base, one everywhere higher or lower than the arm's reach from its first
        joint (the base moves in the plane: only height can be out of reach); on a fixed
        one, one everywhere farther from that joint (:meth:`~pathfollow.robot.arm.Arm.
        reach`, a bound that holds at every posture, so that a path the arm might reach is
        never refused). A path that leaves the reach for a stretch is not refused: the
        output stops at its edge, on the path. Nor is any with ``limits.wait_out_of_reach``,
        where the user asks the arm to wait at the nearest point it can hold."""
        if self.robot.p < 3 or self.hard_limits.wait:
            return
        origin, bound = self.robot.arm.reach()
        if not math.isfinite(bound):
            return
        shoulder = world_from_base(base, self.robot.mount.to_base(origin))
        lo, hi = self.path.lam_range
        lam = np.linspace(lo, hi, REACH_SAMPLES)
        points = np.asarray(self.path.point(lam))[:, :3]
        spacing = float(np.max(np.linalg.norm(np.diff(points, axis=0), axis=1)))
        fixed = self.robot.base.kind == "fixed"
        offset = points - shoulder
        distance = np.linalg.norm(offset, axis=1) if fixed else np.abs(offset[:, 2])
        k = int(np.argmin(distance))
        if distance[k] <= bound + spacing + REACH_TOLERANCE:
            self._check_reach_in_limits(base, q)
            return
        where = (f"{distance[k]:.3g} m from the arm's first joint" if fixed else
                 f"{distance[k]:.3g} m {'above' if offset[k, 2] > 0 else 'below'} the arm's "
                 f"first joint (at {shoulder[2]:.3g} m over the ground)")  # fmt: skip
        raise ConfigError(
            "path", shown_value="",
            detail=f"no point of the path is in the arm's reach: the nearest, at λ = "
            f"{lam[k]:.3g} m ({shown_point(points[k])}), is {where}, and the "
            f"tool is never more than {bound:.3g} m from that joint (the chain's segments "
            f"added up){'' if fixed else ' whatever the base does'}: move the path, or the "
            "arm's mount (robot.mount), or set limits.wait_out_of_reach = true to have the arm "
            "wait at the nearest point it can hold",
        )  # fmt: skip

    def _check_reach_in_limits(self, base: np.ndarray, q: np.ndarray) -> None:
        """Refuse a path that the chain's length reaches but the joints' hard position
        limits (less their margins) do not (:func:`~pathfollow.control.reach.nearest_reach`:
        a search of the postures inside them; on a wheeled base, of the tool's height)."""
        hard = self.hard_limits
        if not hard.enabled:
            return
        found = nearest_reach(self.robot, self.path, base, q, hard.q_lower, hard.q_upper)
        if found.distance <= 0.0:
            return
        point = shown_point(found.point)
        if self.robot.base.kind == "fixed":
            where = (f"no posture inside the joint limits (less their margins) found brings "
                     f"the tool closer than {found.distance:.3g} m to the path (at λ = "
                     f"{found.lam:.3g} m, {point})")  # fmt: skip
        else:
            above = found.point[2] > found.highest
            side, its, tool = ("above", "lowest", found.highest) if above else (
                "below", "highest", found.lowest)  # fmt: skip
            where = (f"the path runs everywhere {side} the heights the tool takes inside the "
                     f"joint limits (less their margins): its {its} point, at λ = "
                     f"{found.lam:.3g} m ({point}), is {found.distance:.3g} m {side} the "
                     f"{'highest' if above else 'lowest'} the tool was found to come to "
                     f"({tool:.3g} m over the ground)")  # fmt: skip
        raise ConfigError(
            "path", shown_value="",
            detail=f"no point of the path is in the arm's reach: {where}: move the path, or "
            "the arm's mount (robot.mount), or set limits.wait_out_of_reach = true to have the "
            "arm wait at the nearest point it can hold",
        )  # fmt: skip

    def _run_law(self, evaluation: bool, m: Measurement | RobotState,
                 dt: float) -> int:  # fmt: skip
        """The compiled law (:func:`~pathfollow.control.step.control_law`), and its QP when a
        hard limit binds; each kernel bound to the argument types at its first call."""
        if self._kernel is None:
            self._kernel = bind(control_law, self._plan, evaluation, m.q, m.dq, m.base,
                                m.psi, dt, self._tracking, self._with_obstacles,
                                loose=_LOOSE)  # fmt: skip
        status = self._kernel(self._plan, evaluation, m.q, m.dq, m.base, m.psi, dt,
                              self._tracking, self._with_obstacles)  # fmt: skip
        return self._run_limited(evaluation, m, dt) if status == LIMITED else int(status)

    def _run_limited(self, evaluation: bool, m: Measurement | RobotState, dt: float) -> int:
        """The step's end when a hard limit binds: the QP kernel."""
        if self._limited is None:
            self._limited = self.limited_kernel(m.q, m.dq, m.psi, dt)
        return int(self._limited(self._plan, evaluation, m.q, m.dq, m.psi, dt))

    def _run_obstacles(self, evaluation: bool, m: Measurement | RobotState, dt: float) -> None:
        """The obstacles' terms at this state, before the law (after Pinocchio's pass)."""
        if self._obstacle_kernel is None:
            self._obstacle_kernel = self.obstacle_kernel(m.q, m.dq, m.base, m.psi, dt)
        self._obstacle_kernel(self._plan, evaluation, m.q, m.dq, m.base, m.psi, dt)

    def obstacle_kernel(self, q: np.ndarray, dq: np.ndarray, base: np.ndarray, psi: np.ndarray,
                        dt: float) -> Any:  # fmt: skip
        """The obstacles' kernel, bound (compiled, or loaded from numba's cache, the first
        time a controller with obstacles steps; ``pathfollow compile`` does it ahead)."""
        return bind(obstacle_stage, self._plan, False, q, dq, base, psi, dt,
                    loose=_OBSTACLE_LOOSE)  # fmt: skip

    def limited_kernel(self, q: np.ndarray, dq: np.ndarray, psi: np.ndarray, dt: float) -> Any:
        """The step's QP kernel, bound (compiled, or loaded from numba's cache, the first
        time a limit binds; ``pathfollow compile`` does it ahead)."""
        return bind(limited_law, self._plan, False, q, dq, psi, dt, loose=_LIMITED_LOOSE)

    def evaluate(self, state: RobotState, controller_state: ControllerState) -> Command:
        """The control law at ``state`` for the controller in ``controller_state``, without
        advancing either (and without touching :attr:`state`). ``lam`` None: a global
        projection; an empty ``xi_integral``: zeros. The command's ``gamma_b`` is
        ``controller_state.gamma_b``.

        Raises:
            MeasurementError: a state of the wrong shape or not finite.
        """
        if not self._fits(state):
            state = self._checked(state, "state")
        if not isinstance(controller_state, ControllerState):
            raise MeasurementError(f"controller_state: got {type(controller_state).__name__}; "
                                   "expected a ControllerState")  # fmt: skip
        cs = controller_state.arrays
        if cs.xi_integral.size == 0:  # not given: zeros
            cs = cs._replace(xi_integral=np.zeros(self.robot.p - 1))
        _vector(cs.gamma_b, self.robot.base.delta_b, "gamma_b")
        _vector(cs.xi_integral, self.robot.p - 1, "xi_integral")
        if not math.isfinite(cs.speed_integral[0] + cs.t[0]):
            raise MeasurementError(f"controller_state: got {controller_state!r}; the integral "
                                   "and the time must be finite")  # fmt: skip
        if cs.lam[0] != cs.lam[0]:  # unknown: a global projection on a copy
            cs = cs._replace(lam=np.array([self.path.start_parameter(self.robot.output(state))]))
        trial = self._trial  # what the compiled law reads in an evaluation
        for name in StateArrays._fields:
            getattr(trial, name)[:] = getattr(cs, name)
        self._law_terms(state.q, state.dq)
        if self.obstacles:
            self._run_obstacles(True, state, 0.0)
        if self._run_law(True, state, 0.0) == NOT_FINITE:
            raise self._not_finite(state)
        record = self._output.copy()
        record[self._layout.gamma_b] = cs.gamma_b  # the state's, not half a period ahead
        return Command(record, self._layout)

    def _fits(self, m: Measurement) -> bool:
        """The fast path: float64 vectors of the robot's sizes (checked in ~0.3 µs); their
        finiteness is checked by the compiled step, at no cost (its inputs all reach u)."""
        f64, (sq, sb, sp) = _F64, self._sizes
        try:
            return (
                m.q.dtype == f64 and m.dq.dtype == f64 and m.base.dtype == f64
                and m.psi.dtype == f64 and m.q.shape == sq and m.dq.shape == sq
                and m.base.shape == sb and m.psi.shape == sp
            )  # fmt: skip
        except AttributeError:  # not arrays (lists, say), or not a measurement at all
            return False

    def _checked(self, m: Measurement, what: str = "measurement") -> Measurement:
        """``m`` as contiguous float64 vectors of the robot's sizes, all finite (a copy), or a
        :class:`MeasurementError` naming the field."""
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
                arr = float_vector(value)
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


def _base_bounds(base, bounds: tuple[float, float]) -> list[float] | None:
    """``bounds`` (linear, yaw) per velocity input of ``base`` (by the unit of its name)."""
    if base.delta_b == 0:
        return None
    return [bounds[1] if "rad" in name else bounds[0] for name in base.spec.gamma_names]


#: the slowest control rate taken [Hz] (exclusive; :func:`_check_dt`, and
#: :func:`pathfollow.sim.simulate.check_control_rate` for a run): a period of a second or more
#: is no sampled-data loop for an arm (the dynamic extension's ρ is −10/s, the barriers' rate
#: 10/s; example1 at 10 Hz is 79 mm off its path already), and a dt of 1 or 10 is most often
#: milliseconds given for seconds
MIN_CONTROL_RATE = 1.0


def _check_dt(dt: float) -> None:
    if not is_duration(dt):
        raise MeasurementError(f"dt: got {dt!r}; expected the step's length [s] > 0")
    if not dt < 1.0 / MIN_CONTROL_RATE:
        raise MeasurementError(
            f"dt: got {dt!r}; expected the step's length in seconds, less than "
            f"{1.0 / MIN_CONTROL_RATE:g} s (a control rate above {MIN_CONTROL_RATE:g} Hz; 1 ms "
            "is 0.001)"
        )  # fmt: skip


def _reference(config: ControllerConfig, path: Path) -> Reference:
    """The tangential reference: the speed profile, where it stops, and what follows it (the
    output along the path, or a timed point the output tracks)."""
    times, speeds = speed_profile(config.speed)
    kind = TRACK_TRAJECTORY if config.reference == "trajectory" else FOLLOW_PATH
    if config.target_eta is not None:
        target = float(config.target_eta)
        if not path.closed and not 0.0 <= target <= path.length:
            raise ConfigError(
                "target_eta",
                target,
                f"on an open path the arc length η1 runs from 0 to its length, {path.length:.4g} m",
                f"{target:g}",
            )
        lap = path.length if path.closed else 0.0
        return Reference(times, speeds, STOP_AT_TARGET, target, lap, kind)
    if not path.closed:
        return Reference(times, speeds, STOP_AT_END, float(path.length), 0.0, kind)
    return Reference(times, speeds, CRUISE, 0.0, 0.0, kind)


def base_capacity(base, gamma_max: np.ndarray) -> float:
    """The speed the base carries the tool at along the path [m/s]: its fastest single
    translation, max_j ‖Σ_j‖ γ_max,j over the γ_b entries that translate it (Σ_j the body
    frame's translation of entry j, eq. 8's Σ(ψ) at ψ = 0), which each kind can turn to
    face the path: a diff-drive or car-like base's forward speed, the larger of an omni
    base's v_x and v_y. A turn adds no speed a loop can keep, and an omni base's diagonal
    (√2 faster at both bounds) only while its heading stays at 45° to the path, which nothing
    steers: TIAGo on an omni base held to that 1.27 m/s left its path by 7.3 mm, at 1.1 m/s it
    stayed within 0.81. inf for a base that is fixed or has an unbounded translation."""
    if base.delta_b == 0:
        return math.inf
    S, _ = base.sigma(np.zeros(base.delta_s))
    moves = np.abs(S[:2]).sum(axis=0) > 0.0  # the entries that translate the base
    if np.any(~np.isfinite(gamma_max[moves])):
        return math.inf
    return float(np.max(np.linalg.norm(S[:2, moves], axis=0) * gamma_max[moves]))


def capped_profile(
    times: np.ndarray, speeds: np.ndarray, cap: float
) -> tuple[np.ndarray, np.ndarray]:
    """The piecewise-linear profile (times [s], speeds [m/s]) clipped to ±cap, exactly: a knot
    is added where a segment crosses ±cap."""
    t_out, v_out = [float(times[0])], [float(np.clip(speeds[0], -cap, cap))]
    for t0, t1, v0, v1 in zip(times[:-1], times[1:], speeds[:-1], speeds[1:], strict=True):
        crossings = [t0 + (level - v0) / (v1 - v0) * (t1 - t0) for level in (cap, -cap)
                     if (v0 - level) * (v1 - level) < 0.0]  # fmt: skip
        for tc in sorted(crossings):
            t_out.append(float(tc))
            v_out.append(float(np.clip(v0 + (v1 - v0) * (tc - t0) / (t1 - t0), -cap, cap)))
        t_out.append(float(t1))
        v_out.append(float(np.clip(v1, -cap, cap)))
    return np.array(t_out), np.array(v_out)


def _given_or(value, default):
    """``value`` where the scenario gave one (an empty list too, which the limits then refuse
    as the wrong number of bounds), else ``default``."""
    return default if value is None else value


def _assumed_limits_notes(arm, given_inputs: bool, given_speeds) -> list[str]:
    """The run's words for the limits the arm assumed where its model gives none
    (:func:`~pathfollow.robot.arm.assumed_limits`), leaving out those the scenario set."""
    notes = []
    set_here = {arm.joint_names[i] for i, v in enumerate(given_speeds or []) if v is not None}
    speeds = {k: v for k, v in arm.assumed_velocity.items() if k not in set_here}
    for kind, assumed, units, key in (
        ("effort", {} if given_inputs else arm.assumed_effort, ("N·m", "N"),
         "controller.input_limits sets every bound"),
        ("velocity", speeds, ("rad/s", "m/s"), "limits.joint_velocity sets a joint's"),
    ):  # fmt: skip
        if not assumed:
            continue
        notes.append(
            f"the model gives {', '.join(assumed)} no {kind} limit; assumed: "
            f"{_per_joint(arm, assumed, units)} (the largest the model gives a joint of its "
            f"kind; {key})"
        )
    if arm.assumed_armature:
        notes.append(
            f"the model gives {', '.join(arm.assumed_armature)} no inertia of their own "
            "(massless links between them, as where a spherical joint is split into revolute "
            "ones: M(q) would be singular where their axes align); an armature assumed: "
            f"{_per_joint(arm, arm.assumed_armature, ('kg·m²', 'kg'), '.3g')}, 1 % of the "
            "inertia each moves at the neutral posture (robot.armature sets them)"
        )
    return notes


def _per_joint(arm, values: dict[str, float], units: tuple[str, str], spec: str = "g") -> str:
    """``values`` per joint name, each with its unit (revolute, prismatic)."""
    linear = dict(zip(arm.joint_names, arm.prismatic, strict=True))
    return ", ".join(f"{name} {value:{spec}} {units[1] if linear[name] else units[0]}"
                     for name, value in values.items())  # fmt: skip


def _middle_inertia(robot, q_min, q_max) -> np.ndarray:
    """M's diagonal at the middle posture (N,) [kg·m² or kg]: what the default posture
    damping and the inertia W's scale (1 / its median, :attr:`Gains.inertia_weight`) read."""
    import pinocchio as pin

    arm = robot.arm
    return np.diag(pin.crba(arm.model, arm.model.createData(), 0.5 * (q_min + q_max))).copy()


def _default_posture_damping(robot, middle_inertia, q_min, q_max, u_max) -> np.ndarray:
    """Critical damping of eq. (31)'s pull toward the preferred posture, for torque inputs.

    With torque inputs and no joint friction, eq. (31) alone acts in the null space as an
    undamped spring of stiffness k = 2 u_max / (q_max − q_min) (the paper's reference [9]
    relies on viscous friction); k_d = 2 √(k M_ii) at the middle posture (``middle_inertia``,
    M_ii there) damps it. Voltage inputs are damped by the motors' back-EMF already: 0 there.
    """
    if robot.arm.actuator.unit != "N·m":
        return np.zeros(robot.n)
    stiffness = 2.0 * u_max / (q_max - q_min)
    return 2.0 * np.sqrt(stiffness * middle_inertia)


def speed_profile(speed) -> tuple[np.ndarray, np.ndarray]:
    """``controller.speed`` as (times [s], speeds [m/s]): a number is one knot at t = 0."""
    if isinstance(speed, int | float | np.floating | np.integer) and not isinstance(speed, bool):
        value = float(speed)
        if not is_number(value):
            raise ConfigError("speed", speed, f"expected {expected('a finite speed [m/s]', value)}",
                              repr(speed))  # fmt: skip
        return np.array([0.0]), np.array([value])
    arr = _array(speed, "speed")
    if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 1:
        raise ConfigError("speed", speed, "expected a speed [m/s] or [[t, v], ...] rows")
    if np.any(np.diff(arr[:, 0]) <= 0.0):
        raise ConfigError("speed", speed, "profile times must increase strictly",
                          f"times {shown(arr[:, 0])}")  # fmt: skip
    return arr[:, 0].copy(), arr[:, 1].copy()


def _inertia_weighted(weights, robot: MobileManipulator) -> bool:
    """Whether W's arm block follows the inertia (:attr:`ControllerConfig.weights`): asked
    for by name, or by default for torque inputs (voltage inputs, the paper's DC motors, keep
    the paper's constant W: their input is not a torque, and their back-EMF damps them)."""
    if isinstance(weights, dict):  # {"arm": a name or None, "base": [...]}
        weights = weights.get("arm")
    if weights is None:
        return robot.arm.actuator.unit == "N·m"
    return isinstance(weights, str) and weights == "inertia"


def _weights(weights, n: int, n_arm: int) -> np.ndarray:
    """W as a matrix (n inputs, the first n_arm the arm's): the identity where it is given by
    name ("inertia"'s arm block is then replaced at every step) or not at all; a table
    ``{"arm": a name or None, "base": [...]}`` gives the base's diagonal."""
    if weights is None or (isinstance(weights, str) and weights in WEIGHT_NAMES):
        return np.eye(n)
    if isinstance(weights, dict):
        arm = weights.get("arm")
        if not (arm is None or (isinstance(arm, str) and arm in WEIGHT_NAMES)):
            raise ConfigError("weights", weights, f"expected the arm's weights as one of "
                              f"{', '.join(WEIGHT_NAMES)} or None, in a table")  # fmt: skip
        base = _array(weights.get("base", np.ones(n - n_arm)), "weights")
        if base.shape != (n - n_arm,) or not np.all(base > 0.0):
            raise ConfigError("weights", weights, f"expected {n - n_arm} positive base weights "
                              "(u_b, γ_s) in the table")  # fmt: skip
        return np.diag(np.r_[np.ones(n_arm), base])
    if isinstance(weights, str):
        raise ConfigError("weights", weights, f"expected one of {', '.join(WEIGHT_NAMES)}, "
                          "the diagonal of W or the full matrix")  # fmt: skip
    W = _array(weights, "weights")
    if W.ndim == 1:
        if W.shape != (n,):
            raise ConfigError("weights", weights, f"expected {n} (the diagonal of W: one weight "
                              f"per input u = (u_m, u_b, γ_s)) or a {n}×{n} matrix",
                              f"{W.size} numbers")  # fmt: skip
        bad = np.flatnonzero(~(W > 0.0))
        if len(bad):
            i = int(bad[0])
            raise ConfigError(f"weights[{i}]", float(W[i]), "every weight must be positive")
        W = np.diag(W)
    if W.shape != (n, n):
        raise ConfigError(
            "weights",
            weights,
            f"expected {n} numbers (the diagonal) or a {n}×{n} matrix",
            f"a {'×'.join(str(d) for d in W.shape)} array",
        )
    if not np.allclose(W, W.T) or np.linalg.eigvalsh(0.5 * (W + W.T))[0] <= 0.0:
        raise ConfigError("weights", weights, "the matrix must be symmetric positive definite")
    return W


def _array(value, name: str) -> np.ndarray:
    """``value`` as a finite real array, or a :class:`ConfigError` naming ``name``."""
    try:
        if np.iscomplexobj(value):
            raise TypeError("complex")
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(name, value, "expected real numbers") from None
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, value, "every entry must be finite")
    if np.any(np.abs(arr) > MAX_MAGNITUDE):
        raise ConfigError(name, value, f"every entry must be of magnitude at most "
                          f"{MAX_MAGNITUDE:g}")  # fmt: skip
    return arr


def _scalar(value, name: str, what: str, ok) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ConfigError(name, value, f"expected {what}", repr(value))
    if not (is_number(value) and ok(value)):
        raise ConfigError(name, value, f"expected {expected(what, value)}", str(float(value)))


#: the preferred interval of a joint without position limits (continuous): a turn around 0
UNBOUNDED_INTERVAL = (-math.pi, math.pi)
#: how far outside its range a joint may start: a turn [rad] for a revolute joint, a metre
#: for a prismatic one (:meth:`Controller.check_start`)
MAX_START_OUTSIDE_RAD = 2.0 * math.pi
MAX_START_OUTSIDE_M = 1.0
#: samples of the path the reach check looks at, and the distance [m] past the arm's reach a
#: path's nearest point must be before it is refused (:meth:`Controller._check_reach`)
REACH_SAMPLES, REACH_TOLERANCE = 4001, 1e-3
#: the narrowest preferred interval [rad] (0.001°): eq. (31)'s pull is u_max over the
#: interval's half-width, and one of 1e-300° overflowed to a non-finite state in 2 ms
MIN_INTERVAL = math.radians(1e-3)


def _off_the_stops(reference: np.ndarray, arm, margin: float) -> np.ndarray:
    """The reference posture with each joint that sits at a stop (within ``margin`` of a
    finite limit, or beyond it) moved to the middle of its limits: a rest posture against the
    stops, as example-robot-data's b1_z1 arm home (the Z1 folded, two joints on their limits)
    and PR2's reference (its torso down, elbow and wrist straight: nearly singular, so that
    :func:`_intervals` searches about it instead), is not one to work about, and the barriers
    keep the arm ``margin`` off it anyway."""
    lo, hi = arm.lower, arm.upper
    finite = np.isfinite(lo) & np.isfinite(hi)
    at_stop = finite & ((reference <= lo + margin) | (reference >= hi - margin))
    moved = reference.copy()
    moved[at_stop] = 0.5 * (lo[at_stop] + hi[at_stop])
    return moved


def _intervals(
    intervals, robot: MobileManipulator, posture: str = "reference",
    effort: np.ndarray | None = None, margin: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Eq. (31)'s preferred intervals: given; else, where the model has a reference posture
    (:attr:`~pathfollow.robot.arm.Arm.reference`), centred on it (inside the limits) and as
    wide as the limits (a turn for a joint without them); else the joint's limits, or for a
    joint without limits (continuous) a turn about 0. With ``posture`` "reference" and no
    interval given, a posture (the model's reference, else the middle) that is nearly
    singular (:data:`SINGULAR_POSTURE`), or that the arm holds against gravity only with more
    than :data:`HOLDING_SHARE` of a joint's ``effort`` bound, is replaced by the
    best-conditioned one near it that it holds: a UR's middle is a stretched arm, PR2's SRDF
    reference a singular one, and PR2's best-conditioned posture one its shoulder cannot hold
    (its counterbalance springs are not in the model). A joint whose reference angle is at a
    stop (within ``margin``, the band the position barriers keep free [rad; m on a prismatic
    joint], of a limit, or beyond it) prefers the middle of its limits instead
    (:func:`_off_the_stops`); where that posture is replaced, the search is about the model's
    reference itself."""
    lo, hi = robot.arm.lower.copy(), robot.arm.upper.copy()
    unbounded = ~(np.isfinite(lo) & np.isfinite(hi))
    lo[unbounded], hi[unbounded] = UNBOUNDED_INTERVAL
    given = getattr(robot.arm, "reference", None) if posture == "reference" else None
    reference = None if given is None else _off_the_stops(given, robot.arm, margin)
    if posture == "reference" and intervals is None:
        start = 0.5 * (lo + hi) if reference is None else np.clip(reference, lo, hi)
        arm = robot.arm
        held = effort is None or arm.holding_share(start, effort) <= HOLDING_SHARE
        if not held or arm.conditioning(start) < SINGULAR_POSTURE:
            near = start if given is None else np.clip(given, lo, hi)  # the model's own
            reference = arm.well_conditioned_posture(near, effort=effort, holding=HOLDING_SHARE)
    if reference is not None:
        inside = np.clip(reference, robot.arm.lower, robot.arm.upper)
        half = 0.5 * (hi - lo)
        lo, hi = inside - half, inside + half
    if intervals is not None:
        if len(intervals) != robot.n:
            raise ConfigError(
                "joint_intervals",
                intervals,
                f"the arm has {robot.n} joints ({', '.join(robot.arm.joint_names)})",
                f"{len(intervals)} rows",
            )
        for i, row in enumerate(intervals):
            if row is None:
                continue
            a, b = _vector(row, 2, f"joint_intervals[{i}]")
            if not b - a >= MIN_INTERVAL:
                raise ConfigError(
                    f"joint_intervals[{i}] ({robot.arm.joint_names[i]})",
                    row,
                    f"need lower < upper, at least {math.degrees(MIN_INTERVAL):g}° apart",
                    f"[{a:g}, {b:g}] rad = [{math.degrees(a):g}, {math.degrees(b):g}]°",
                )
            low, high = robot.arm.lower[i], robot.arm.upper[i]
            if not low <= 0.5 * (a + b) <= high:
                raise ConfigError(
                    f"joint_intervals[{i}] ({robot.arm.joint_names[i]})",
                    row,
                    "its middle, the preferred angle, is outside the joint's limits "
                    f"[{low:.4g}, {high:.4g}] rad",
                    f"[{a:g}, {b:g}] rad",
                )
            lo[i], hi[i] = a, b
    if not np.all(np.isfinite(lo) & np.isfinite(hi)) or np.any(hi <= lo):
        raise ConfigError("joint_intervals", intervals, "the arm's limits are not finite: "
                          "give an interval for every joint")  # fmt: skip
    return lo, hi


def _vector(value, n: int, name: str, positive: bool = False, nonneg: bool = False) -> np.ndarray:
    arr = _array(value, name).ravel()
    if arr.shape != (n,):
        raise ConfigError(name, value, f"expected {n} finite numbers")
    bad = np.flatnonzero(~(arr > 0.0) if positive else ~(arr >= 0.0) if nonneg else arr != arr)
    if len(bad):
        i = int(bad[0])
        what = "positive" if positive else ">= 0"
        raise ConfigError(f"{name}[{i}]", float(arr[i]), f"every entry must be {what}")
    return arr
