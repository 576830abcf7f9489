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

import numba as nb
import numpy as np

from ..errors import RobotError
from .arm import Arm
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


@dataclass
class RobotState:
    """Joint angles q [rad], rates dq [rad/s], base pose (x [m], y [m], θ [rad]), steering ψ."""

    q: np.ndarray
    dq: np.ndarray
    base: np.ndarray
    psi: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def copy(self) -> RobotState:
        return RobotState(self.q.copy(), self.dq.copy(), self.base.copy(), self.psi.copy())


class MobileManipulator:
    """An :class:`Arm` on a :class:`Base` at a :class:`Mount`, with a p-dimensional output."""

    def __init__(
        self, arm: Arm, base: Base, mount: Mount, output_dim: int = 3, name: str = "",
        pitch_axis: str = "z",
    ):  # fmt: skip
        if output_dim not in (2, 3, 4):
            raise RobotError(f"output_dim: got {output_dim}; valid values are 2, 3, 4")
        if pitch_axis not in AXES:
            raise RobotError(f"pitch_axis: got {pitch_axis!r}; valid axes are x, y, z")
        self.pitch_axis = pitch_axis
        self._axis = AXES.index(pitch_axis)
        if arm.n + base.delta_b < output_dim:
            raise RobotError(
                f"output_dim: {output_dim} outputs need N + δb >= {output_dim} (Assumption 2.1)"
                f", but the arm has N = {arm.n} joints and the base δb = {base.delta_b}"
            )
        self.arm, self.base, self.mount, self.p, self.name = arm, base, mount, output_dim, name
        self.n = arm.n
        self.n_inputs = arm.n + base.delta_b + base.delta_s
        self._mount_R = mount.rotation()
        self._mount_t = mount.translation()
        self._S = np.zeros((3, base.delta_b))
        self._dS = np.zeros((base.delta_s, 3, base.delta_b))
        sigma_matrix(base.code, base.wheelbase, np.zeros(base.delta_s), self._S, self._dS)

    def output(self, state: RobotState) -> np.ndarray:
        """y of eq. (6): position [m] (and for p = 4 the pitch φ [rad])."""
        position, rotation = self.arm.pose(state.q)
        h = self._mount_R @ position + self._mount_t
        c, s = np.cos(state.base[2]), np.sin(state.base[2])
        y = np.array(
            [c * h[0] - s * h[1] + state.base[0], s * h[0] + c * h[1] + state.base[1], h[2]]
        )
        if self.p == 4:
            axis = self._mount_R @ rotation[:, self._axis]
            return np.append(y, np.arcsin(np.clip(axis[2], -1.0, 1.0)))
        return y[: self.p]

    def ee_in_base(self, q: np.ndarray) -> np.ndarray:
        """h(q), the end-effector position in the base frame [m]."""
        return self._mount_R @ self.arm.position(q) + self._mount_t

    def kinematics(
        self, state: RobotState, gamma_b: np.ndarray, rho: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """y, ẏ, a and B at ``state`` with base inputs ``gamma_b`` and damping ρ."""
        args = self.terms(state)
        y, yd, a = np.empty(self.p), np.empty(self.p), np.empty(self.p)
        B = np.empty((self.p, self.n_inputs))
        output_kinematics(*args, np.asarray(gamma_b, float), float(rho), y, yd, a, B)
        return y, yd, a, B

    def terms(self, state: RobotState) -> tuple:
        """Everything :func:`output_kinematics` needs before (γ_b, ρ, outputs)."""
        h, rot, J, jdq, mass, nle = self.arm.kinematics(state.q, state.dq)
        S, dS = self._S, self._dS
        if self.base.delta_s:  # Σ(ψ) changes with steering; otherwise it is constant
            S, dS = np.zeros_like(S), np.zeros_like(dS)
            sigma_matrix(self.base.code, self.base.wheelbase, state.psi, S, dS)
        act = self.arm.actuator
        return (
            h, rot, self._axis, J, jdq, mass, nle, act.gain, act.damping, state.dq,
            self._mount_R, self._mount_t, state.base, S, dS,
        )  # fmt: skip


AXES = ("x", "y", "z")


@nb.njit(cache=True)
def _pitch_rows(rot_arm, axis, mount_R, Jw, jdq_arm, dq, qdd0, JwM, gain, y, yd, a, B):
    """Row 4 (p = 4): the pitch φ of the end-effector axis over the ground (module docstring)."""
    ax = mount_R @ rot_arm[:, axis]
    w = Jw @ dq
    wdot0 = Jw @ qdd0 + mount_R @ jdq_arm[3:]
    cphi = np.sqrt(max(1.0 - ax[2] * ax[2], 1e-300))
    y[3] = np.arcsin(min(max(ax[2], -1.0), 1.0))
    yd[3] = (w[0] * ax[1] - w[1] * ax[0]) / cphi
    wxa = np.array([w[1] * ax[2] - w[2] * ax[1], w[2] * ax[0] - w[0] * ax[2],
                    w[0] * ax[1] - w[1] * ax[0]])  # fmt: skip
    wwxa_z = w[0] * wxa[1] - w[1] * wxa[0]
    a[3] = (wdot0[0] * ax[1] - wdot0[1] * ax[0] + wwxa_z) / cphi + (ax[2] / cphi) * yd[3] * yd[3]
    n = dq.shape[0]
    for k in range(n):
        B[3, k] = gain[k] * (JwM[0, k] * ax[1] - JwM[1, k] * ax[0]) / cphi
    for k in range(n, B.shape[1]):
        B[3, k] = 0.0


@nb.njit(cache=True)
def output_kinematics(
    h_arm, rot_arm, axis, J_arm, jdq_arm, m_upper, nle, gain, damping, dq, mount_R, mount_t,
    base, S, dS, gamma_b, rho, y, yd, a, B,
):  # fmt: skip
    """Write y, ẏ, a, B (p rows) for the formulas in the module docstring.

    ``m_upper`` is M as Pinocchio's ``crba`` leaves it (upper triangle filled).
    """
    p = y.shape[0]
    pp = min(p, 3)  # position rows
    n = dq.shape[0]
    db = S.shape[1]
    ds = dS.shape[0]
    h = mount_R @ h_arm + mount_t
    J = mount_R @ J_arm[:3]
    Jw = mount_R @ J_arm[3:]
    jdq = mount_R @ jdq_arm[:3]
    mass = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            mass[i, j] = m_upper[i, j] if j >= i else m_upper[j, i]
    c = np.cos(base[2])
    s = np.sin(base[2])

    # base velocity and the drift of its acceleration
    sg = S @ gamma_b  # body-frame (v_x, v_y, ω)
    bvx = c * sg[0] - s * sg[1]
    bvy = s * sg[0] + c * sg[1]
    th_dot = sg[2]
    sgr = S @ (rho * gamma_b)
    b0x = th_dot * (-s * sg[0] - c * sg[1]) + c * sgr[0] - s * sgr[1]
    b0y = th_dot * (c * sg[0] - s * sg[1]) + s * sgr[0] + c * sgr[1]
    b0t = sgr[2]

    # arm terms, rotated into the world: one solve gives M⁻¹(Cq̇ + G + Dq̇) and M⁻¹Jᵀ
    rhs = np.empty((n, 7))
    for i in range(n):
        rhs[i, 0] = nle[i] + damping[i] * dq[i]
        for r in range(3):
            rhs[i, 1 + r] = J[r, i]
            rhs[i, 4 + r] = Jw[r, i]
    sol = np.linalg.solve(mass, rhs)
    qdd0 = -sol[:, 0]
    jv = J @ dq
    jq0 = J @ qdd0 + jdq
    rph = np.array([-s * h[0] - c * h[1], c * h[0] - s * h[1], 0.0])
    rpph = np.array([-c * h[0] + s * h[1], -s * h[0] - c * h[1], 0.0])
    rpjv = np.array([-s * jv[0] - c * jv[1], c * jv[0] - s * jv[1], 0.0])
    full_y = np.array([c * h[0] - s * h[1] + base[0], s * h[0] + c * h[1] + base[1], h[2]])
    full_yd = (
        np.array([c * jv[0] - s * jv[1] + bvx, s * jv[0] + c * jv[1] + bvy, jv[2]]) + th_dot * rph
    )
    full_a = np.array([c * jq0[0] - s * jq0[1] + b0x, s * jq0[0] + c * jq0[1] + b0y, jq0[2]])
    full_a += 2.0 * th_dot * rpjv + th_dot * th_dot * rpph + b0t * rph
    for r in range(pp):
        y[r] = full_y[r]
        yd[r] = full_yd[r]
        a[r] = full_a[r]

    # B: arm inputs through M⁻¹A, base inputs through RΣ, steering through R ∂Σ/∂ψ γ_b
    JM = sol[:, 1:4].T  # J M⁻¹ (M symmetric)
    for k in range(n):
        bx = c * JM[0, k] - s * JM[1, k]
        by = s * JM[0, k] + c * JM[1, k]
        col = np.array([bx, by, JM[2, k]]) * gain[k]
        for r in range(pp):
            B[r, k] = col[r]
    for k in range(db + ds):
        if k < db:
            vx, vy, vt = S[0, k], S[1, k], S[2, k]
        else:
            v = dS[k - db] @ gamma_b
            vx, vy, vt = v[0], v[1], v[2]
        col = np.array([c * vx - s * vy, s * vx + c * vy, 0.0]) + vt * rph
        for r in range(pp):
            B[r, n + k] = col[r]
    if p == 4:
        _pitch_rows(rot_arm, axis, mount_R, Jw, jdq_arm, dq, qdd0, sol[:, 4:].T, gain, y, yd, a, B)
