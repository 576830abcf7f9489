"""The mobile manipulator: the output of eq. (6) and its second derivative ÿ = a(x) + B(x) u.

State x = (q, q̇, x_b, θ, γ_b, ψ) (eqs. 9-12), input u = (u_m, u_b, γ_s), where
γ̇_b = ρ γ_b + u_b is the damped dynamic extension of eq. (8). With h the end-effector in the
base frame and R̃ = diag(R₂(θ), 1):

    y  = R̃ h + (x_b, 0)                                                            (eq. 6)
    ẏ  = R̃ J q̇ + θ̇ R̃' h + (ẋ_b, 0)
    ÿ  = R̃ (J q̈ + J̇q̇) + 2 θ̇ R̃' J q̇ + θ̈ R̃' h + θ̇² R̃'' h + (ẍ_b, 0)
    q̈  = M⁻¹(A u_m − Cq̇ − G − D q̇)                                               (eq. 1)
    (ẍ_b, θ̈) = θ̇ R'(θ) Σ γ_b + R(θ) ∂Σ/∂ψ[γ_s] γ_b + R(θ) Σ (ρ γ_b + u_b)         (eqs. 3, 8)

``a`` collects what does not depend on u, ``B`` the coefficients of (u_m, u_b, γ_s).
For p = 2 the output is the planar position; for p = 3 the position; for p = 4 the position
and the pitch φ of one end-effector axis a over the horizontal ground plane (the paper's example
for P > 3): y_4 = φ = asin(a_z). A rotation of the base about the vertical leaves φ unchanged,
so with ω the end-effector's angular velocity in the base frame:

    φ̇ = (ω × a)_z / cos φ,    φ̈ = [(ω̇ × a)_z + (ω × (ω × a))_z] / cos φ + tan φ φ̇²,
    ω = J_ω q̇,  ω̇ = J_ω q̈ + (J̇q̇)_ω.

φ is singular where the axis is vertical (cos φ = 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numba as nb
import numpy as np
from numba.experimental import structref

from ..compiled import Buffers, StructType, buffers
from ..errors import RobotError
from ..linalg import cholesky_solve
from .arm import Arm, ArmTerms
from .base import Base, sigma_matrix


@dataclass(frozen=True)
class Mount:
    """Pose of the arm's root in the base frame: position [m] and yaw [rad]."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    yaw: float = 0.0

    def rotation(self) -> np.ndarray:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def translation(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    def to_base(self, points: np.ndarray) -> np.ndarray:
        """Points (3,) or (K, 3) given in the arm's root, in the base frame [m]."""
        return np.asarray(points, float) @ self.rotation().T + self.translation()


@dataclass(slots=True)
class RobotState:
    """Joint angles q [rad], rates dq [rad/s], base pose (x [m], y [m], θ [rad]), steering ψ."""

    q: np.ndarray
    dq: np.ndarray
    base: np.ndarray
    psi: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def copy(self) -> RobotState:
        return RobotState(self.q.copy(), self.dq.copy(), self.base.copy(), self.psi.copy())


@dataclass(frozen=True)
class StateLayout:
    """The state vector X = (q, q̇, x_b, y_b, θ, ψ) of every plant: where each part sits.

    ``n`` joints, ``ds`` steering angles; the base's dynamic-extension states γ_b are the
    controller's, not the plant's.
    """

    n: int
    ds: int

    @property
    def size(self) -> int:
        return 2 * self.n + 3 + self.ds

    @property
    def q(self) -> slice:
        return slice(0, self.n)

    @property
    def dq(self) -> slice:
        return slice(self.n, 2 * self.n)

    @property
    def base(self) -> slice:
        return slice(2 * self.n, 2 * self.n + 3)

    @property
    def theta(self) -> int:
        return 2 * self.n + 2

    @property
    def psi(self) -> slice:
        return slice(2 * self.n + 3, self.size)

    def pack(self, state: RobotState) -> np.ndarray:
        return np.concatenate((state.q, state.dq, state.base, state.psi))

    def unpack(self, X: np.ndarray, copy: bool = True) -> RobotState:
        """The :class:`RobotState` in X (views into X with ``copy=False``)."""
        parts = [X[self.q], X[self.dq], X[self.base], X[self.psi]]
        if copy:
            parts = [v.copy() for v in parts]
        return RobotState(*parts)

    def columns(self) -> list[str]:
        """Log column names: q_1 … q_n, dq_1 …, base_x, base_y, base_theta, psi_1 …"""
        n, ds = self.n, self.ds
        return [*(f"q_{i + 1}" for i in range(n)), *(f"dq_{i + 1}" for i in range(n)),
                "base_x", "base_y", "base_theta", *(f"psi_{i + 1}" for i in range(ds))]  # fmt: skip


class RobotData(NamedTuple):
    """The robot's constants as the compiled step reads them."""

    pitch_axis: int  # 0, 1, 2: the end-effector axis whose pitch is y_4 (p = 4)
    gain: np.ndarray  # A of eq. (1), per joint
    damping: np.ndarray  # D of eq. (1), per joint (back-EMF of voltage inputs)
    mount_rotation: np.ndarray  # (3, 3), the arm root in the base frame
    mount_translation: np.ndarray  # (3,) [m]
    base_kind: int  # a code of :data:`pathfollow.robot.base.KINDS`
    wheelbase: float  # L [m], car-like only


@structref.register
class KinematicsWorkType(StructType):
    pass


class KinematicsWork(Buffers):
    """Scratch space of :func:`output_kinematics`, allocated once per robot
    (:meth:`MobileManipulator.work`; a structref: one reference count a call, not eight).

    Fields: cholesky (N, N); solved (N, 7), M⁻¹ [Cq̇ + G + Dq̇, Jᵀ, J_ωᵀ]; sigma (3, δb),
    Σ(ψ); dsigma (δs, 3, δb), ∂Σ/∂ψ; jacobian (6, N), the end-effector frame's, made by
    :func:`tool_jacobian`; position (3,), h(q), and rotation (3, 3), made by
    :func:`tool_terms`; jdq (6,), J̇q̇."""


_KINEMATICS_FIELDS = ["cholesky", "solved", "sigma", "dsigma", "jacobian", "position",
                      "rotation", "jdq"]  # fmt: skip
structref.define_proxy(KinematicsWork, KinematicsWorkType, _KINEMATICS_FIELDS)


@nb.njit(cache=True, error_model="numpy")
def _new_kinematics(*fields):
    return KinematicsWork(*fields)


class MobileManipulator:
    """An :class:`Arm` on a :class:`Base` at a :class:`Mount`, with a p-dimensional output."""

    def __init__(
        self, arm: Arm, base: Base, mount: Mount, output_dim: int = 3, name: str = "",
        pitch_axis: str = "z",
    ):  # fmt: skip
        if output_dim not in (2, 3, 4):
            raise RobotError("output_dim", detail=f"got {output_dim}; valid values are 2, 3, 4")
        if pitch_axis not in AXES:
            raise RobotError("pitch_axis", detail=f"got {pitch_axis!r}; valid axes are x, y, z")
        self.pitch_axis = pitch_axis
        if arm.n + base.delta_b < output_dim:
            raise RobotError(
                "output_dim",
                detail=f"{output_dim} outputs need N + δb >= {output_dim} (Assumption 2.1)"
                f", but the arm has N = {arm.n} joints and the base δb = {base.delta_b}",
            )
        self.arm, self.base, self.mount, self.p, self.name = arm, base, mount, output_dim, name
        self.n = arm.n
        self.n_inputs = arm.n + base.delta_b + base.delta_s
        self.state_layout = StateLayout(arm.n, base.delta_s)
        act = arm.actuator
        self.data = RobotData(
            AXES.index(pitch_axis), np.ascontiguousarray(act.gain, float),
            np.ascontiguousarray(act.damping, float), mount.rotation(), mount.translation(),
            base.code, float(base.wheelbase),
        )  # fmt: skip

    def work(self) -> KinematicsWork:
        """Fresh scratch space for :func:`output_kinematics`."""
        n, db, ds = self.n, self.base.delta_b, self.base.delta_s
        return buffers(_new_kinematics, _KINEMATICS_FIELDS, np.zeros((n, n)), np.zeros((n, 7)),
                       np.zeros((3, db)), np.zeros((ds, 3, db)), np.zeros((6, n)), np.zeros(3),
                       np.zeros((3, 3)), np.zeros(6))  # fmt: skip

    def output(self, state: RobotState) -> np.ndarray:
        """y of eq. (6): position [m] (and for p = 4 the pitch φ [rad])."""
        position, rotation = self.arm.pose(state.q)
        y = world_from_base(state.base, self.mount.to_base(position))
        if self.p == 4:
            axis = self.data.mount_rotation @ rotation[:, self.data.pitch_axis]
            return np.append(y, np.arcsin(np.clip(axis[2], -1.0, 1.0)))
        return y[: self.p]

    def output_of_tool(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """y of eq. (6) for an end-effector at ``position`` [m] with ``rotation`` (3, 3), both
        in the world (a plant's own tool pose): the position (and for p = 4 the pitch of the
        pitch axis [rad]; the base turns about z, so the world's pitch is the base frame's)."""
        if self.p == 4:
            pitch = np.arcsin(np.clip(rotation[2, self.data.pitch_axis], -1.0, 1.0))
            return np.append(np.asarray(position, float), pitch)
        return np.array(position[: self.p], float)

    def tool_pose(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        """The end-effector's position [m] and rotation matrix in the world at ``state``
        (the model's forward kinematics)."""
        position, rotation = self.arm.pose(state.q)
        c, s = np.cos(state.base[2]), np.sin(state.base[2])
        yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        world = world_from_base(state.base, self.mount.to_base(position))
        return world, yaw @ self.data.mount_rotation @ rotation

    def ee_in_base(self, q: np.ndarray) -> np.ndarray:
        """h(q), the end-effector position in the base frame [m]."""
        return self.mount.to_base(self.arm.position(q))

    def kinematics(
        self, state: RobotState, gamma_b: np.ndarray, rho: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """y, ẏ, a and B at ``state`` with base inputs ``gamma_b`` and damping ρ."""
        y, yd, a = np.empty(self.p), np.empty(self.p), np.empty(self.p)
        B = np.empty((self.p, self.n_inputs))
        gamma = np.ascontiguousarray(gamma_b, float)
        output_kinematics(self.data, self.terms(state), state.dq, state.base, state.psi, gamma,
                          float(rho), self.work(), y, yd, a, B)  # fmt: skip
        return y, yd, a, B

    def terms(self, state: RobotState) -> ArmTerms:
        """Pinocchio's terms at ``state`` (:class:`ArmTerms`)."""
        return self.arm.kinematics(state.q, state.dq, self.p == 4)


def world_from_base(base: np.ndarray, point: np.ndarray) -> np.ndarray:
    """A point [m] given in the base frame, in the world: R̃(θ) point + (x_b, 0) (eq. 6), with
    ``base`` = (x_b, y_b, θ). ``point`` may be (3,) or (K, 3)."""
    c, s = np.cos(base[2]), np.sin(base[2])
    pts = np.asarray(point, float)
    x = c * pts[..., 0] - s * pts[..., 1] + base[0]
    y = s * pts[..., 0] + c * pts[..., 1] + base[1]
    return np.stack((x, y, pts[..., 2]), axis=-1)


AXES = ("x", "y", "z")


@nb.njit(cache=True, error_model="numpy")
def tool_terms(tool, position, rotation, jdq):
    """The end-effector frame's position h [m] and rotation in the arm root, and its classical
    acceleration J̇q̇ (6,) in LOCAL_WORLD_ALIGNED, into the buffers, from the
    :class:`~pathfollow.robot.arm.ToolFrame` ``tool`` (Pinocchio's updateFramePlacement and
    getFrameClassicalAcceleration, without calls from Python; a test checks they agree). In
    the joint's frame, with the frame's offset p and the joint's (v, ω), (a, α): the point's
    velocity is v + ω × p, its acceleration a + α × p + ω × (v + ω × p); a is Pinocchio's
    bias acceleration less gravity (data.a_gf) plus gravity turned into the joint's frame."""
    R, t = tool.joint_rotation, tool.joint_translation
    v, agf, g = tool.joint_velocity, tool.joint_acceleration_gf, tool.gravity
    Rf, pf = tool.rotation, tool.translation
    for r in range(3):
        position[r] = t[r] + R[r, 0] * pf[0] + R[r, 1] * pf[1] + R[r, 2] * pf[2]
        for c in range(3):
            rotation[r, c] = R[r, 0] * Rf[0, c] + R[r, 1] * Rf[1, c] + R[r, 2] * Rf[2, c]
    w0, w1, w2 = v[3], v[4], v[5]
    b0, b1, b2 = agf[3], agf[4], agf[5]
    c0 = agf[0] + R[0, 0] * g[0] + R[1, 0] * g[1] + R[2, 0] * g[2]  # the bias: a_gf + Rᵀ g
    c1 = agf[1] + R[0, 1] * g[0] + R[1, 1] * g[1] + R[2, 1] * g[2]
    c2 = agf[2] + R[0, 2] * g[0] + R[1, 2] * g[1] + R[2, 2] * g[2]
    v0 = v[0] + w1 * pf[2] - w2 * pf[1]
    v1 = v[1] + w2 * pf[0] - w0 * pf[2]
    v2 = v[2] + w0 * pf[1] - w1 * pf[0]
    a0 = c0 + b1 * pf[2] - b2 * pf[1] + w1 * v2 - w2 * v1
    a1 = c1 + b2 * pf[0] - b0 * pf[2] + w2 * v0 - w0 * v2
    a2 = c2 + b0 * pf[1] - b1 * pf[0] + w0 * v1 - w1 * v0
    for r in range(3):
        jdq[r] = R[r, 0] * a0 + R[r, 1] * a1 + R[r, 2] * a2
        jdq[3 + r] = R[r, 0] * b0 + R[r, 1] * b1 + R[r, 2] * b2


@nb.njit(cache=True, error_model="numpy")
def tool_jacobian(joint_jacobians, support, position, out):
    """The end-effector frame's Jacobian (6, N) in Pinocchio's LOCAL_WORLD_ALIGNED into
    ``out``, from its data.J (each joint's motion in the arm root's frame, at its origin) and
    the frame's ``position`` there: the point's velocity is v + ω × position; a velocity off
    the frame's ``support`` (1.0 or 0.0 each) moves nothing. (Pinocchio's getFrameJacobian,
    without a call from Python; a test checks the two agree.)"""
    p0, p1, p2 = position[0], position[1], position[2]
    for i in range(out.shape[1]):
        s = support[i]
        w0, w1, w2 = joint_jacobians[3, i], joint_jacobians[4, i], joint_jacobians[5, i]
        out[0, i] = s * (joint_jacobians[0, i] + w1 * p2 - w2 * p1)
        out[1, i] = s * (joint_jacobians[1, i] + w2 * p0 - w0 * p2)
        out[2, i] = s * (joint_jacobians[2, i] + w0 * p1 - w1 * p0)
        out[3, i] = s * w0
        out[4, i] = s * w1
        out[5, i] = s * w2


@nb.njit(cache=True, error_model="numpy")
def output_kinematics(robot, arm, dq, base, psi, gamma_b, rho, work, y, yd, a, B):
    """Write y, ẏ, a, B (p rows) for the formulas in the module docstring, from the robot's
    constants ``robot`` (:class:`RobotData`), Pinocchio's ``arm`` (:class:`ArmTerms`), the
    base pose, steering ψ and γ_b; ``work`` is a :class:`KinematicsWork`."""
    p = y.shape[0]
    pp = min(p, 3)  # position rows
    n = dq.shape[0]
    S, dS = work.sigma, work.dsigma
    db = S.shape[1]
    ds = dS.shape[0]
    sigma_matrix(robot.base_kind, robot.wheelbase, psi, S, dS)
    R, t = robot.mount_rotation, robot.mount_translation
    h0 = R[0, 0] * arm.position[0] + R[0, 1] * arm.position[1] + R[0, 2] * arm.position[2]
    h1 = R[1, 0] * arm.position[0] + R[1, 1] * arm.position[1] + R[1, 2] * arm.position[2]
    h2 = R[2, 0] * arm.position[0] + R[2, 1] * arm.position[1] + R[2, 2] * arm.position[2]
    h0 += t[0]
    h1 += t[1]
    h2 += t[2]
    c = np.cos(base[2])
    s = np.sin(base[2])

    # base velocity and the drift of its acceleration: body-frame (v_x, v_y, ω) = Σ γ_b
    sg0, sg1, sg2 = 0.0, 0.0, 0.0
    for k in range(db):
        sg0 += S[0, k] * gamma_b[k]
        sg1 += S[1, k] * gamma_b[k]
        sg2 += S[2, k] * gamma_b[k]
    th_dot = sg2
    bvx = c * sg0 - s * sg1
    bvy = s * sg0 + c * sg1
    b0x = th_dot * (-s * sg0 - c * sg1) + rho * bvx
    b0y = th_dot * (c * sg0 - s * sg1) + rho * bvy
    b0t = rho * sg2

    # arm terms, rotated into the base frame: one solve gives M⁻¹(Cq̇ + G + Dq̇), M⁻¹Jᵀ, M⁻¹J_ωᵀ
    sol = work.solved
    Jl = arm.jacobian
    for i in range(n):
        sol[i, 0] = arm.nle[i] + robot.damping[i] * dq[i]
        for r in range(3):
            jl = 0.0
            jw = 0.0
            for k in range(3):
                jl += R[r, k] * Jl[k, i]
                jw += R[r, k] * Jl[3 + k, i]
            sol[i, 1 + r] = jl
            sol[i, 4 + r] = jw
    # J q̇ and J q̈0 + J̇q̇ (linear, base frame) before the solve overwrites Jᵀ
    jv0, jv1, jv2 = 0.0, 0.0, 0.0
    for i in range(n):
        jv0 += sol[i, 1] * dq[i]
        jv1 += sol[i, 2] * dq[i]
        jv2 += sol[i, 3] * dq[i]
    jd = arm.jdq
    jq0 = np.empty(3)
    for r in range(3):
        jq0[r] = R[r, 0] * jd[0] + R[r, 1] * jd[1] + R[r, 2] * jd[2]
    cholesky_solve(arm.mass, sol, work.cholesky)
    # J q̈0 with q̈0 = −M⁻¹(Cq̇ + G + Dq̇): J M⁻¹ = (M⁻¹Jᵀ)ᵀ, the solve's columns 1-3
    for r in range(3):
        acc = 0.0
        for i in range(n):
            acc -= sol[i, 1 + r] * (arm.nle[i] + robot.damping[i] * dq[i])
        jq0[r] += acc

    rph0 = -s * h0 - c * h1
    rph1 = c * h0 - s * h1
    rpph0 = -c * h0 + s * h1
    rpph1 = -s * h0 - c * h1
    rpjv0 = -s * jv0 - c * jv1
    rpjv1 = c * jv0 - s * jv1
    full_y = (c * h0 - s * h1 + base[0], s * h0 + c * h1 + base[1], h2)
    full_yd = (
        c * jv0 - s * jv1 + bvx + th_dot * rph0,
        s * jv0 + c * jv1 + bvy + th_dot * rph1,
        jv2,
    )
    full_a = (
        c * jq0[0] - s * jq0[1] + b0x + 2.0 * th_dot * rpjv0 + th_dot * th_dot * rpph0
        + b0t * rph0,
        s * jq0[0] + c * jq0[1] + b0y + 2.0 * th_dot * rpjv1 + th_dot * th_dot * rpph1
        + b0t * rph1,
        jq0[2],
    )  # fmt: skip
    for r in range(pp):
        y[r] = full_y[r]
        yd[r] = full_yd[r]
        a[r] = full_a[r]

    # B: arm inputs through J M⁻¹ A, base inputs through RΣ, steering through R ∂Σ/∂ψ γ_b
    for k in range(n):
        g = robot.gain[k]
        bx = (c * sol[k, 1] - s * sol[k, 2]) * g
        by = (s * sol[k, 1] + c * sol[k, 2]) * g
        bz = sol[k, 3] * g
        B[0, k] = bx
        B[1, k] = by
        if pp > 2:
            B[2, k] = bz
    for k in range(db + ds):
        if k < db:
            vx, vy, vt = S[0, k], S[1, k], S[2, k]
        else:
            vx, vy, vt = 0.0, 0.0, 0.0
            for j in range(db):
                vx += dS[k - db, 0, j] * gamma_b[j]
                vy += dS[k - db, 1, j] * gamma_b[j]
                vt += dS[k - db, 2, j] * gamma_b[j]
        B[0, n + k] = c * vx - s * vy + vt * rph0
        B[1, n + k] = s * vx + c * vy + vt * rph1
        if pp > 2:
            B[2, n + k] = 0.0
    if p == 4:
        _pitch_rows(robot, arm, dq, sol, y, yd, a, B)


@nb.njit(cache=True, error_model="numpy")
def _pitch_rows(robot, arm, dq, sol, y, yd, a, B):
    """Row 4 (p = 4): the pitch φ of the end-effector axis over the ground (module docstring).
    ``sol`` holds M⁻¹ [Cq̇ + G + Dq̇, Jᵀ, J_ωᵀ] (J_ω in the base frame)."""
    R = robot.mount_rotation
    axis = robot.pitch_axis
    rot = arm.rotation
    n = dq.shape[0]
    ax = np.empty(3)
    w = np.zeros(3)
    wdot0 = np.zeros(3)
    for r in range(3):
        ax[r] = R[r, 0] * rot[0, axis] + R[r, 1] * rot[1, axis] + R[r, 2] * rot[2, axis]
        for k in range(3):
            wdot0[r] += R[r, k] * arm.jdq[3 + k]
        for i in range(n):
            jw = 0.0
            for k in range(3):
                jw += R[r, k] * arm.jacobian[3 + k, i]
            w[r] += jw * dq[i]
            wdot0[r] -= jw * sol[i, 0]
    cphi = np.sqrt(max(1.0 - ax[2] * ax[2], 1e-300))
    y[3] = np.arcsin(min(max(ax[2], -1.0), 1.0))
    yd[3] = (w[0] * ax[1] - w[1] * ax[0]) / cphi
    wxa0 = w[1] * ax[2] - w[2] * ax[1]
    wxa1 = w[2] * ax[0] - w[0] * ax[2]
    wwxa_z = w[0] * wxa1 - w[1] * wxa0
    a[3] = (wdot0[0] * ax[1] - wdot0[1] * ax[0] + wwxa_z) / cphi + (ax[2] / cphi) * yd[3] * yd[3]
    for k in range(n):
        B[3, k] = robot.gain[k] * (sol[k, 4] * ax[1] - sol[k, 5] * ax[0]) / cphi
    for k in range(n, B.shape[1]):
        B[3, k] = 0.0
