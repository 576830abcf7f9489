"""Hard limits as rows C u <= d that are linear in the step's input u = (u_m, u_b, γ_s).

The paper keeps joint limits only as eq. (31)'s soft pull; here every limit is a row of the
QP that replaces eq. (33) when the unconstrained solution would pass one
(:mod:`pathfollow.control.step`, ``docs/limits.md``). Each row keeps a barrier h >= 0 from
decreasing faster than the limit allows:

* joint position (relative degree 2, q̈ = f_q + G_q u_m with G_q = M⁻¹A and
  f_q = −M⁻¹(Cq̇ + G + Dq̇)): ḧ + 2k ḣ + k² h >= 0 for h = q_max − margin − q (and the lower
  side), a critically damped exponential barrier of rate k; and, for a joint outside that
  barrier's invariant set (moving toward the bound faster than k h), the deceleration that
  stops it in time (:func:`braking`), the tighter of the two;
* joint velocity (relative degree 1): the velocity after one held period stays below
  q̇_max (1 − margin), both signs. With the joint's own damping δ = (M⁻¹D)_ii (a voltage
  input's back-EMF), q̈ = a − δ q̇ over the period gives q̇(dt) = q̇ + q̈ (1 − e^{−δdt})/δ,
  so the row is q̈ <= (q̇_max − q̇) δ / (1 − e^{−δdt}) (→ (q̇_max − q̇)/dt without damping;
  q̈ <= k (q̇_max − q̇) under continuous control);
* the arm's inputs: u_min <= u_m <= u_max (volts or torques);
* the base's velocity inputs γ_b (states of eq. 8), exact under the hold:
  e^{ρdt} γ_b + (e^{ρdt} − 1)/ρ u_b <= γ_max, both signs, γ_max lowered toward full
  steering lock on a car-like base (:func:`turning_share`); their accelerations
  |ρ γ_b + u_b| <= a_max;
* steering (car-like): ψ + dt γ_s <= ψ_max, exact under the hold, both signs, and the rate
  |γ_s| <= γ_s,max;
* holding (an arm too weak for its own weight at some postures, :func:`needs_holding`): the
  torque that holds the arm still against gravity kept inside a share of each input's bound,
  h = g_max − G_i(q) >= 0 and G_i(q) − g_min >= 0, relative degree 2 like a position
  (ḣ = −∂G_i/∂q q̇, ḧ = −q̇ᵀ∇²G_i q̇ − ∂G_i/∂q q̈), the same exponential barrier, on the terms
  the step has at the state (:func:`holding_rows`).

The rows of relative degree 1 (joint and base velocities, steering angles) let one period
reach the bound, not pass it; a state already past it (a start outside, a plant that
overshoots) is asked back at the barrier's rate, h(t + dt) >= (1 − k dt) h(t), not all at
once, which bounded accelerations could make infeasible.

The joints' position margin is kept from ψ_max too, and their velocity margin from γ_max; a
QP's answer meets the rows to a tolerance, then is clipped to the bounds on u itself, so that
the limits hold exactly on the controller's own model.

A start outside a limit (h < 0) is not infeasible: the row asks h to come back at the rate k,
and at most at half the joint's velocity limit (:func:`recovery_cap`), so that coming back
from far outside does not ask a speed the velocity rows forbid.
Rows come in a fixed order (:func:`limit_names`); an absent limit has d = +inf.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
import numpy as np

from ..errors import ConfigError
from ..settings import check_settings, setting

#: the rows of one joint, in order
JOINT_ROWS = ("position upper", "position lower", "velocity upper", "velocity lower",
              "input upper", "input lower")  # fmt: skip
#: the rows of one base velocity input γ_b,j
#: (named after the base input they bound: "base forward speed upper", "base yaw rate
#: acceleration lower"; "speed" here repeated it: "base forward speed speed upper")
BASE_ROWS = ("upper", "lower", "acceleration upper", "acceleration lower")
#: the rows of one steering angle
STEERING_ROWS = ("angle upper", "angle lower", "rate upper", "rate lower")
#: the rows of one joint's holding torque G_i(q) (after every other row, when kept)
HOLDING_ROWS = ("holding upper", "holding lower")
#: the share of each input's bound the holding rows let gravity take (the rest is for
#: moving); an arm that needs more at some posture than this keeps them (:func:`needs_holding`).
#: Of the robot zoo's 27 cells of the three arms that need them (docs/robots.md), at 0.8
#: Talos' fixed S-curve could not reach its path (37 mm off); at 0.95 PR2's car-like loop
#: left its path by 1.9 mm (at 0.9 by 0.26-1.1 mm, its car-like base at its steering bounds)
HOLDING_ROWS_SHARE = 0.9
#: the share of a car-like base's speed bound left at full steering lock
#: (``LimitsConfig.steering_speed_share``, :func:`turning_share`). With the steering at its
#: bound the yaw rate v tan ψ / L can grow only with the speed, and the step, with nothing
#: else left to turn the base, speeds it up while the tool waits until the arm can no longer
#: cancel it. Of the robot zoo's 28 car-like cells (docs/robots.md), before the base carried
#: the arm (redundancy.carry): at share 1 three left their paths (by 1.1-15.5 mm), at 0.5
#: two (1.1 and 2.4 mm), at 0.25 none; with the carry, at 1 four (2.6-16.5 mm), at 0.25 none
STEERING_SPEED_SHARE = 0.25


@dataclass(frozen=True)
class LimitsConfig:
    """Which hard limits the step keeps (scenario table ``[limits]``).

    Attributes:
        enabled: keep the limits below as hard rows of a QP; False: eq. (33) alone.
        barrier_rate: k of the barriers [1/s]: how fast a limit may be approached.
        position_margin: the distance kept from a joint's position limits [rad].
        wait_out_of_reach: where the path leaves the arm's reach, hold stage 3 of
            :mod:`~pathfollow.control.constrained` (its cross-track rows one weight, the
            joints damped, η's row left out), so that the arm waits still at the nearest
            point it can hold; False: every period tries the path exact first
            (docs/limits.md says what each costs).
        velocity_margin: the share of a joint's velocity limit kept free (0.1: 10 %; on MuJoCo,
            whose arm is not the controller's model, 2 % let the Panda pass a limit by 8 %).
        joint_position: per joint, (lower, upper) [rad] replacing the model's position
            limits; None (or a None row) keeps the model's.
        joint_velocity: per joint, |q̇| bound [rad/s or m/s] replacing the model's; None
            keeps the model's (a joint whose model gives none is not limited).
        base_speed: per base velocity input γ_b (the base kind's order), its |bound|;
            None: the base kind's :attr:`~pathfollow.robot.base.BaseKind.speed` (none on the
            paper's ideal base; with obstacles ``OBSTACLE_BASE_SPEED``).
        base_acceleration: per γ_b entry, the bound on |γ̇_b|; None: the controller's default
            (the base kind's :attr:`~pathfollow.robot.base.BaseKind.acceleration`; none on
            the paper's ideal base; with obstacles ``OBSTACLE_BASE_ACCELERATION``).
        steering_speed_share: on a car-like base, the share of its speed bound left at full
            steering lock: the bound is scaled by max(share, 1 − (ψ/ψ_max)²)
            (:func:`turning_share`); 1: the steering does not lower it.
    """

    enabled: bool = setting(True, "bool", "keep hard limits (a QP around eq. 33); false: eq. 33")
    barrier_rate: float = setting(
        10.0, "positive", "k of the limits' barriers: how fast a limit may be approached [1/s]"
    )
    position_margin: float = setting(
        math.radians(0.5), "nonneg", "distance kept from joint position limits [°]",
        key="position_margin_deg", to_scenario=math.degrees, from_scenario=math.radians,
    )  # fmt: skip
    wait_out_of_reach: bool = setting(
        False,
        "bool",
        "where the path leaves the arm's reach, wait still at the nearest point "
        "the arm can hold (docs/limits.md, stage 3); false: try the path exact every period",
    )
    velocity_margin: float = setting(
        0.1, "nonneg", "share of each velocity limit kept free (0.1 = 10 %; see docs/limits.md)"
    )
    joint_position: list | None = setting(
        None, "intervals", "hard position limits per joint name [°] (default: the model's)",
        key="joint_position_deg",
    )  # fmt: skip
    joint_velocity: list | None = setting(
        None, "joint_values", "|q̇| limit per joint name [rad/s] (default: the model's)"
    )
    base_speed: list | None = setting(
        None,
        "positives",
        "|γ_b| limit per base velocity input [m/s, rad/s] (default: 1 m/s, "
        "1.5 rad/s; none on the paper's robot)",
    )
    base_acceleration: list | None = setting(
        None,
        "positives",
        "|γ̇_b| limit per base velocity input [m/s², rad/s²] (default: 1 m/s², 2 rad/s²; "
        "2 m/s² on a car-like base; none on the paper's robot, 1 and 2 with obstacles)",
    )
    steering_speed_share: float = setting(
        STEERING_SPEED_SHARE,
        "positive",
        "car-like base: the share of its speed limit left at full steering lock (the limit "
        "is scaled by max(share, 1 − (ψ/ψ_max)²); 1: the steering does not lower it)",
    )

    def __post_init__(self) -> None:
        check_settings(self)
        if not self.velocity_margin < 1.0:
            raise ConfigError("velocity_margin", self.velocity_margin,
                              "expected a share in [0, 1) of each velocity limit")  # fmt: skip
        if not self.steering_speed_share <= 1.0:
            raise ConfigError("steering_speed_share", self.steering_speed_share,
                              "expected a share in (0, 1] of the base's speed limit")  # fmt: skip


class HardLimits(NamedTuple):
    """The limits as the compiled step reads them (+inf where there is none)."""

    enabled: bool
    rate: float  # k [1/s]
    q_upper: np.ndarray  # (n,) [rad], the margin taken off
    q_lower: np.ndarray  # (n,)
    dq_max: np.ndarray  # (n,), the margin taken off
    u_upper: np.ndarray  # (n,) the arm's inputs
    u_lower: np.ndarray  # (n,)
    gamma_max: np.ndarray  # (δb,), the velocity margin taken off
    gamma_dot_max: np.ndarray  # (δb,)
    psi_max: float  # [rad], the position margin taken off
    gamma_s_max: float  # [rad/s]
    # the physical limits, without the margins (violations are measured against these)
    q_upper_limit: np.ndarray
    q_lower_limit: np.ndarray
    dq_limit: np.ndarray
    gamma_limit: np.ndarray
    psi_limit: float
    #: ``LimitsConfig.wait_out_of_reach`` (constrained.py's stage 3)
    wait: bool
    #: whether the holding rows are kept (:func:`needs_holding`), and the torques [N·m or N]
    #: G(q) is kept within, (n,) each: HOLDING_ROWS_SHARE of the inputs' bounds at rest
    holding: bool
    g_upper: np.ndarray
    g_lower: np.ndarray
    #: ``LimitsConfig.steering_speed_share`` (:func:`turning_share`)
    speed_at_lock: float


#: the slowest velocity limit a scenario may set [rad/s or m/s]: below it the 1 kHz hold's
#: own error passes the limit (TIAGo's first arm joint held to 1e-4 rad/s moved at 1e-3),
#: and a joint that slow is better locked
MIN_JOINT_VELOCITY = 1e-3


def row_count(n: int, db: int, ds: int, holding: bool = False) -> int:
    """How many rows :func:`limit_rows` and (with ``holding``) :func:`holding_rows` fill."""
    return (len(JOINT_ROWS) * n + len(BASE_ROWS) * db + len(STEERING_ROWS) * ds
            + (len(HOLDING_ROWS) * n if holding else 0))  # fmt: skip


def holding_first(n: int, db: int, ds: int) -> int:
    """The first holding row (they follow the steering rows)."""
    return row_count(n, db, ds)


def row_columns(n: int, db: int, ds: int, holding: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """For each row of :func:`limit_rows`, the columns of u it can be non-zero in,
    [first, last): a joint's position and velocity rows the arm's inputs (through M⁻¹), its
    input rows its own input, a base or steering row its own input, a holding row the arm's
    inputs."""
    first, last = [], []
    for i in range(n):
        first += [0, 0, 0, 0, i, i]
        last += [n, n, n, n, i + 1, i + 1]
    for j in range(db + ds):
        first += [n + j] * 4
        last += [n + j + 1] * 4
    if holding:
        first += [0] * (len(HOLDING_ROWS) * n)
        last += [n] * (len(HOLDING_ROWS) * n)
    return np.array(first, np.int64), np.array(last, np.int64)


def limit_names(joint_names: list[str], gamma_names: tuple[str, ...], ds: int,
                holding: bool = False) -> list[str]:  # fmt: skip
    """Every row's name, in the rows' order: ``"panda_joint4 position upper"``, ...,
    ``"joint2 holding upper"`` (the holding rows, when kept)."""
    names = [f"{j} {r}" for j in joint_names for r in JOINT_ROWS]
    names += [f"base {g.split(' [')[0]} {r}" for g in gamma_names for r in BASE_ROWS]
    names += [f"steering {r}" for _ in range(ds) for r in STEERING_ROWS]
    if holding:
        names += [f"{j} {r}" for j in joint_names for r in HOLDING_ROWS]
    return names


def hard_limits(
    config: LimitsConfig, lower: np.ndarray, upper: np.ndarray, velocity: np.ndarray,
    u_lower: np.ndarray, u_upper: np.ndarray, db: int, psi_max: float, gamma_s_max: float,
    joint_names: list[str], prismatic: list[bool] | None = None,
    holding: np.ndarray | None = None,
) -> HardLimits:  # fmt: skip
    """The :class:`HardLimits` of an arm with position limits ``lower``/``upper`` [rad]
    (±inf: none), velocity limits ``velocity`` (inf or <= 0: none) and input bounds, on a base
    with δb velocity inputs and steering range ψ_max, rate γ_s,max (inf: no steering).
    ``holding``: the actuators' gains (τ = gain u at rest) when the holding rows are kept
    (:func:`needs_holding`); None: they are not.

    Errors name the ``[limits]`` key (``limits.joint_position_deg.<joint>``), in its unit:
    degrees, or metres for the joints ``prismatic`` marks."""
    n = len(lower)
    slide = [False] * n if prismatic is None else list(prismatic)

    def shown(i: int, *values: float) -> list[float]:  # in the key's unit for joint i
        return [float(f"{v:.6g}") if slide[i] else float(f"{math.degrees(v):.6g}")
                for v in values]  # fmt: skip

    def unit(i: int) -> str:
        return "m" if slide[i] else "°"

    lo, hi = np.array(lower, float), np.array(upper, float)
    if config.joint_position is not None:
        if len(config.joint_position) != n:
            raise ConfigError("limits.joint_position_deg", config.joint_position,
                              f"expected {n} rows, one per joint")  # fmt: skip
        for i, row in enumerate(config.joint_position):
            if row is None:
                continue
            a, b = (float(v) for v in row)
            if not (math.isfinite(a) and math.isfinite(b) and a < b):
                what = f"expected [lower, upper] with lower < upper [{unit(i)}]"
                raise ConfigError(f"limits.joint_position_deg.{joint_names[i]}", shown(i, a, b),
                                  what)  # fmt: skip
            if b <= lower[i] or a >= upper[i]:  # the joint can never enter it: no recovery
                raise ConfigError(
                    f"limits.joint_position_deg.{joint_names[i]}",
                    shown(i, a, b),
                    "expected an interval that overlaps the joint's range "
                    "[{:.6g}, {:.6g}]".format(*shown(i, lower[i], upper[i]))
                    + f" [{unit(i)}] (the model's limits)",
                )  # fmt: skip
            lo[i], hi[i] = a, b
    vel = np.array(velocity, float)
    vel[~(vel > 0.0)] = np.inf  # a model without a velocity limit says 0
    if config.joint_velocity is not None:
        if len(config.joint_velocity) != n:
            raise ConfigError("limits.joint_velocity", config.joint_velocity,
                              f"expected {n} values, one per joint")  # fmt: skip
        for i, v in enumerate(config.joint_velocity):
            if v is None:
                continue
            if not (isinstance(v, int | float) and v > 0 and math.isfinite(v)):
                raise ConfigError(f"limits.joint_velocity.{joint_names[i]}", v,
                                  "expected a limit > 0 [rad/s]")  # fmt: skip
            if v < MIN_JOINT_VELOCITY:
                still = "a joint that slow is still: lock it (robot.locked_joints)"
                raise ConfigError(f"limits.joint_velocity.{joint_names[i]}", v,
                                  f"expected at least {MIN_JOINT_VELOCITY:g} [rad/s or m/s]; "
                                  f"{still}")  # fmt: skip
            vel[i] = float(v)
    margin = config.position_margin
    finite = np.isfinite(lo) & np.isfinite(hi)
    narrow = finite & (hi - lo <= 2.0 * margin)
    if np.any(narrow):
        i = int(np.flatnonzero(narrow)[0])
        in_metres = f" (read as {margin:.4g} m on this prismatic joint)" if slide[i] else ""
        given = config.joint_position is not None and config.joint_position[i] is not None
        if not given:  # the model's range: the margin is what the scenario made too wide
            raise ConfigError(
                "limits.position_margin_deg", float(f"{math.degrees(margin):.6g}"),
                f"expected less than half of each joint's range; {joint_names[i]}'s is "
                "[{:.6g}, {:.6g}] [{}]".format(*shown(i, lo[i], hi[i]), unit(i)) + in_metres,
            )  # fmt: skip
        raise ConfigError(
            f"limits.joint_position_deg.{joint_names[i]}",
            shown(i, lo[i], hi[i]),
            f"expected a range wider than twice limits.position_margin_deg = "
            f"{math.degrees(margin):g}°" + in_metres,
        )  # fmt: skip
    gamma = _per_input(config.base_speed, db, "limits.base_speed")
    gamma_dot = _per_input(config.base_acceleration, db, "limits.base_acceleration")
    keep = 1.0 - config.velocity_margin
    return HardLimits(
        bool(config.enabled), float(config.barrier_rate), hi - margin, lo + margin, vel * keep,
        np.array(u_upper, float), np.array(u_lower, float), gamma * keep, gamma_dot,
        float(psi_max) - margin, float(gamma_s_max), hi, lo, vel, gamma, float(psi_max),
        bool(config.wait_out_of_reach), holding is not None,
        *_holding_bounds(holding, u_lower, u_upper), float(config.steering_speed_share),
    )  # fmt: skip


def _holding_bounds(gain, u_lower, u_upper) -> tuple[np.ndarray, np.ndarray]:
    """(g_upper, g_lower) of :class:`HardLimits`: HOLDING_ROWS_SHARE of the torques the inputs
    give at rest (±inf: no holding rows)."""
    n = len(u_upper)
    if gain is None:
        return np.full(n, np.inf), np.full(n, -np.inf)
    at_rest = np.stack((np.asarray(gain) * u_lower, np.asarray(gain) * u_upper))
    return (HOLDING_ROWS_SHARE * np.max(at_rest, axis=0).astype(float),
            HOLDING_ROWS_SHARE * np.min(at_rest, axis=0).astype(float))  # fmt: skip


def needs_holding(arm, effort: np.ndarray, samples: int = 512) -> bool:
    """Whether an arm needs the holding rows: at some posture inside its limits (the
    reference and ``samples`` seeded draws; a joint without limits within a turn) some joint
    needs more than HOLDING_ROWS_SHARE of its ``effort`` bound [N·m or N] to hold it against
    gravity. An arm that holds itself everywhere (every arm example-robot-data ships but
    Bravo 7, PR2's and Talos') does not pay for them."""
    lo, hi = np.array(arm.lower, float), np.array(arm.upper, float)
    free = ~(np.isfinite(lo) & np.isfinite(hi))
    lo[free], hi[free] = -math.pi, math.pi
    draws = np.random.default_rng(0).uniform(lo, hi, (samples, len(lo)))
    bound = HOLDING_ROWS_SHARE * np.asarray(effort, float)
    return any(np.any(np.abs(arm.gravity_torque(q)) > bound)
               for q in np.vstack((0.5 * (lo + hi), draws)))  # fmt: skip


def _per_input(values, db: int, name: str) -> np.ndarray:
    if values is None:
        return np.full(db, np.inf)
    arr = np.array(values, float).ravel()
    if arr.shape != (db,):
        raise ConfigError(name, values, f"expected {db} bounds, one per base velocity input "
                          "(none for a fixed base)")  # fmt: skip
    if not np.all(arr > 0.0):
        i = int(np.flatnonzero(~(arr > 0.0))[0])
        raise ConfigError(f"{name}[{i}]", float(arr[i]), "every bound must be positive")
    return arr


@nb.njit(cache=True, error_model="numpy")
def limit_rows(lim, q, dq, drift, gamma_b, psi, minv, fq, gain, damping, rho, dt, C, d):
    """The rows C u <= d of :class:`HardLimits` ``lim`` at the state (module docstring):
    ``minv`` M⁻¹ (n, n), ``fq`` = −M⁻¹(Cq̇ + G + Dq̇), ``gain`` A and ``damping`` D of the
    actuators; ``dt`` the hold [s] (0: continuous, then the barrier rate stands in for 1/dt);
    ``drift`` (n,) [rad/s] what the joints' velocities gained over the last period beyond the
    rows' one-period prediction, added to the next one's (:func:`velocity_drift`)."""
    n = q.shape[0]
    ni = C.shape[1]
    db = gamma_b.shape[0]
    ds = psi.shape[0]
    k = lim.rate
    fast = 1.0 / dt if dt > 0.0 else k  # the rows of relative degree 1: one held period
    keep = max(0.0, 1.0 - k * dt) if dt > 0.0 else 0.0  # their return from past a bound
    hold = dt if dt > 0.0 else 1.0 / k  # (continuous: 1/k stands in for the period)
    for r in range(C.shape[0]):
        for j in range(ni):
            C[r, j] = 0.0
    for i in range(n):
        r = 6 * i
        for j in range(n):  # e_iᵀ G_q = row i of M⁻¹ A
            gq = minv[i, j] * gain[j]
            C[r, j] = gq
            C[r + 1, j] = -gq
            C[r + 2, j] = gq
            C[r + 3, j] = -gq
        up, down = past_bound(lim, i, q[i], dq[i], drift[i], dt)
        pull = recovery_cap(lim, i, k)
        aim_upper, aim_lower = braking_aims(lim, i)
        d[r] = -fq[i] - up - 2.0 * k * dq[i] + k * k * max(lim.q_upper[i] - q[i], -pull)
        d[r + 1] = fq[i] - down + 2.0 * k * dq[i] + k * k * max(q[i] - lim.q_lower[i], -pull)
        d[r] = min(
            d[r],
            -fq[i] - up + braking(dq[i], aim_upper - q[i], lim.q_upper[i] - q[i], k, hold),
        )
        d[r + 1] = min(
            d[r + 1],
            fq[i] - down + braking(-dq[i], q[i] - aim_lower, q[i] - lim.q_lower[i], k, hold),
        )
        if lim.q_upper[i] == np.inf:
            d[r] = np.inf
        if lim.q_lower[i] == -np.inf:
            d[r + 1] = np.inf
        vmax = lim.dq_max[i]
        rate = velocity_rate(k, minv[i, i], damping[i], dt)
        up, down = relaxed(vmax, dq[i], keep), relaxed(vmax, -dq[i], keep)
        ahead = dq[i] + drift[i]  # (the period gains the drift beyond the prediction)
        d[r + 2] = -fq[i] + rate * (up - ahead) if vmax < np.inf else np.inf
        d[r + 3] = fq[i] + rate * (down + ahead) if vmax < np.inf else np.inf
        C[r + 4, i] = 1.0
        d[r + 4] = lim.u_upper[i]
        C[r + 5, i] = -1.0
        d[r + 5] = -lim.u_lower[i]
    decay = np.exp(rho * hold)
    reach = (decay - 1.0) / rho if rho != 0.0 else hold
    for j in range(db):
        r = 6 * n + 4 * j
        c = n + j
        g = gamma_b[j]
        C[r, c] = reach
        C[r + 1, c] = -reach
        bound = lim.gamma_max[j] * turning_share(lim, psi)
        d[r] = relaxed(bound, g, keep) - decay * g
        d[r + 1] = relaxed(bound, -g, keep) + decay * g
        C[r + 2, c] = 1.0
        C[r + 3, c] = -1.0
        d[r + 2] = lim.gamma_dot_max[j] - rho * g
        d[r + 3] = lim.gamma_dot_max[j] + rho * g
    for j in range(ds):
        r = 6 * n + 4 * db + 4 * j
        c = n + db + j
        C[r, c] = 1.0
        C[r + 1, c] = -1.0
        C[r + 2, c] = 1.0
        C[r + 3, c] = -1.0
        d[r] = fast * (relaxed(lim.psi_max, psi[j], keep) - psi[j])
        d[r + 1] = fast * (relaxed(lim.psi_max, -psi[j], keep) + psi[j])
        d[r + 2] = lim.gamma_s_max
        d[r + 3] = lim.gamma_s_max


@nb.njit(cache=True, error_model="numpy")
def holding_rows(lim, gravity, jacobian, curvature, dq, minv, fq, gain, first, C, d):
    """The holding rows C u <= d from row ``first`` (module docstring), two a joint, upper
    then lower, at the state: ``gravity`` G(q) (n,) [N·m or N], ``jacobian`` ∂G/∂q (n, n),
    ``curvature`` q̇ᵀ∇²G_i q̇ (n,) (:meth:`~pathfollow.robot.arm.Arm.holding_terms`);
    ``minv``, ``fq``, ``gain`` as for :func:`limit_rows`, which has zeroed C. With
    a = ∂G_i/∂q, ḧ + 2k ḣ + k² h >= 0 for h = g_upper − G_i reads
    a M⁻¹A u <= −q̇ᵀ∇²G_i q̇ − a f_q − 2k a q̇ + k² h (and the lower side, mirrored)."""
    n = dq.shape[0]
    k = lim.rate
    for i in range(n):
        r = first + 2 * i
        rate = 0.0  # Ġ_i = a q̇
        drift = 0.0  # a f_q
        for j in range(n):
            rate += jacobian[i, j] * dq[j]
            drift += jacobian[i, j] * fq[j]
        for c in range(n):
            a = 0.0
            for j in range(n):
                a += jacobian[i, j] * minv[j, c]
            C[r, c] = a * gain[c]
            C[r + 1, c] = -a * gain[c]
        lift = curvature[i] + drift + 2.0 * k * rate
        d[r] = -lift + k * k * (lim.g_upper[i] - gravity[i])
        d[r + 1] = lift + k * k * (gravity[i] - lim.g_lower[i])


@nb.njit(cache=True, error_model="numpy", inline="always")
def passes_holding(lim, gravity, jacobian, curvature, dq, qdd, tol):
    """Whether the joint accelerations ``qdd`` pass a row of :func:`holding_rows` by more
    than ``tol`` × (1 + |d|) (the rows without building them: a M⁻¹A u = a (q̈ − f_q))."""
    n = dq.shape[0]
    k = lim.rate
    for i in range(n):
        rate = 0.0
        ahead = 0.0
        for j in range(n):
            rate += jacobian[i, j] * dq[j]
            ahead += jacobian[i, j] * qdd[j]
        room = -curvature[i] - 2.0 * k * rate + k * k * (lim.g_upper[i] - gravity[i])
        if ahead - room > tol * (1.0 + abs(room)):
            return True
        room = curvature[i] + 2.0 * k * rate + k * k * (gravity[i] - lim.g_lower[i])
        if -ahead - room > tol * (1.0 + abs(room)):
            return True
    return False


@nb.njit(cache=True, error_model="numpy")
def relaxed(bound, value, keep):
    """The bound a row of relative degree 1 holds the next period's value to: the bound itself
    while ``value`` is inside it (one period may reach it, not pass it); past it, a return
    h(t + dt) >= keep · h(t), keep = 1 − k dt, rather than all at once (which the
    accelerations' bounds may not allow)."""
    return bound + keep * max(value - bound, 0.0)


@nb.njit(cache=True, error_model="numpy", inline="always")
def velocity_drift(dq, predicted, bound, drift):
    """``drift`` = q̇ − ``predicted`` (the velocity the last period's rows predicted), within
    ±``bound``: the one-period prediction q̇ + q̈/rate assumes q̈ constant over the period, but
    it is not (the other joints' accelerations change the coupling within it). A light joint
    driven by its neighbours gained 0.01 rad/s a period beyond the prediction, period after
    period, and passed its limit by 0.06 rad/s (TIAGo Pro's fifth joint); the next period's
    rows add what the last one missed."""
    for i in range(dq.shape[0]):
        drift[i] = min(max(dq[i] - predicted[i], -bound[i]), bound[i])


@nb.njit(cache=True, error_model="numpy", inline="always")
def past_bound(lim, i, q_i, dq_i, drift_i, dt):
    """What joint i's position barriers tighten by [rad/s²], (upper, lower): the average
    acceleration the last period's prediction missed toward a bound, drift / dt
    (:func:`velocity_drift`), while the joint moves toward that bound (or is past its margined
    value); 0 otherwise, and 0 where it would loosen a row. A barrier binds on q̈ at the
    period's start, and a light joint driven by its neighbours gains what the period's
    changing q̈ adds, period after period: a 12-joint chain's seventh joint, its barrier
    binding, approached its bound at 0.4 rad/s with a predicted +8 rad/s² and a real −5, and
    passed its limit by 2 mrad. (Only toward the bound, so that a measurement's noise divided
    by the period tightens no barrier the joint is moving away from.)"""
    if dt <= 0.0:
        return 0.0, 0.0
    missed = drift_i / dt
    up = max(missed, 0.0) if q_i > lim.q_upper[i] or dq_i > 0.0 else 0.0
    down = max(-missed, 0.0) if q_i < lim.q_lower[i] or dq_i < 0.0 else 0.0
    return up, down


@nb.njit(cache=True, error_model="numpy", inline="always")
def braking_aims(lim, i):
    """Where :func:`braking` stops joint i, (upper, lower): halfway between the margined
    bound and the physical one, so that the hold's own error (µrad) stays inside the latter."""
    return (0.5 * (lim.q_upper[i] + lim.q_upper_limit[i]),
            0.5 * (lim.q_lower[i] + lim.q_lower_limit[i]))  # fmt: skip


@nb.njit(cache=True, error_model="numpy", inline="always")
def braking(toward, room, margined, k, hold):
    """The largest acceleration toward a bound [rad/s² or m/s²] that still stops a joint
    moving toward it at ``toward`` [rad/s or m/s] within ``room`` (the distance to the point
    :func:`braking_aims` at, inside the physical bound), for a joint outside the position
    barrier's invariant set ḣ + k h >= 0 (``margined`` = h, the distance to the margined
    bound): −toward² / (2 room), a constant deceleration that ends at rest there (exact
    under the hold: the next period asks the same). ``room`` is floored at half a period's
    travel, toward · ``hold`` / 2, so that a joint at or past that point and still moving
    out is asked to stop within one period (−toward / hold) rather than by an infinite
    deceleration. +inf inside the barrier's set (toward <= k h: the barrier alone keeps
    h >= 0 from there), where the joint is at rest or moves away, and for an infinite bound.

    The exponential barrier is forward invariant only from its set: a joint moving toward
    its bound faster than k h (a start so, or a plant that overshot) was let decelerate too
    gently and passed the bound, and past it was asked back at the barrier's rate only, so
    one still moving out coasted on. At the set's edge (toward = k h) the barrier asks the
    deceleration k² h and this row less than k² h / 2, so the row takes over continuously
    (docs/limits.md has the figures)."""
    if not (toward > 0.0 and toward > k * margined) or room == np.inf:
        return np.inf
    return -toward * toward / (2.0 * max(room, 0.5 * toward * hold))


@nb.njit(cache=True, error_model="numpy", inline="always")
def recovery_cap(lim, i, k):
    """How far past its bound [rad] joint i's position barrier counts at most: q̇_max / k
    (inf without a velocity limit). A joint started far outside (h < 0) is then asked back at
    k · cap / 2 = q̇_max / 2 at most, not at k |h| / 2: a Panda's seventh joint started 234°
    past its bound was asked back at 20 rad/s against its 2.6 rad/s limit, the two rows could
    not both hold, and the QP's last stage gave each way: it came back at 10.8 rad/s.
    Inside the bound, or within the cap past it, the barrier is unchanged."""
    return lim.dq_max[i] / k


@nb.njit(cache=True, error_model="numpy")
def velocity_rate(barrier_rate, minv_ii, damping_i, dt):
    """The joint velocity row's rate (module docstring): δ / (1 − e^{−δdt}), δ = (M⁻¹D)_ii;
    1/dt without damping; the barrier rate under continuous control (dt = 0). (Scalars only:
    a record of arrays as argument costs more than the arithmetic, called once a joint.)"""
    if dt <= 0.0:
        return barrier_rate
    decay = minv_ii * damping_i * dt
    if decay > 1e-9:
        return minv_ii * damping_i / (1.0 - np.exp(-decay))
    return 1.0 / dt


@nb.njit(cache=True, error_model="numpy", inline="always")
def passes_a_limit(lim, q, dq, drift, gamma_b, psi, qdd, minv_diag, damping, u, rho, dt, tol):
    """Whether ``u`` passes any row of :func:`limit_rows` by more than ``tol`` × (1 + |d|),
    from the joint accelerations ``qdd`` it gives and the diagonal of M⁻¹ (used only where
    a joint has damping): the same rows, row by row, without building C."""
    n = q.shape[0]
    k = lim.rate
    fast = 1.0 / dt if dt > 0.0 else k
    keep = max(0.0, 1.0 - k * dt) if dt > 0.0 else 0.0
    hold = dt if dt > 0.0 else 1.0 / k
    for i in range(n):
        up, down = past_bound(lim, i, q[i], dq[i], drift[i], dt)
        pull = recovery_cap(lim, i, k)
        aim_upper, aim_lower = braking_aims(lim, i)
        if lim.q_upper[i] < np.inf:
            room = -up - 2.0 * k * dq[i] + k * k * max(lim.q_upper[i] - q[i], -pull)
            room = min(
                room,
                -up + braking(dq[i], aim_upper - q[i], lim.q_upper[i] - q[i], k, hold),
            )
            if qdd[i] - room > tol * (1.0 + abs(room)):
                return True
        if lim.q_lower[i] > -np.inf:
            room = -down + 2.0 * k * dq[i] + k * k * max(q[i] - lim.q_lower[i], -pull)
            room = min(
                room,
                -down + braking(-dq[i], q[i] - aim_lower, q[i] - lim.q_lower[i], k, hold),
            )
            if -qdd[i] - room > tol * (1.0 + abs(room)):
                return True
        vmax = lim.dq_max[i]
        if vmax < np.inf:
            rate = velocity_rate(k, minv_diag[i], damping[i], dt)
            ahead = dq[i] + drift[i]
            room = rate * (relaxed(vmax, dq[i], keep) - ahead)
            if qdd[i] - room > tol * (1.0 + abs(room)):
                return True
            room = rate * (relaxed(vmax, -dq[i], keep) + ahead)
            if -qdd[i] - room > tol * (1.0 + abs(room)):
                return True
        if u[i] - lim.u_upper[i] > tol * (1.0 + abs(lim.u_upper[i])):
            return True
        if lim.u_lower[i] - u[i] > tol * (1.0 + abs(lim.u_lower[i])):
            return True
    db = gamma_b.shape[0]
    decay = np.exp(rho * hold)
    reach = (decay - 1.0) / rho if rho != 0.0 else hold
    for j in range(db):
        ub, g = u[n + j], gamma_b[j]
        bound = lim.gamma_max[j] * turning_share(lim, psi)
        nxt = decay * g + reach * ub
        if nxt - relaxed(bound, g, keep) > tol * (1.0 + bound):
            return True
        if -nxt - relaxed(bound, -g, keep) > tol * (1.0 + bound):
            return True
        if abs(rho * g + ub) - lim.gamma_dot_max[j] > tol * (1.0 + lim.gamma_dot_max[j]):
            return True
    for j in range(psi.shape[0]):
        gs = u[n + db + j]
        room = fast * (relaxed(lim.psi_max, psi[j], keep) - psi[j])
        if gs - room > tol * (1.0 + abs(room)):
            return True
        room = fast * (relaxed(lim.psi_max, -psi[j], keep) + psi[j])
        if -gs - room > tol * (1.0 + abs(room)):
            return True
        if abs(gs) - lim.gamma_s_max > tol * (1.0 + lim.gamma_s_max):
            return True
    return False


@nb.njit(cache=True, error_model="numpy")
def turning_share(lim, psi):
    """The share of a base's speed bound kept at the steering angles ``psi`` [rad]:
    max(s, 1 − (ψ/ψ_max)²) with s = ``lim.speed_at_lock`` (1 without steering). At full lock
    the yaw rate v tan ψ / L can grow only with the speed; the bound keeps the step from
    using the speed to turn the base (:data:`STEERING_SPEED_SHARE`)."""
    share = 1.0
    for j in range(psi.shape[0]):
        frac = psi[j] / lim.psi_max
        share = min(share, max(lim.speed_at_lock, 1.0 - frac * frac))
    return share


@nb.njit(cache=True, error_model="numpy")
def clip_to_boxes(lim, n, gamma_b, rho, u):
    """u inside its bounds (the arm's inputs; the base's accelerations, |ρ γ_b + u_b| <=
    γ̇_max, a box on u_b at this γ_b; the steering rates): a QP's answer meets its rows to a
    tolerance, and for a bound on u itself the last digits can be exact. The acceleration's
    box is taken a part in 10¹² inside, so that ρ γ_b + u_b recomputed (the log's figure)
    does not pass it by a rounding."""
    for i in range(n):
        u[i] = min(max(u[i], lim.u_lower[i]), lim.u_upper[i])
    db = gamma_b.shape[0]
    for j in range(db):
        room = lim.gamma_dot_max[j] * (1.0 - 1e-12)
        if room < np.inf:
            drift = rho * gamma_b[j]
            u[n + j] = min(max(u[n + j], -room - drift), room - drift)
    for j in range(n + db, u.shape[0]):
        u[j] = min(max(u[j], -lim.gamma_s_max), lim.gamma_s_max)
