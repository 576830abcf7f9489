"""Wheeled bases: the general kinematic model of eq. (3), (ẋ_b, θ̇) = R(θ) Σ(ψ) γ_b, ψ̇ = γ_s.

γ_b are body-frame velocity inputs (made states by the dynamic extension of eq. 8), ψ the
steering angles (the paper's σ; σ is the path here). δb = dim γ_b, δs = dim ψ.

=============  ==  ==  =========================================  ======================
kind           δb  δs  Σ(ψ)                                       γ_b
=============  ==  ==  =========================================  ======================
diff-drive      2   0  [[1, 0], [0, 0], [0, 1]]  (eqs. 34-36)      forward speed, yaw rate
omni            3   0  I₃                                          v_x, v_y (body), yaw rate
car-like        1   1  [1, 0, tan ψ / L]ᵀ (rear-axle reference)    forward speed
fixed           0   0  (none: the arm alone)                       —
=============  ==  ==  =========================================  ======================
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from ..errors import ConfigError
from ..settings import setting

FIXED, DIFF_DRIVE, OMNI, CAR_LIKE = 0, 1, 2, 3  # codes in the compiled step (sigma_matrix)


@dataclass(frozen=True)
class BaseKind:
    """What one kind of base is, in one place: its name, its code in the compiled step (whose
    :func:`sigma_matrix` holds its Σ(ψ)), δb = dim γ_b, δs = dim ψ, the footprint it is drawn
    with by default [m], and whether it rolls on wheels (then the MuJoCo plant gives it tyred
    wheels and a low-level speed loop)."""

    name: str
    code: int
    delta_b: int
    delta_s: int
    footprint: tuple[float, float]
    wheeled: bool
    #: what each entry of γ_b is, with its unit (the table above)
    gamma_names: tuple[str, ...] = ()
    #: the bound on each |γ̇_b| a base of this kind keeps unless the scenario gives one
    #: (``[limits] base_acceleration``) [m/s² or rad/s², by the unit of its γ_b entry]: a
    #: real base's order (a Husky's, a TIAGo's: 1 m/s², 2 rad/s²). Unbounded, the arm on a
    #: MuJoCo chassis felt the base's start as a push its model lacks: TIAGo's torso passed
    #: its velocity limit by 145 %. A car-like base's 2 m/s² is the robot zoo's choice: with its
    #: steering at its bounds the path's exact rows fall to its forward speed alone, and at
    #: 1 m/s² five of the zoo's car-like cells left their path by 10-70 mm, at 2 two by 5-10 mm;
    #: at 20 one did (by 2 mm), but on MuJoCo 10 of 26 car-like cells passed a limit or tipped
    #: over, against 3 at 2 m/s²
    acceleration: tuple[float, ...] = ()
    #: the bound on each |γ_b| it keeps unless the scenario gives one (``[limits]
    #: base_speed``) [m/s or rad/s]: a real base's order (a Husky's 1 m/s, TIAGo's 1 m/s and
    #: 1.5 rad/s). Unbounded, a UR10 on a car-like base shuttled at up to 11 m/s to steer the
    #: arm's tool, and left its path by 282 mm
    speed: tuple[float, ...] = ()


#: every kind of base, by name (the table in the module docstring)
KINDS: dict[str, BaseKind] = {
    k.name: k
    for k in (
        BaseKind(
            "diff-drive",
            DIFF_DRIVE,
            2,
            0,
            (0.99, 0.67),
            wheeled=True,
            gamma_names=("forward speed [m/s]", "yaw rate [rad/s]"),
            acceleration=(1.0, 2.0),
            speed=(1.0, 1.5),
        ),
        BaseKind(
            "omni",
            OMNI,
            3,
            0,
            (0.8, 0.6),
            wheeled=False,
            gamma_names=("v_x [m/s]", "v_y [m/s]", "yaw rate [rad/s]"),
            acceleration=(1.0, 1.0, 2.0),
            speed=(1.0, 1.0, 1.5),
        ),
        BaseKind(
            "car-like",
            CAR_LIKE,
            1,
            1,
            (1.0, 0.6),
            wheeled=True,
            gamma_names=("forward speed [m/s]",),
            acceleration=(2.0,),
            speed=(1.0,),
        ),
        BaseKind("fixed", FIXED, 0, 0, (0.4, 0.4), wheeled=False),
    )
}


#: the shortest wheelbase a car-like base may have [m]: its yaw rate v tan ψ / L grows without
#: bound as L shrinks (1e-12 m: a non-finite state in the second period)
MIN_WHEELBASE = 0.01
#: the smallest steering limit a car-like base may have [rad]: 1°, a turning radius of 57
#: wheelbases (below it the base cannot turn onto any path, and at 1e-300° the barrier on ψ
#: overflowed to a non-finite state)
MIN_STEERING_LIMIT = math.radians(1.0)


@dataclass(frozen=True)
class Base:
    """A base of one of :data:`KINDS`.

    Attributes:
        kind: ``"diff-drive"``, ``"omni"``, ``"car-like"`` or ``"fixed"``.
        wheelbase: L [m], car-like only.
        footprint: (length, width) [m], for drawing.
        steering_limit: |ψ| bound [rad], car-like only (the bias of eq. 31 keeps ψ inside).
        steering_rate_limit: |γ_s| scale of that bias [rad/s], car-like only.
        ideal: the paper's model of its base (its robot's Husky): speeds and accelerations
            unbounded unless the scenario bounds them; otherwise the kind's
            :attr:`BaseKind.speed` and :attr:`BaseKind.acceleration` bound them by default.
    """

    kind: str = setting(
        "diff-drive", "string", "'diff-drive', 'omni', 'car-like' or 'fixed'", key="base"
    )
    wheelbase: float = setting(0.8, "positive", "car-like: rear axle to front axle [m]")
    footprint: tuple[float, float] = (0.99, 0.67)
    steering_limit: float = setting(
        math.radians(35.0), "positive", "car-like: |ψ| the steering bias keeps [°]",
        key="steering_limit_deg", to_scenario=math.degrees, from_scenario=math.radians,
    )  # fmt: skip
    steering_rate_limit: float = setting(
        1.0, "positive", "car-like: |γ_s| limit, and the γ_s scale of the steering bias [rad/s]"
    )
    ideal: bool = False

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError("base", self.kind, f"valid bases are {', '.join(KINDS)}")
        if self.kind == "car-like" and not self.wheelbase >= MIN_WHEELBASE:
            raise ConfigError("wheelbase", self.wheelbase, f"a car-like base needs at least "
                              f"{MIN_WHEELBASE:g} m (its yaw rate is v tan ψ / L)")  # fmt: skip
        if self.kind == "car-like" and not self.steering_limit >= MIN_STEERING_LIMIT:
            raise ConfigError("steering_limit", self.steering_limit, f"expected at least "
                              f"{math.degrees(MIN_STEERING_LIMIT):g}° (and below 90°)",
                              f"{math.degrees(self.steering_limit):.4g}°")  # fmt: skip
        if not (0.0 < self.steering_limit < np.pi / 2 and self.steering_rate_limit > 0.0):
            raise ConfigError(
                "steering_limit",
                self.steering_limit,
                "need 0 < ψ_max < 90° and a rate > 0",
                f"{np.degrees(self.steering_limit):.4g}° with rate limit "
                f"{self.steering_rate_limit} rad/s",
            )

    @property
    def spec(self) -> BaseKind:
        """This base's :class:`BaseKind`."""
        return KINDS[self.kind]

    @property
    def code(self) -> int:
        return self.spec.code

    @property
    def delta_b(self) -> int:
        """Degree of mobility δb = dim γ_b."""
        return self.spec.delta_b

    @property
    def delta_s(self) -> int:
        """Degree of steerability δs = dim ψ."""
        return self.spec.delta_s

    def sigma(self, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Σ(ψ) (3, δb) and ∂Σ/∂ψ (δs, 3, δb)."""
        S = np.zeros((3, self.delta_b))
        dS = np.zeros((self.delta_s, 3, self.delta_b))
        sigma_matrix(self.code, self.wheelbase, np.asarray(psi, float), S, dS)
        return S, dS


@nb.njit(cache=True, error_model="numpy")
def sigma_matrix(kind, wheelbase, psi, S, dS):
    """Fill Σ(ψ) and ∂Σ/∂ψ for base ``kind`` (see the table above)."""
    if kind == DIFF_DRIVE:
        S[0, 0] = 1.0
        S[2, 1] = 1.0
    elif kind == OMNI:
        S[0, 0] = 1.0
        S[1, 1] = 1.0
        S[2, 2] = 1.0
    elif kind == CAR_LIKE:
        c = np.cos(psi[0])
        S[0, 0] = 1.0
        S[2, 0] = np.tan(psi[0]) / wheelbase
        dS[0, 2, 0] = 1.0 / (wheelbase * c * c)
