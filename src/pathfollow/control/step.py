"""The compiled control step, as the paper's block diagram (Fig. 2), on named records.

    measurement, Pinocchio's ArmTerms ─► output_kinematics (y, ẏ, a, B)       robot/model.py
      ─► chart_kernel (η1, η2, ξ1, ξ2, Dφ, drift)                             path/chart.py
      ─► alpha_beta (α, β, eqs. 23-24)                                         linearization.py
      ─► tangential_reference, transversal_loop, lyapunov_redesign (v)         loops.py, robust.py
      ─► preferred_input, carry (r, eqs. 31-32), resolve (u, eq. 33)           redundancy.py
      ─► the controller's next states: γ_b by eq. (8), the integrals

What the step reads is one :class:`StepPlan` (a numba structref: one pointer to pass, however
many records it holds): the path (:class:`~pathfollow.path.chart.ChartData`), the robot
(:class:`~pathfollow.robot.model.RobotData`), the :class:`Gains`, the
:class:`~pathfollow.control.loops.Reference`, the :class:`~pathfollow.control.redundancy.Limits`,
W⁻¹, and a :class:`StepWork` of buffers allocated once. What it writes is ``work.u``,
``work.gamma_out`` and the flat ``work.diagnostics``, whose fields are :data:`DIAGNOSTICS`.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np
from numba.experimental import structref

from ..compiled import StructType
from ..layout import Field, offsets, offsets_type, size
from ..path.chart import CHART_FIELDS, ChartData, chart_kernel, chart_offsets
from ..robot.arm import ArmTerms, ToolFrame
from ..robot.base import sigma_matrix
from ..robot.model import (
    KinematicsWork,
    RobotData,
    output_kinematics,
    tool_jacobian,
    tool_terms,
)
from .constrained import (
    PATH_RELAXED,
    SPEED_RELAXED,
    UNCONSTRAINED,
    UNSOLVED,
    CheckWork,
    ConstrainedWork,
    constrain,
    passes_limits,
)
from .limits import HardLimits, velocity_drift
from .linearization import alpha_beta
from .loops import Reference, tangential_reference, transversal_loop
from .obstacles import (
    ObstacleData,
    ObstacleWork,
    chain_points,
    obstacle_terms,
    passes_an_obstacle,
)
from .records import structref_of
from .redundancy import (
    Limits,
    base_sigma_min,
    carry,
    inertia_weights,
    preferred_input,
    redundancy_work,
    resolve,
    steering_weights,
)
from .robust import RobustTerm, lyapunov_redesign
from .tracking import TRACK_TRAJECTORY, tracking_loop


class Gains(NamedTuple):
    """The loops' gains (:mod:`pathfollow.control.loops`) and the step's other constants."""

    rho: float  # ρ of eq. (8) [1/s]
    k0: float  # ∫ξ1 gain (0 without integral action)
    k1: float  # ξ1 gain
    k2: float  # ξ2 gain
    kp: float  # speed loop, proportional
    ki: float  # speed loop, integral
    k_stop: float  # brake onto a target [1/s]
    eps2: float  # ε² of the damped inverse
    approach_speed: float  # [m/s], 0 = off
    robust: RobustTerm
    #: > 0: the arm's block of W⁻¹ is M(q) times this [1/(kg·m²)] at every step, the
    #: inertia-weighted W (redundancy.inertia_weights); 0: W is the constant one
    inertia_weight: float = 0.0


class StateArrays(NamedTuple):
    """The controller's state as the compiled step reads and advances it (each scalar a
    one-element array, so that the step writes it in place): see
    :class:`pathfollow.control.ControllerState`."""

    gamma_b: np.ndarray  # (δb,)
    xi_integral: np.ndarray  # (p − 1,)
    speed_integral: np.ndarray  # (1,) [m]
    t: np.ndarray  # (1,) [s]
    lam: np.ndarray  # (1,) [m]; NaN before the first step
    s_ref: np.ndarray  # (1,) [m]: the tracked point's arc length (reference = "trajectory")
    mu_ref: np.ndarray  # (1,) [m]: its spline parameter; NaN before the first step
    base_held: np.ndarray  # (1,): 1 while the base reports it cannot move (the arm alone)
    speed_bound: np.ndarray  # (1,) [m/s]: the speed governor's bound on |η2ref|; NaN: none
    speed_bound_row: np.ndarray  # (1,): the limit row that set it (−1: none by name)


@structref.register
class StateType(StructType):
    pass


class StateRef(structref.StructRefProxy):
    """:class:`StateArrays` as a structref, the plan's (:mod:`~pathfollow.control.records`)."""


structref.define_proxy(StateRef, StateType, list(StateArrays._fields))


@nb.njit(cache=True, error_model="numpy")
def _state_ref(*fields):
    return StateRef(*fields)


#: The step's diagnostics, in order: the flat record the step writes, the log's columns.
DIAGNOSTICS = (
    Field("lam", "1", "m", "λ*, the closest-point parameter"),
    Field("eta1", "1", "m", "η1, arc length along the path"),
    Field("eta2", "1", "m/s", "η2, the tangential speed"),
    Field("xi1", "m", "m", "ξ1, the cross-track errors"),
    Field("xi2", "m", "m/s", "ξ2, their rates"),
    Field("v_eta", "1", "m/s²", "v of the tangential loop (PF2)"),
    Field("v_xi", "m", "m/s²", "v of the transversal loops (PF1)"),
    Field("sigma_min_beta", "1", "", "σ_min(β), the linearization's conditioning"),
    Field("in_tube", "1", "", "1 inside the chart's tube", True),
    Field("tube_margin", "1", "", "1 − κξ¹ (Frenet frame)"),
    Field("eta2_ref", "1", "m/s", "η2ref, the speed reference"),
    Field("speed_error", "1", "m/s", "η2 − η2ref"),
    Field("mu2", "1", "", "μ², the damping of the inverse (0 = exact eq. 33)"),
    Field("y", "p", "m", "the output y (eq. 6), as the controller sees it"),
    Field("ydot", "p", "m/s", "ẏ"),
    Field("alpha", "p", "m/s²", "α of eq. (23)"),
    Field("speed_integral", "1", "m", "∫(η2 − η2ref) after the step (η2ref as governed)"),
    Field("sigma_min_base", "1", "", "σ_min of β's base and steering columns"),
    Field("xi_integral", "m", "m·s", "∫ξ1 after the step (three transversal poles)"),
    Field(
        "limit_stage",
        "1",
        "",
        "0 eq. (33); 1 limits held, path exact; 2 speed relaxed; "
        "3 cross-track relaxed; 4 barriers soft (held as nearly as the inputs allow); 5 unsolved",
    ),
    Field(
        "binding_limit",
        "1",
        "",
        "the limit row with the largest multiplier (−1: none; "
        "while the speed governor bounds η2ref, the row that set the bound)",
    ),
    Field("active_limits", "1", "", "how many limit rows are active"),
    Field("eta_shortfall", "1", "m/s²", "v_η − η̈1: the tangential acceleration a limit took"),
    Field(
        "speed_limited",
        "1",
        "",
        "1 when a limit slowed the output (η's row relaxed, or the speed governor bounds η2ref)",
        True,
    ),
    Field("s_ref", "1", "m", "reference = 'trajectory': the tracked point's arc length s(t)"),
    Field(
        "eta2_governed",
        "1",
        "m/s",
        "the reference the speed loop tracks: η2ref, or less "
        "while the speed governor bounds it (a limit slowed the output)",
    ),
)


DiagnosticsOffsets = offsets_type("DiagnosticsOffsets", DIAGNOSTICS, __name__)


@structref.register
class StepWorkType(StructType):
    pass


class StepWork(structref.StructRefProxy):
    """Buffers of one controller, allocated once (:func:`step_work`). The step's outputs are
    views into one flat ``output`` (diagnostics, u, γ_b to send, γ_b after the step), so that
    one copy hands them all to Python.

    Fields: y, ydot, a (p,), B (p, ni) of the output; chart (:data:`CHART_FIELDS`); alpha
    (p,), beta (p, ni), v (p,), r (ni,); the ``kinematics`` and ``redundancy`` records; u
    (ni,), (u_m, u_b, γ_s) of eq. (33); gamma_out (2, δb), γ_b to send (half a period
    ahead) and γ_b after the step; diagnostics (:data:`DIAGNOSTICS`); output.

    A numba structref, not a record of arrays: the step reads it at the cost of one reference
    count, where a record costs one an array (25 here)."""


_WORK_FIELDS = ["y", "ydot", "a", "B", "chart", "alpha", "beta", "v", "r", "kinematics",
                "redundancy", "u", "gamma_out", "diagnostics", "output"]  # fmt: skip
structref.define_proxy(StepWork, StepWorkType, _WORK_FIELDS)


@nb.njit(cache=True, error_model="numpy")
def _new_work(y, ydot, a, B, chart, alpha, beta, v, r, kinematics, redundancy, u, gamma_out,
              diagnostics, output):  # fmt: skip
    return StepWork(y, ydot, a, B, chart, alpha, beta, v, r, kinematics, redundancy, u,
                    gamma_out, diagnostics, output)  # fmt: skip


def step_work(p: int, ni: int, kinematics: KinematicsWork, db: int) -> tuple[StepWork, np.ndarray]:
    """The buffers of a controller with p outputs, ni inputs and δb base inputs, and their
    flat ``output`` (diagnostics, u, γ_b to send, γ_b after the step)."""
    nd = size(DIAGNOSTICS, p)
    output = np.zeros(nd + ni + 2 * db)
    work = _new_work(
        np.zeros(p), np.zeros(p), np.zeros(p), np.zeros((p, ni)), np.zeros(size(CHART_FIELDS, p)),
        np.zeros(p), np.zeros((p, ni)), np.zeros(p), np.zeros(ni), kinematics,
        redundancy_work(p, ni), output[nd : nd + ni], output[nd + ni :].reshape(2, db),
        output[:nd], output,
    )  # fmt: skip
    return work, output


@structref.register
class StepPlanType(StructType):
    pass


class StepPlan(structref.StructRefProxy):
    """Everything the compiled step reads, passed as one pointer. Build it with
    :func:`make_plan`; Python keeps the records it built it from."""


_PLAN_FIELDS = ["chart", "chart_offsets", "robot", "gains", "reference", "limits", "hard",
                "hard_on", "check", "constrained", "w_inv", "offsets", "work", "mass", "nle",
                "joint_jacobians", "support", "tool", "state", "trial", "obstacles",
                "obstacle_work", "has_obstacles"]  # fmt: skip
structref.define_proxy(StepPlan, StepPlanType, _PLAN_FIELDS)


@nb.njit(cache=True, error_model="numpy")
def _new_plan(chart, chart_lay, robot, gains, reference, limits, hard, hard_on, check,
              constrained, w_inv, lay, work, mass, nle, joint_jacobians, support, tool, state,
              trial, obstacles, obstacle_work, has_obstacles):  # fmt: skip
    return StepPlan(chart, chart_lay, robot, gains, reference, limits, hard, hard_on, check,
                    constrained, w_inv, lay, work, mass, nle, joint_jacobians, support, tool,
                    state, trial, obstacles, obstacle_work, has_obstacles)  # fmt: skip


def make_plan(
    chart: ChartData, robot: RobotData, gains: Gains, reference: Reference, limits: Limits,
    hard: HardLimits, check: CheckWork, constrained: ConstrainedWork, w_inv: np.ndarray,
    work: StepWork, mass: np.ndarray, nle: np.ndarray, joint_jacobians: np.ndarray,
    support: np.ndarray, tool: ToolFrame, state: StateArrays, trial: StateArrays,
    obstacles: ObstacleData, obstacle_work: ObstacleWork,
) -> StepPlan:  # fmt: skip
    """The plan of one controller. ``mass``, ``nle`` and ``joint_jacobians`` are the views
    of Pinocchio's M, Cq̇ + G and data.J that :meth:`~pathfollow.robot.arm.Arm.law_terms`
    writes in place
    (``support`` and ``tool``: the arm's :attr:`~pathfollow.robot.arm.Arm.support` and
    :attr:`~pathfollow.robot.arm.Arm.tool_frame`); ``state`` the
    controller's own, ``trial`` the one an evaluation reads (:func:`control_law`).

    The hard limits' records are fields of their own, read only when the limits are on
    (``hard_on``), and the QP's only by :func:`limited_law`: reading a record of arrays costs
    a reference count per array, and a step that binds no limit should not pay for them."""
    p = chart.coeffs.shape[2]  # the output dimension
    lay = offsets(DiagnosticsOffsets, DIAGNOSTICS, p)
    # (each record as a structref of the same arrays: records.py)
    return _new_plan(structref_of(chart), chart_offsets(p), structref_of(robot), gains,
                     structref_of(reference), structref_of(limits), structref_of(hard),
                     bool(hard.enabled), check, constrained, w_inv, lay, work, mass, nle,
                     joint_jacobians, support, structref_of(tool), _state_ref(*state),
                     _state_ref(*trial), structref_of(obstacles), structref_of(obstacle_work),
                     bool(obstacles.kind.shape[0] > 0))  # fmt: skip


#: what :func:`control_law` and :func:`limited_law` return
NOT_FINITE, FINITE, LIMITED = 0, 1, 2


def variant(tracking: bool, obstacles: bool) -> tuple[bool | None, bool | None]:
    """:func:`control_law`'s last two arguments for a controller that tracks a trajectory
    (``tracking``) and has obstacles (``obstacles``): True, or None for a branch the compiled
    law leaves out."""
    return (True if tracking else None), (True if obstacles else None)


@nb.njit(cache=True, error_model="numpy")
def control_law(plan, evaluation, q, dq, base, psi, dt, tracking, obstacles):
    """One evaluation of the control law after Pinocchio's pass
    (:meth:`~pathfollow.robot.arm.Arm.law_terms`: M, Cq̇ + G, the joints' Jacobians and the
    tool frame's joint read where it wrote them): writes ``plan.work``'s u (eq. 33),
    diagnostics and ``gamma_out`` (γ_b to send, dt/2 ahead, and γ_b after dt, both by eq. 8
    with u_b held; the integrals after dt go into the diagnostics).

    ``tracking`` and ``obstacles`` choose what is compiled (:func:`variant`): None leaves the
    trajectory tracker's branch, or the obstacles' check, out of the compiled code (numba
    prunes a branch on ``is None`` before typing it), True keeps it. A path follower without
    obstacles, the common run, so never compiles the tracker or the obstacles' check.

    A step (``evaluation`` False) reads the plan's own state and, when the result is finite,
    advances it by dt; an evaluation reads ``plan.trial`` and advances nothing. Returns
    :data:`FINITE` or :data:`NOT_FINITE` (η1, η2 and u), or :data:`LIMITED` when eq. (33)'s u
    passes a hard limit: then :func:`limited_law` finishes the step (compiled only for a run
    that needs it)."""
    state = plan.trial if evaluation else plan.state
    w, g, lay, cl = plan.work, plan.gains, plan.offsets, plan.chart_offsets
    kin = w.kinematics
    position, rotation, jacobian, jdq = kin.position, kin.rotation, kin.jacobian, kin.jdq
    tool_terms(plan.tool, position, rotation, jdq)
    tool_jacobian(plan.joint_jacobians, plan.support, position, jacobian)
    arm = ArmTerms(position, rotation, jacobian, jdq, plan.mass, plan.nle)
    gamma_b, xi_integral = state.gamma_b, state.xi_integral
    speed_integral, t, lam = state.speed_integral[0], state.t[0], state.lam[0]
    p = w.y.shape[0]
    m = p - 1
    output_kinematics(plan.robot, arm, dq, base, psi, gamma_b, g.rho, w.kinematics,
                      w.y, w.ydot, w.a, w.B)  # fmt: skip
    if state.base_held[0] != 0.0:  # the base cannot move: its inputs act on nothing
        for i in range(p):
            for j in range(q.shape[0], w.B.shape[1]):
                w.B[i, j] = 0.0
    ch = w.chart
    chart_kernel(plan.chart, cl, w.y, w.ydot, lam, ch)
    alpha_beta(ch[cl.jacobian : cl.jacobian + p * p], ch[cl.drift : cl.drift + p], w.a, w.B,
               w.alpha, w.beta)  # fmt: skip

    eta1, eta2 = ch[cl.eta1], ch[cl.eta2]
    xi1, xi2 = ch[cl.xi1 : cl.xi1 + m], ch[cl.xi2 : cl.xi2 + m]
    v = w.v
    v_xi = v[1:]
    d = w.diagnostics
    integrand = xi1
    if tracking is not None:  # the timed point σ(s(t)) instead of the path (control/tracking.py)
        if state.mu_ref[0] != state.mu_ref[0]:  # the first step: the point is the closest one
            arc = plan.chart.arc  # (an open path's η1 runs past its ends: the end point)
            start = eta1 if plan.chart.period > 0.0 else min(max(eta1, arc[0]), arc[-1])
            state.s_ref[0], state.mu_ref[0] = start, ch[cl.lam]
        integrand = w.r[:m]  # (a scratch for the normal errors: r is written below)
        ref, ref_dot, mu = tracking_loop(
            plan.chart, plan.reference, g, t, state.s_ref[0], state.mu_ref[0], w.y, w.ydot,
            ch[cl.jacobian : cl.jacobian + p * p], ch[cl.drift : cl.drift + p], xi_integral, v,
            integrand,
        )  # fmt: skip
        d[lay.s_ref] = state.s_ref[0] + dt * ref
        state.mu_ref[0] = mu  # (a warm start only: the next step's Newton begins there)
        asked = ref
        hold = False
    else:
        ref, ref_dot = tangential_reference(t, eta1, eta2, plan.reference, g.k_stop)
        asked = ref
        bound = state.speed_bound[0]
        if abs(ref) > bound:  # (NaN: no bound)
            ref = bound if ref > 0.0 else -bound
            ref_dot = SPEED_RECOVERY if ref > 0.0 else -SPEED_RECOVERY
        v[0] = ref_dot - g.kp * (eta2 - ref) - g.ki * speed_integral
        hold = transversal_loop(xi_integral, xi1, xi2, g.k0, g.k1, g.k2, g.approach_speed, v_xi)
        if g.robust.bound > 0.0:
            lyapunov_redesign(xi_integral, xi1, xi2, g.robust, v_xi)
        d[lay.s_ref] = 0.0
    err = eta2 - ref
    for j in range(m):
        d[lay.xi_integral + j] = xi_integral[j] + (0.0 if hold else dt * integrand[j])

    limits = plan.limits
    preferred_input(q, dq, psi, limits, w.r)
    # the base's carry yields (eq. 32's zero) while the speed governor holds the output back:
    # a limit bound it, and the arm has no room left to cancel a base that the carry moves
    # (TriFinger's finger on a car-like base left its path by 43 mm, its base shuttling)
    if not np.isfinite(state.speed_bound[0]):
        carry(limits, base, gamma_b, psi, plan.robot.wheelbase, g.rho, w.y, w.ydot, q.shape[0], w.r)
    w_inv = plan.w_inv
    if psi.shape[0] > 0:
        w_inv = steering_weights(plan.w_inv, psi, limits.steering_limit, w.redundancy.w_inv)
    if g.inertia_weight > 0.0:
        w_inv = inertia_weights(w_inv, plan.mass, g.inertia_weight, w.redundancy.w_inv)
    sigma_min, mu2 = resolve(w.beta, w.alpha, v, w.r, w_inv, g.eps2, w.redundancy, w.u)

    d[lay.lam] = ch[cl.lam]
    d[lay.eta1] = eta1
    d[lay.eta2] = eta2
    d[lay.v_eta] = v[0]
    for j in range(m):
        d[lay.xi1 + j] = xi1[j]
        d[lay.xi2 + j] = xi2[j]
        d[lay.v_xi + j] = v_xi[j]
    d[lay.sigma_min_beta] = sigma_min
    d[lay.in_tube] = ch[cl.in_tube]
    d[lay.tube_margin] = ch[cl.tube_margin]
    d[lay.eta2_ref] = asked
    d[lay.eta2_governed] = ref
    d[lay.speed_error] = eta2 - asked
    d[lay.mu2] = mu2
    for j in range(p):
        d[lay.y + j] = w.y[j]
        d[lay.ydot + j] = w.ydot[j]
        d[lay.alpha + j] = w.alpha[j]
    d[lay.speed_integral] = speed_integral + dt * err
    d[lay.sigma_min_base] = base_sigma_min(w.beta, q.shape[0], w.redundancy.base_gram)
    if plan.hard_on:  # the limits: a QP (limited_law) when eq. (33)'s u passes one
        kin, robot, check = w.kinematics, plan.robot, plan.check
        if dt > 0.0 and not evaluation and check.predicted_at[0] == t:  # the period before
            velocity_drift(dq, check.predicted, check.drift_bound, check.drift)
        else:
            for j in range(q.shape[0]):
                check.drift[j] = 0.0
        if passes_limits(plan.hard, plan.check, q, dq, gamma_b, psi, kin.cholesky, kin.solved,
                         robot.gain, robot.damping, g.rho, dt, w.u):  # fmt: skip
            return LIMITED
        # the obstacles' barriers, their terms from obstacle_stage (control/obstacles.py)
        if obstacles is not None and passes_an_obstacle(
            plan.obstacles, plan.obstacle_work, check.qdd, w.u, q.shape[0], gamma_b.shape[0],
            1e-9,
        ):  # fmt: skip
            return LIMITED
    return _close(plan, state, dt, UNCONSTRAINED, -1, 0, 0.0, not evaluation)


@nb.njit(cache=True, error_model="numpy")
def obstacle_stage(plan, evaluation, q, dq, base, psi, dt):
    """The obstacles' terms for :func:`control_law`'s check and :func:`limited_law`'s rows at
    this state (:func:`~pathfollow.control.obstacles.obstacle_terms`): run before the law when
    the plan has obstacles, a kernel of its own so that a run without any never compiles it."""
    state = plan.trial if evaluation else plan.state
    kin, robot = plan.work.kinematics, plan.robot
    sigma_matrix(robot.base_kind, robot.wheelbase, psi, kin.sigma, kin.dsigma)
    chain_points(plan.obstacles, q, plan.obstacle_work.points)
    obstacle_terms(plan.obstacles, plan.obstacle_work, state.t[0], base, psi, state.gamma_b,
                   plan.gains.rho, dt, kin.sigma, kin.dsigma, dq, robot.mount_rotation,
                   robot.mount_translation, True)  # fmt: skip


@nb.njit(cache=True, error_model="numpy")
def limited_law(plan, evaluation, q, dq, psi, dt):
    """The end of :func:`control_law`'s step (or evaluation) when it returned
    :data:`LIMITED`, at the same state and arguments: the limits' QP
    (:func:`~pathfollow.control.constrained.constrain`) replaces u, then the step closes as
    :func:`control_law` would. Returns :data:`FINITE` or :data:`NOT_FINITE`."""
    state = plan.trial if evaluation else plan.state
    w, g, kin, robot = plan.work, plan.gains, plan.work.kinematics, plan.robot
    varies = psi.shape[0] > 0 or g.inertia_weight > 0.0  # W⁻¹ is the step's own
    w_inv = w.redundancy.w_inv if varies else plan.w_inv  # as control_law used it
    mu2 = w.diagnostics[plan.offsets.mu2]
    relaxed = plan.hard.wait and not evaluation and plan.check.relaxed_at[0] == state.t[0]
    if relaxed:  # (and not while the output moves away from the path: then it is not held)
        relaxed = not _receding(w.diagnostics, plan.offsets, w.v.shape[0] - 1)
    # an output that waits (on a wheeled base without steering: waits on its path): stage 2
    # damps the arm's joints
    waiting = abs(w.diagnostics[plan.offsets.eta2]) < WAITING_SPEED and (
        state.gamma_b.shape[0] == 0
        or (psi.shape[0] == 0 and _near(w.diagnostics, plan.offsets, w.v.shape[0] - 1))
    )
    stage, binding, active, shortfall = constrain(
        plan.hard, plan.constrained, plan.check, w.beta, w.alpha, w.v, w.r, w_inv, varies, mu2,
        q, dq, state.gamma_b, psi, kin.cholesky, kin.solved, robot.gain, robot.damping, g.rho, dt,
        plan.reference.kind == TRACK_TRAJECTORY, plan.obstacles, plan.obstacle_work,
        plan.has_obstacles, relaxed, waiting, w.u,
    )  # fmt: skip
    return _close(plan, state, dt, stage, binding, active, shortfall, not evaluation)


#: the speed governor: a step whose η row gave way (a limit slowed the output) bounds |η2ref|
#: at SPEED_MARGIN |η2|; the bound then grows at SPEED_RECOVERY [m/s²] until it no longer binds
SPEED_MARGIN = 0.95
SPEED_RECOVERY = 0.2
#: an output slower along its path than this [m/s] is waiting: where a limit stops it there
#: (stage 2, constrained.py) on a fixed base, the joints are damped so that the arm rests
#: (at the edge of their reach the UR5, UR10, Z1 and Kinova held their tools still while
#: their joints swung at up to 2.9 rad/s). On a wheeled base without steering too, once the
#: output is within WAITING_NEAR of its path: on a path that climbs out of its reach, the
#: arm held at its barriers under a base still moving met stage 4 now and then, and each
#: such period (the posture's input) kicked the output off its path (TIAGo on an omni base
#: 11.2 mm, Kinova 1.3 mm while waiting; 0.07 mm damped). Not from the start (an output at rest
#: 0.2 m off): damped through its approach, three MuJoCo cells that pass a velocity limit
#: there passed it by more (SO-100's diff-drive loop 10 → 20 %, TIAGo Pro's 91 → 134 %).
#: Not on a car-like base: there an output waits while the base turns (its steering at its
#: bounds), and damped then, Talos' car-like loop and TIAGo Pro's S-curve left their paths
#: by 7.6 and 1.2 mm
WAITING_SPEED = 0.01
#: [m] (:data:`WAITING_SPEED`)
WAITING_NEAR = 5e-3
#: an output that moves away from its path faster than this [m/s], d‖ξ1‖/dt = ξ1·ξ2 / ‖ξ1‖,
#: is not held at stage 3 (constrained.py) by the period before: a TIAGo held there drifted
#: from 9 to 118 mm off a path it can follow, at 13 mm/s at first; at 5 mm/s it ended 8 mm
#: off, at 1 mm/s within 1 mm
RECEDING_SPEED = 1e-3


@nb.njit(cache=True, error_model="numpy")
def _near(d, lay, m):
    """Whether the diagnostics ``d`` have the output within ``WAITING_NEAR`` of its path."""
    size = 0.0
    for j in range(m):
        size += d[lay.xi1 + j] * d[lay.xi1 + j]
    return size < WAITING_NEAR * WAITING_NEAR


@nb.njit(cache=True, error_model="numpy")
def _receding(d, lay, m):
    """Whether the diagnostics ``d`` have the output moving away from its path faster than
    ``RECEDING_SPEED``."""
    along, size = 0.0, 0.0
    for j in range(m):
        along += d[lay.xi1 + j] * d[lay.xi2 + j]
        size += d[lay.xi1 + j] * d[lay.xi1 + j]
    return along > RECEDING_SPEED * np.sqrt(size)


@nb.njit(cache=True, error_model="numpy")
def _close(plan, state, dt, stage, binding, active, shortfall, commit):
    """The step's last part, once u is final: what the limits did into the diagnostics (while
    a limit holds the speed back the speed loop does not integrate: conditional integration;
    while ξ's rows give way neither does ∫ξ1), γ_b to send and after dt by eq. (8) with u_b
    held for τ, γ_b(t + τ) = e^{ρτ} γ_b(t) + (e^{ρτ} − 1)/ρ u_b; with ``commit`` and a finite
    result, the state advanced by dt."""
    w, g, lay = plan.work, plan.gains, plan.offsets
    d, u = w.diagnostics, w.u
    gamma_b, xi_integral = state.gamma_b, state.xi_integral
    m = xi_integral.shape[0]
    n = plan.mass.shape[0]
    slowed = stage >= SPEED_RELAXED
    if slowed:
        d[lay.speed_integral] = state.speed_integral[0]
    if stage >= PATH_RELAXED:
        for j in range(m):
            d[lay.xi_integral + j] = xi_integral[j]
    d[lay.limit_stage] = stage
    d[lay.binding_limit] = binding
    d[lay.active_limits] = active
    d[lay.eta_shortfall] = shortfall
    # the speed governor's bound after the step: set where the limit held the output back
    # from the speed asked (an output it holds still too: a start from rest asked 1e9 m/s ran
    # away unless bounded from its first step), grown where it bounds the reference, gone
    # once it does not
    asked, governed = d[lay.eta2_ref], d[lay.eta2_governed]
    bound, bound_row = np.nan, -1.0
    if slowed and plan.reference.kind != TRACK_TRAJECTORY and shortfall * asked > 0.0:
        bound, bound_row = SPEED_MARGIN * abs(d[lay.eta2]), float(binding)
    elif governed != asked:
        bound, bound_row = state.speed_bound[0] + dt * SPEED_RECOVERY, state.speed_bound_row[0]
        if binding < 0:
            d[lay.binding_limit] = bound_row
    d[lay.speed_limited] = 1.0 if slowed or governed != asked else 0.0

    if state.base_held[0] != 0.0:  # (γ_b was set to 0 when the hold began: it stays there)
        for j in range(n, u.shape[0]):
            u[j] = 0.0
    rho = g.rho
    for row, tau in enumerate((0.5 * dt, dt)):
        decay = np.exp(rho * tau)
        gain = (decay - 1.0) / rho if rho != 0.0 else tau
        for j in range(gamma_b.shape[0]):
            w.gamma_out[row, j] = decay * gamma_b[j] + gain * u[n + j]
    finite = np.isfinite(d[lay.eta1]) and np.isfinite(d[lay.eta2])
    for j in range(u.shape[0]):
        finite = finite and np.isfinite(u[j])
    if commit and finite:
        if plan.hard_on:  # the velocities this period's rows predict, for the next one's
            check = plan.check
            check.predicted_at[0] = state.t[0] + dt if stage != UNSOLVED else np.nan
            unmet = stage >= PATH_RELAXED and stage != UNSOLVED and check.unmet[0] != 0.0
            check.relaxed_at[0] = state.t[0] + dt if unmet else np.nan
            for j in range(n):
                check.predicted[j] = check.next_velocity[j]
        for j in range(gamma_b.shape[0]):
            gamma_b[j] = w.gamma_out[1, j]
        if g.k0 != 0.0:  # (without integral action ∫ξ1 stays 0; the log shows one step's)
            for j in range(m):
                xi_integral[j] = d[lay.xi_integral + j]
        state.speed_integral[0] = d[lay.speed_integral]
        state.s_ref[0] = d[lay.s_ref]
        state.speed_bound[0] = bound
        state.speed_bound_row[0] = bound_row
        state.t[0] = state.t[0] + dt
        state.lam[0] = d[lay.lam]
    return FINITE if finite else NOT_FINITE
