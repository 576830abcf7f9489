"""Eq. (33) with hard limits: the QP that replaces the pseudo-inverse when a limit binds.

    minimize ‖u − r‖²_W   subject to   β u = v − α   and the limit rows C u <= d
                                        (:mod:`pathfollow.control.limits`)

is eq. (33) itself while no row is violated (the step then keeps eq. 33's u, bit for bit).
When the limits and the path cannot all be met, the path's equations give way in a fixed
priority, never the limits (each stage runs only if the one before is infeasible):

====  ============================================================================
1     the path exact: every row of β u = v − α an equality
2     the speed gives way: η's row becomes a penalty w_η (β_η u − ν_η)², ξ's stay exact,
      so the output slows down (down to a stop) on the path instead of leaving it; on a
      fixed base, or a wheeled one without steering, once it waits there, the joints are
      damped (:func:`_damp_joints`), so that the arm rests too
3     the cross-track rows give way too, with a larger penalty w_ξ >> w_η; with
      ``limits.wait_out_of_reach``, one for all of them (their least squares is then
      Euclidean: the nearest point the arm can hold), and where they are not met the
      next period starts here with the joints damped (:func:`_damp_joints`), so that an
      arm whose path is out of reach waits at that point
4     the barriers give way too (the rows of the joints' positions and velocities, the
      base's speeds and the steering angle: states the inputs steer, where a limit
      cannot always be held by the inputs there are, a joint moving fast toward its
      bound with too little torque to brake, say): each is held as nearly as the input
      bounds allow, by a slack s_i >= 0 in C_i u − s_i <= d_i with a penalty linear in
      s_i (and a little squared), so that no barrier is passed to help another; the
      input bounds stay exact. Where only the base's barriers gave way (its speeds, its
      steering angle), stages 1-3 then run again, each barrier's bound moved by the
      slack it needed: the path as nearly as the barriers, held as nearly as the inputs
      allow, leave room for (a lexicographic order: the barriers, then the path); where a
      joint's did, u is stage 4's, the posture's input with the barriers held
====  ============================================================================

Stage 4 brakes as hard as the inputs allow where stages 1-3 find the barriers infeasible;
dropping the barriers there instead (as an earlier version did) let the path's penalties drive
a light wrist to 40 rad/s within a step. Its second pass (the path within the barriers as
moved) is new: before it, the step that let the barriers go let the path go too, and its
input was the posture's alone. A car-like ur5-car reversing at its speed cap, its speed
bound lowered by the steering (``limits.steering_speed_share``) faster than its
deceleration bound lets it follow, met stage 4 every 8-9 ms; each such period put the
shoulder at its torque bound and kicked the output off the path by 0.03 m/s, and the
kicks added up to 8 mm (0.21 mm with the second pass). Not where a joint's barrier gives
way: the arm, already past what its inputs can brake, then follows the posture's input
for the period, as before; with the path kept there too, PR2's torso on MuJoCo (jolted
past its velocity limit by the chassis' rocking in its first 0.25 s) passed that limit
by 1160 % instead of 502 %.

With eq. (33)'s damping active (μ² > 0, near rank loss of β), the path's rows are penalties of
weight 1/μ² from stage 1 on, which is eq. (33)'s damped inverse (push-through identity).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np
from numba.experimental import structref

from ..compiled import Buffers, StructType, buffers
from .limits import (
    HOLDING_ROWS,
    JOINT_ROWS,
    clip_to_boxes,
    holding_first,
    holding_rows,
    limit_rows,
    passes_a_limit,
    passes_holding,
    row_columns,
    row_count,
    velocity_rate,
)
from .obstacles import obstacle_rows
from .qp import INACCURATE, SOLVED, _chol_solve, _cholesky, qp_work, solve_qp

#: what :func:`constrain` did (the diagnostics' ``limit_stage``)
UNCONSTRAINED, PATH_EXACT, SPEED_RELAXED, PATH_RELAXED, LIMITS_SOFT, UNSOLVED = 0, 1, 2, 3, 4, 5

#: the penalties of the path's rows that give way, relative to W (stages 2 and 3): far above
#: W and each other, and low enough that H stays well conditioned for the solver (with 1e6 and
#: 1e9 its answers failed their own check at TIAGo's reach edge, every stage in turn)
SPEED_PENALTY, CROSS_TRACK_PENALTY = 1e4, 1e6
#: stage 4's penalty of an obstacle row's slack (relative to W and to the row's norm):
#: between the speed's and the cross-track's (:func:`_soften`)
OBSTACLE_SLACK_PENALTY = 1e5
#: stage 4's penalty of a barrier's slack, relative to W and to the row's norm: above the
#: cross-track rows' (a barrier comes before the path), within the solver's conditioning
SLACK_PENALTY = 1e8
#: the share of stage 4's barrier penalty that is quadratic in the slack: the rest is linear
#: (an exact penalty), so that a barrier the inputs cannot hold is not helped by passing
#: another. With the squared penalty alone, a Panda's second joint that could not brake in
#: time was helped through the arm's coupling by its sixth, driven to 8.5 rad/s against 2.6
SLACK_CURVATURE = 1e-4
#: stage 4's penalty of a joint velocity row's excess, relative to a position row's: a joint
#: too fast to brake before its bound passes that bound rather than have a neighbour pass its
#: velocity limit to help it through the coupling (at 1, a Panda's fourth joint was driven
#: 0.98 rad/s past its 2.175 to hold back its second; at 10, none passed, and the second's
#: overshoot grew from 11 to 25 mrad, against 60-82 mrad before stage 4 braked at all)
VELOCITY_PRIORITY = 10.0
#: a row counts as passed beyond this share of (1 + |d|)
TOLERANCE = 1e-9
#: stage 4's second pass moves each barrier that gave way by its slack and this share more
#: (and TOLERANCE): moved by the slack alone, a speed row and the acceleration bound that
#: kept it from being held left the base's input a range of width 0, which the solver,
#: within its tolerance, found infeasible (ur5-car reversing: every second pass)
SLACK_MARGIN = 0.01
#: stage 3's cross-track rows count as met while their residual is within this share of
#: |v_ξ − α_ξ| (+ 1e-9 m/s²); a step that did not meet them starts the next one at stage 3
MET_SHARE = 1e-3
#: the joints' damping penalty in stage 2 and at a path out of reach, as a share of the
#: cross-track rows' (:func:`_damp_joints`; in stage 2 at 0.01 and 0.1 of it, the UR5 at
#: its reach edge still swung at 0.06 and 0.0003 rad/s on average, the UR10 at 0.17 and 0.07)
DAMPING_SHARE = 1.0
#: and its rate k [1/s] in (q̈_i + k q̇_i)²
DAMPING_RATE = 10.0


@structref.register
class CheckWorkType(StructType):
    pass


class CheckWork(structref.StructRefProxy):
    """Buffers of :func:`passes_limits`, read by every step with the limits on (a structref:
    one reference count to read, where a record costs one an array).

    Fields: qdd (n,) q̈ of eq. (33)'s u; minv_diag (n,) the diagonal of M⁻¹ (joints with
    damping only); column (n,) scratch; and the velocity rows' correction
    (:func:`~pathfollow.control.limits.velocity_drift`): predicted (n,) [rad/s] the velocities
    the last period predicted, for the time predicted_at[0] [s] (NaN: none), drift (n,) what
    they missed, within ±drift_bound (n,), and next_velocity (n,) the prediction the step makes
    for the next period; relaxed_at (1,) [s] the time of the next period when this one's
    cross-track rows gave way and were not met (:func:`constrain` then starts there; NaN: it
    starts with the path exact), and unmet (1,) this step's verdict (1.0: not met); the
    holding rows' terms at the state (:meth:`~pathfollow.robot.arm.Arm.holding_terms`, which
    the controller calls before the law when the rows are kept): gravity (n,) G(q),
    gravity_jacobian (n, n) ∂G/∂q, gravity_curvature (n,) q̇ᵀ∇²G_i q̇."""


_CHECK_FIELDS = ["qdd", "minv_diag", "column", "predicted", "predicted_at", "drift",
                 "drift_bound", "next_velocity", "relaxed_at", "unmet", "gravity",
                 "gravity_jacobian", "gravity_curvature"]  # fmt: skip
structref.define_proxy(CheckWork, CheckWorkType, _CHECK_FIELDS)


@nb.njit(cache=True, error_model="numpy")
def _new_check(qdd, minv_diag, column, predicted, predicted_at, drift, drift_bound,
               next_velocity, relaxed_at, unmet, gravity, gravity_jacobian,
               gravity_curvature):  # fmt: skip
    return CheckWork(qdd, minv_diag, column, predicted, predicted_at, drift, drift_bound,
                     next_velocity, relaxed_at, unmet, gravity, gravity_jacobian,
                     gravity_curvature)  # fmt: skip


class HoldingBuffers(NamedTuple):
    """The holding rows' terms as :class:`CheckWork` reads them, for the controller to fill
    (:meth:`~pathfollow.robot.arm.Arm.holding_terms`)."""

    gravity: np.ndarray  # (n,) G(q) [N·m or N]
    jacobian: np.ndarray  # (n, n) ∂G/∂q
    curvature: np.ndarray  # (n,) q̇ᵀ∇²G_i q̇


def check_work(n: int, drift_bound: np.ndarray) -> tuple[CheckWork, np.ndarray, HoldingBuffers]:
    """The check's buffers, ``drift_bound`` the largest correction of a joint's velocity rows
    [rad/s]; the times by which it remembers the last period, ``predicted_at`` and
    ``relaxed_at`` in one array of two (set it to NaN to forget that period); and the
    holding rows' terms."""
    last_period = np.full(2, np.nan)
    bound = np.ascontiguousarray(drift_bound, float)
    holding = HoldingBuffers(np.zeros(n), np.zeros((n, n)), np.zeros(n))
    check = _new_check(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), last_period[:1],
                       np.zeros(n), bound, np.zeros(n), last_period[1:], np.zeros(1),
                       *holding)  # fmt: skip
    return check, last_period, holding


@structref.register
class ConstrainedWorkType(StructType):
    pass


class ConstrainedWork(Buffers):
    """Buffers of :func:`constrain`, allocated once per controller (:func:`constrained_work`):
    a structref, passed at the cost of one reference count (a record of its arrays, its QP's
    and stage 4's cost one an array on each side of every call: 55 of them).

    Fields: C (mc, ni) the limit rows and d (mc,); minv (n, n) M⁻¹; fq (n,) the joints' drift
    acceleration −M⁻¹(Cq̇ + G + Dq̇); column (max(n, ni),) scratch; W (ni, ni), the inverse of
    the W⁻¹ in use, and W_chol; H (ni, ni) and g (ni,), the objective; E (p, ni) and f (p,),
    the path's rows kept exact; nu (p,) v − α; qp, the solver's :class:`QPWork`; soft,
    stage 4's :class:`SoftWork`."""


_CONSTRAINED_FIELDS = ["C", "d", "minv", "fq", "column", "W", "W_chol", "H", "g", "E", "f", "nu",
                       "qp", "soft"]  # fmt: skip
structref.define_proxy(ConstrainedWork, ConstrainedWorkType, _CONSTRAINED_FIELDS)


@nb.njit(cache=True, error_model="numpy")
def _new_constrained(C, d, minv, fq, column, W, W_chol, H, g, E, f, nu, qp, soft):
    return ConstrainedWork(C, d, minv, fq, column, W, W_chol, H, g, E, f, nu, qp, soft)


@structref.register
class SoftWorkType(StructType):
    pass


class SoftWork(Buffers):
    """Stage 4's problem (:func:`_soften`), a structref as :class:`ConstrainedWork` is: the
    unknowns (u, s), one slack s_k a barrier row; the rows are the limits' (each barrier's
    through its slack) and then s_k >= 0.

    Fields: barriers (mb,) int, the barrier rows of :func:`limit_rows`; linear (mb,), each
    barrier's linear penalty (by W's scale and its row's norm): SLACK_PENALTY,
    VELOCITY_PRIORITY times it for a joint's velocity row, 0 for an obstacle's; H (ni + mb,
    ni + mb) and g (ni + mb,); C (mc + mb, ni + mb) and d (mc + mb,); E (1, ni + mb) and f
    (1,) (no equality: a placeholder); qp, its :class:`QPWork`."""


_SOFT_FIELDS = ["barriers", "linear", "H", "g", "C", "d", "E", "f", "qp"]
structref.define_proxy(SoftWork, SoftWorkType, _SOFT_FIELDS)


@nb.njit(cache=True, error_model="numpy")
def _new_soft(barriers, linear, H, g, C, d, E, f, qp):
    return SoftWork(barriers, linear, H, g, C, d, E, f, qp)


def barrier_rows(n: int, db: int, ds: int, holding: bool = False) -> np.ndarray:
    """The rows of :func:`limit_rows` (and :func:`holding_rows`) that bound a state the inputs
    steer (a joint's position and velocity, the base's γ_b, the steering angle, the holding
    torque), not an input itself."""
    rows = [6 * i + k for i in range(n) for k in range(4)]
    rows += [6 * n + 4 * j + k for j in range(db + ds) for k in range(2)]
    if holding:
        rows += list(holding_first(n, db, ds) + np.arange(len(HOLDING_ROWS) * n))
    return np.array(rows, np.int64)


def soft_work(n: int, db: int, ds: int, extra: int = 0, holding: bool = False) -> SoftWork:
    """Stage 4's buffers; ``extra`` obstacle rows follow the limits' (barriers too)."""
    ni, mc = n + db + ds, row_count(n, db, ds, holding) + extra
    barriers = np.concatenate((barrier_rows(n, db, ds, holding), mc - extra + np.arange(extra)))
    mb = len(barriers)
    nv = ni + mb
    qp = qp_work(nv, 1, mc + mb)
    first, last = _columns(n, db, ds, extra, holding)
    last[barriers] = ni + 1 + np.arange(mb)  # (through the row's own slack)
    slacks = ni + np.arange(mb)  # the rows s_k >= 0, each in its own column
    qp.first[:], qp.last[:] = np.concatenate((first, slacks)), np.concatenate((last, slacks + 1))
    C = np.zeros((mc + mb, nv))
    C[barriers, slacks] = -1.0
    C[mc + np.arange(mb), slacks] = -1.0
    linear = np.zeros(mb)
    for k, row in enumerate(barriers[: mb - extra]):
        velocity = row < 6 * n and JOINT_ROWS[row % 6].startswith("velocity")
        linear[k] = SLACK_PENALTY * (VELOCITY_PRIORITY if velocity else 1.0)
    return buffers(_new_soft, _SOFT_FIELDS, barriers, linear, np.zeros((nv, nv)), np.zeros(nv), C,
                   np.zeros(mc + mb), np.zeros((1, nv)), np.zeros(1), qp)  # fmt: skip


def _columns(n: int, db: int, ds: int, extra: int,
             holding: bool = False) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """:func:`row_columns` with ``extra`` obstacle rows after them, in every column."""
    first, last = row_columns(n, db, ds, holding)
    ni = n + db + ds
    return (np.concatenate((first, np.zeros(extra, np.int64))),
            np.concatenate((last, np.full(extra, ni, np.int64))))  # fmt: skip


def constrained_work(n: int, db: int, ds: int, p: int, w_inv: np.ndarray,
                     extra: int = 0, holding: bool = False) -> ConstrainedWork:  # fmt: skip
    """Buffers for an arm of n joints on a base with δb, δs inputs, p outputs; ``w_inv`` the
    controller's W⁻¹ (W is kept, inverted once); ``extra`` obstacle rows after the limits'
    (and, with ``holding``, the holding rows)."""
    ni = n + db + ds
    mc = row_count(n, db, ds, holding) + extra
    qp = qp_work(ni, p, mc)
    qp.first[:], qp.last[:] = _columns(n, db, ds, extra, holding)
    return buffers(_new_constrained, _CONSTRAINED_FIELDS, np.zeros((mc, ni)), np.zeros(mc),
                   np.zeros((n, n)), np.zeros(n), np.zeros(max(n, ni)), np.linalg.inv(w_inv),
                   np.zeros((ni, ni)), np.zeros((ni, ni)), np.zeros(ni), np.zeros((p, ni)),
                   np.zeros(p), np.zeros(p), qp, soft_work(n, db, ds, extra, holding))  # fmt: skip


@nb.njit(cache=True, error_model="numpy", inline="always")
def passes_limits(lim, check, q, dq, gamma_b, psi, m_chol, m_solved, gain, damping, rho, dt,
                  u):  # fmt: skip
    """Whether eq. (33)'s ``u`` passes a row of the
    :class:`~pathfollow.control.limits.HardLimits` ``lim`` (then :func:`constrain` replaces
    it): q̈ from one solve, checked limit by limit without building the rows. ``m_chol`` is
    M's Cholesky factor and ``m_solved[:, 0]`` M⁻¹(Cq̇ + G + Dq̇), as the robot's kinematics
    left them."""
    n = q.shape[0]
    qdd, col, diag = check.qdd, check.column, check.minv_diag
    for j in range(n):
        qdd[j] = gain[j] * u[j]
    _chol_solve(m_chol, n, qdd)
    for j in range(n):
        qdd[j] -= m_solved[j, 0]
    if damping_any(damping):
        _inverse_diagonal(m_chol, n, diag, col)
    if passes_a_limit(lim, q, dq, check.drift, gamma_b, psi, qdd, diag, damping, u, rho, dt,
                      TOLERANCE):  # fmt: skip
        return True
    if lim.holding and passes_holding(lim, check.gravity, check.gravity_jacobian,
                                      check.gravity_curvature, dq, qdd, TOLERANCE):  # fmt: skip
        return True
    for j in range(n):  # u stands: the velocities its rows predict for the next period
        rate = velocity_rate(lim.rate, diag[j], damping[j], dt)
        check.next_velocity[j] = dq[j] + qdd[j] / rate
    return False


@nb.njit(cache=True, error_model="numpy")
def constrain(lim, cw, check, beta, alpha, v, r, w_inv, w_varies, mu2, q, dq, gamma_b, psi,
              m_chol, m_solved, gain, damping, rho, dt, tracking, obstacles, obstacle_work,
              has_obstacles, relaxed, waiting, u):  # fmt: skip
    """Keep the :class:`~pathfollow.control.limits.HardLimits` ``lim``, which eq. (33)'s
    solution in ``u`` passes (:func:`passes_limits`): ``u`` is replaced by the QP's.
    ``m_chol`` and ``m_solved`` as for :func:`passes_limits`; ``w_varies``: ``w_inv`` is the
    step's own (not the controller's constant W⁻¹), and W is its inverse. ``tracking`` (a trajectory
    tracker, :mod:`pathfollow.control.tracking`): no row is preferred when they give way; stage
    2 is skipped and stage 3 weighs every row alike (a least-squares servo). With
    ``has_obstacles``, the obstacles' barrier rows (:mod:`pathfollow.control.obstacles`, their
    terms as ``obstacle_work`` has them this step) follow the limits' rows. With ``relaxed``
    (``limits.wait_out_of_reach``, and the period before gave way on the cross-track rows
    and could not meet them: a path out of the arm's reach) the stages start at 3, the
    joints are damped and η's row is left out: trying the path exact at every period there
    finds it feasible now and then, and the switch between the two solutions kept such arms
    moving at their barriers, 1-3 rad/s, instead of waiting at the nearest point they can
    hold; η's row, asking the output to go on along the path, moved them off that point.
    With ``waiting`` (the output all but stopped along its path: ``step.WAITING_SPEED``),
    stage 2 damps the joints too. Whether this step's cross-track rows were met goes into
    ``check.unmet``. Returns (stage, binding row or −1, rows active, η's shortfall
    v_η − η̈1 [m/s²])."""
    n = q.shape[0]
    p, ni = beta.shape
    col, minv, fq, nu = cw.column, cw.minv, cw.fq, cw.nu
    for c in range(n):  # M⁻¹ by columns, from the factor the kinematics made
        for j in range(n):
            col[j] = 0.0
        col[c] = 1.0
        _chol_solve(m_chol, n, col)
        for j in range(n):
            minv[j, c] = col[j]
        fq[c] = -m_solved[c, 0]
    C, d = cw.C, cw.d
    limit_rows(lim, q, dq, check.drift, gamma_b, psi, minv, fq, gain, damping, rho, dt, C, d)
    if lim.holding:  # after limit_rows' (6 a joint, 4 a base input or steering angle)
        first = 6 * n + 4 * (gamma_b.shape[0] + psi.shape[0])
        holding_rows(lim, check.gravity, check.gravity_jacobian, check.gravity_curvature, dq,
                     cw.minv, cw.fq, gain, first, C, d)  # fmt: skip
    if has_obstacles:
        first = C.shape[0] - obstacle_work.h.shape[0]
        effort = cw.column  # each input's largest magnitude inside its bounds
        db = gamma_b.shape[0]
        for j in range(n):
            effort[j] = max(abs(lim.u_lower[j]), abs(lim.u_upper[j]))
        for j in range(db):
            effort[n + j] = lim.gamma_dot_max[j] + abs(rho * gamma_b[j])
        for j in range(psi.shape[0]):
            effort[n + db + j] = lim.gamma_s_max
        obstacle_rows(obstacles, obstacle_work, cw.minv, cw.fq, gain, n, db, effort, first, C,
                      d)  # fmt: skip
    mc = C.shape[0]
    W = cw.W  # W: the constant one, or the inverse of the step's own W⁻¹ (``w_varies``: the
    # steering barrier scaled it, or its arm block is the inertia's)
    if w_varies:
        _cholesky(w_inv, ni, cw.W_chol)
        for c in range(ni):
            for j in range(ni):
                col[j] = 0.0
            col[c] = 1.0
            _chol_solve(cw.W_chol, ni, col)
            for j in range(ni):
                W[j, c] = col[j]
    scale = 0.0
    for j in range(ni):
        scale = max(scale, W[j, j])
    for i in range(p):
        nu[i] = v[i] - alpha[i]
    first_stage = PATH_RELAXED if relaxed else PATH_EXACT
    outcome, stage = _path_stages(cw, W, beta, r, mu2, scale, C, d, mc, p, first_stage,
                                  tracking, lim.wait, relaxed, waiting, gain, dq)  # fmt: skip
    x, lam, me_used = cw.qp.x, cw.qp.multipliers, _equalities(stage, p, mu2)
    if outcome != SOLVED:  # the barriers cannot all be held: as nearly as the inputs allow
        extra = obstacle_work.h.shape[0] if has_obstacles else 0
        if extra > 0:  # the path's penalties of stage 3, for _soften to keep
            _objective(cw, W, beta, r, mu2, scale, PATH_RELAXED, tracking, lim.wait, relaxed)
        outcome = _soften(cw, W, beta, r, mu2, scale, C, d, p, extra, tracking)
        x, lam, me_used = cw.soft.qp.x, cw.soft.qp.multipliers, 0
        if outcome == SOLVED and extra == 0 and _only_the_base_gave_way(cw, d, n, x):
            # then the path, as nearly as the barriers held that nearly leave room for: the
            # stages again, each barrier's bound moved by the slack it needed
            relaxed_d = cw.soft.d  # (its first mc entries: stage 4 has read them)
            for i in range(mc):
                relaxed_d[i] = d[i]
            for k in range(cw.soft.barriers.shape[0]):
                slack = x[W.shape[0] + k]
                if slack > 0.0:
                    row = cw.soft.barriers[k]
                    relaxed_d[row] += (1.0 + SLACK_MARGIN) * slack + TOLERANCE * (
                        1.0 + abs(d[row]))  # fmt: skip
            again, path_stage = _path_stages(cw, W, beta, r, mu2, scale, C, relaxed_d, mc, p,
                                             first_stage, tracking, lim.wait, relaxed,
                                             waiting, gain, dq)  # fmt: skip
            if again == SOLVED:
                x, lam = cw.qp.x, cw.qp.multipliers
                me_used = _equalities(path_stage, p, mu2)
    if outcome != SOLVED:  # (numerically lost): eq. (33)'s u inside the input bounds
        for i in range(n):
            u[i] = min(max(u[i], lim.u_lower[i]), lim.u_upper[i])
        check.unmet[0] = 0.0
        return UNSOLVED, -1, 0, 0.0
    for j in range(ni):
        u[j] = x[j]
    clip_to_boxes(lim, n, gamma_b, rho, u)
    for i in range(n):  # the velocities the rows predict for the next period
        qdd = fq[i]
        for j in range(n):
            qdd += minv[i, j] * gain[j] * u[j]
        rate = velocity_rate(lim.rate, minv[i, i], damping[i], dt)
        check.next_velocity[i] = dq[i] + qdd / rate
    # the binding row: the largest multiplier, by the row's norm (the inequalities'
    # multipliers follow the exact rows')
    binding, strongest, active = -1, 0.0, 0
    for i in range(mc):
        mult = lam[me_used + i]
        if mult > 0.0:
            active += 1
            norm = 0.0
            for j in range(ni):
                norm += C[i, j] * C[i, j]
            weight = mult * np.sqrt(norm)
            if weight > strongest:
                binding, strongest = i, weight
    achieved = alpha[0]
    for j in range(ni):
        achieved += beta[0, j] * u[j]
    unmet = lim.wait and stage >= PATH_RELAXED and not _cross_track_met(cw, beta, u)
    check.unmet[0] = 1.0 if unmet else 0.0  # (only waiting at a path out of reach reads it)
    return stage, binding, active, v[0] - achieved


@nb.njit(cache=True, error_model="numpy")
def _only_the_base_gave_way(cw, d, n, x):
    """Whether stage 4's solution ``x`` let only the base's barriers go (its speeds, its
    steering angle: rows 6n on, before the holding rows), no joint's (a slack beyond
    TOLERANCE · (1 + |d|) counts)."""
    barriers = cw.soft.barriers
    ni = cw.W.shape[0]
    base_rows = 6 * n + 4 * (ni - n)  # (4 rows an input past the arm's: δb + δs of them)
    gave_way = False
    for k in range(barriers.shape[0]):
        row = barriers[k]
        if x[ni + k] > TOLERANCE * (1.0 + abs(d[row])):
            if row < 6 * n or row >= base_rows:
                return False
            gave_way = True
    return gave_way


@nb.njit(cache=True, error_model="numpy")
def _path_stages(cw, W, beta, r, mu2, scale, C, d, mc, p, first_stage, tracking, uniform,
                 relaxed, waiting, gain, dq):  # fmt: skip
    """Stages 1-3 (module docstring) from ``first_stage`` on, the rows C u <= d hard, until
    one is feasible: returns (the solver's outcome, the stage), ``cw.qp`` the solution; the
    stage after 3 (LIMITS_SOFT) when none is."""
    stage = first_stage
    outcome = -1
    while stage <= PATH_RELAXED:
        me = _objective(cw, W, beta, r, mu2, scale, stage, tracking, uniform, relaxed)
        if (waiting and stage == SPEED_RELAXED) or (relaxed and stage == PATH_RELAXED):
            _damp_joints(cw, gain, dq, DAMPING_RATE, scale)
        outcome, _ = solve_qp(cw.H, cw.g, cw.E, cw.f, me, C, d, mc, TOLERANCE, 8 * (mc + p),
                              cw.qp)  # fmt: skip
        if outcome == SOLVED:
            break
        stage += 2 if tracking and stage == PATH_EXACT else 1
    return outcome, stage


@nb.njit(cache=True, error_model="numpy")
def _damp_joints(cw, gain, dq, rate, scale):
    """Stage 2 on a fixed base, or a wheeled one without steering, once the output waits (the speed
    given way: a limit stops it on its path; ``step.WAITING_SPEED``), and stage 3 at a path out of
    reach: a penalty DAMPING_SHARE · w_ξ on each joint's (q̈_i + k q̇_i)², q̈ = M⁻¹A u + f_q, into
    cw.H and cw.g: zero at rest, so the point where the output waits stays where it is, and it takes
    away the bang-bang between a joint's barriers there. In stage 3 the cross-track rows' residual
    drives it (their gradient in u flips sign with q̇ near a stretched arm's singularity); in stage
    2, with the cross-track rows exact, the joints' motion that leaves the output where it is (the
    null space, the posture's pull against the barriers): at the edge of their reach the UR5, UR10,
    Z1 and Kinova held their tools still on the path while their joints swung at up to 2.9 rad/s
    (0.3-1.1 rad/s on average), the inputs at their bounds. The cross-track rows, exact there, are
    not moved by it; η's row, a penalty 100 times lighter, is held back by it while the joints move,
    which is what stage 2 is for."""
    n = dq.shape[0]
    H, g, minv, fq = cw.H, cw.g, cw.minv, cw.fq
    for i in range(n):
        norm = 0.0
        for j in range(n):
            norm += (minv[i, j] * gain[j]) ** 2
        weight = DAMPING_SHARE * CROSS_TRACK_PENALTY * scale / max(norm, 1e-300)
        target = -rate * dq[i] - fq[i]
        for a in range(n):
            ra = minv[i, a] * gain[a]
            g[a] -= weight * ra * target
            for b in range(n):
                H[a, b] += weight * ra * minv[i, b] * gain[b]


@nb.njit(cache=True, error_model="numpy")
def _cross_track_met(cw, beta, u):
    """Whether u meets the cross-track rows β_ξ u = v_ξ − α_ξ (rows 1 …) to ``MET_SHARE``."""
    p, ni = beta.shape
    nu = cw.nu
    residual, wanted = 0.0, 0.0
    for i in range(1, p):
        r = -nu[i]
        for j in range(ni):
            r += beta[i, j] * u[j]
        residual += r * r
        wanted += nu[i] * nu[i]
    return np.sqrt(residual) <= MET_SHARE * np.sqrt(wanted) + 1e-9


@nb.njit(cache=True, error_model="numpy")
def _soften(cw, W, beta, r, mu2, scale, C, d, p, obstacle_rows, tracking):
    """Stage 4 (module docstring): ‖u − r‖²_W and, for each barrier row k, a slack s_k >= 0
    of penalty ``SLACK_PENALTY`` · scale · (σ_k + ``SLACK_CURVATURE`` σ_k² / 2), σ_k =
    s_k / ‖C_k‖ the row's excess by its norm, the input bounds exact. Linear in σ_k (an
    exact penalty), a barrier that cannot be held is not traded for another's excess: with
    the square alone, the larger a barrier's slack the more it paid to pass its neighbours'
    (a Panda's second joint, too fast to brake, was helped through the arm's coupling by its
    sixth, driven to 8.5 rad/s against 2.6 rad/s). The path's rows are left
    out: with them, a cross-track error large enough outweighs any penalty, and the barriers
    come first. Always feasible (the input bounds are); returns the solver's outcome,
    INACCURATE taken as solved (the step clips u to its bounds).

    The last ``obstacle_rows`` rows are the obstacles' (a margin, the clearance, more than a
    physical bound): with any, the path's rows stay as stage 3's penalties and an obstacle
    row's slack costs ``OBSTACLE_SLACK_PENALTY``, below the cross-track's and above the
    speed's: the output slows down, and cuts into the clearance rather than leave the path."""
    sw = cw.soft
    ni = W.shape[0]
    H, g = sw.H, sw.g
    nv = g.shape[0]
    for a in range(nv):
        for b in range(nv):
            H[a, b] = 0.0
        g[a] = 0.0
    _posture_objective(W, r, H, g)
    mc = C.shape[0]
    soft_C, soft_d, barriers, linear = sw.C, sw.d, sw.barriers, sw.linear
    for i in range(mc):
        for j in range(ni):
            soft_C[i, j] = C[i, j]
        soft_d[i] = d[i]
    for k in range(barriers.shape[0]):
        row = barriers[k]
        soft_d[mc + k] = 0.0  # s_k >= 0
        norm = 0.0
        for j in range(ni):
            norm += C[row, j] * C[row, j]
        # (a row without a bound, d = +inf, or without inputs, C_k = 0: the slack stays 0)
        norm = norm if norm > 1e-12 else 1.0
        if row < mc - obstacle_rows:  # a limit: the row's excess (by its norm) in the first
            g[ni + k] = linear[k] * scale / np.sqrt(norm)  # power, and a little squared
            H[ni + k, ni + k] = SLACK_PENALTY * SLACK_CURVATURE * scale / norm
        else:
            H[ni + k, ni + k] = OBSTACLE_SLACK_PENALTY * scale / norm
    if obstacle_rows > 0:  # the path's rows as stage 3's penalties
        path_H, path_g = cw.H, cw.g  # (_objective wrote them there: the same numbers)
        for a in range(ni):
            g[a] = path_g[a]
            for b in range(ni):
                H[a, b] = path_H[a, b]
    rows = mc + barriers.shape[0]
    outcome, _ = solve_qp(H, g, sw.E, sw.f, 0, soft_C, soft_d, rows, TOLERANCE, 8 * (rows + p),
                          sw.qp)  # fmt: skip
    return SOLVED if outcome == INACCURATE else outcome


@nb.njit(cache=True, error_model="numpy")
def damping_any(damping):
    for i in range(damping.shape[0]):
        if damping[i] != 0.0:
            return True
    return False


@nb.njit(cache=True, error_model="numpy")
def _inverse_diagonal(L, n, out, z):
    """diag(M⁻¹) = the squared column norms of L⁻¹, for M = L Lᵀ: z = L⁻¹ e_c by a forward
    solve from row c down (its entries above c are 0); ``z`` (>= n,) is scratch."""
    for c in range(n):
        z[c] = 1.0 / L[c, c]
        acc = z[c] * z[c]
        for i in range(c + 1, n):
            v = 0.0
            for m in range(c, i):
                v -= L[i, m] * z[m]
            z[i] = v / L[i, i]
            acc += z[i] * z[i]
        out[c] = acc


@nb.njit(cache=True, error_model="numpy")
def _equalities(stage, p, mu2):
    """How many of the path's rows are exact equalities in ``stage``."""
    if mu2 > 0.0 or stage >= PATH_RELAXED:
        return 0
    if stage == SPEED_RELAXED:
        return p - 1
    return p


@nb.njit(cache=True, error_model="numpy")
def _posture_objective(W, r, H, g):
    """‖u − r‖²_W as ½uᵀHu + gᵀu (constant dropped) into H's and g's leading ni block."""
    ni = W.shape[0]
    for a in range(ni):
        acc = 0.0
        for b in range(ni):
            H[a, b] = W[a, b]
            acc -= W[a, b] * r[b]
        g[a] = acc


@nb.njit(cache=True, error_model="numpy")
def _objective(cw, W, beta, r, mu2, scale, stage, tracking, uniform, waiting):
    """H, g and the exact rows (E, f) of ``stage``; returns their number. Row 0 of β is η's,
    the others ξ's; a penalty w (βᵢ u − νᵢ)² adds w βᵢᵀβᵢ to H and −w βᵢ νᵢ to g. With
    ``tracking``, stage 3's rows share one weight (the largest row's norm sets it); with
    ``uniform`` (``limits.wait_out_of_reach``), stage 3's cross-track rows do (their largest
    norm), else each row's weight is scaled by its own norm; ``waiting`` (stage 3 held at a
    path out of reach) leaves η's row out."""
    p, ni = beta.shape
    H, g, E, f, nu = cw.H, cw.g, cw.E, cw.f, cw.nu
    _posture_objective(W, r, H, g)
    me = 0
    largest, largest_xi = 1e-300, 1e-300
    for i in range(p):
        norm = 0.0
        for j in range(ni):
            norm += beta[i, j] * beta[i, j]
        largest = max(largest, norm)
        if i > 0:
            largest_xi = max(largest_xi, norm)
    for i in range(p):
        norm = 0.0
        for j in range(ni):
            norm += beta[i, j] * beta[i, j]
        norm = max(norm, 1e-300)
        if tracking and stage >= PATH_RELAXED:
            weight = CROSS_TRACK_PENALTY * scale / largest
            if mu2 > 0.0:
                weight = min(weight, 1.0 / mu2)
        elif i == 0 and stage >= SPEED_RELAXED:
            weight = 0.0 if waiting else SPEED_PENALTY * scale / norm
            if mu2 > 0.0:
                weight = min(weight, 1.0 / mu2)
        elif i > 0 and stage >= PATH_RELAXED:
            weight = CROSS_TRACK_PENALTY * scale / (largest_xi if uniform else norm)
            if mu2 > 0.0:
                weight = min(weight, 1.0 / mu2)
        elif mu2 > 0.0:
            weight = 1.0 / mu2
        else:
            for j in range(ni):
                E[me, j] = beta[i, j]
            f[me] = nu[i]
            me += 1
            continue
        for a in range(ni):
            g[a] -= weight * beta[i, a] * nu[i]
            for b in range(ni):
                H[a, b] += weight * beta[i, a] * beta[i, b]
    return me
