"""The arm (paper eqs. 1-2): M(q)q̈ + C(q, q̇)q̇ + G(q) = A u_m, end-effector position h(q).

Every rigid-body term comes from Pinocchio on a URDF, in one ``computeAllTerms(q, q̇)`` pass:
M (``crba``, with the actuators' reflected inertia as armature), Cq̇ + G
(``nonLinearEffects``), the frame Jacobian in ``LOCAL_WORLD_ALIGNED``, and J̇q̇ as the frame's
*classical* acceleration at q̈ = 0 (the pass leaves the joint accelerations of q̈ = 0, the same
as ``forwardKinematics(q, q̇, 0)``; a test checks it).

The input map is an :class:`Actuator`: torque (A = I, the default for any URDF arm) or a
DC motor with gearbox driven by voltage, inductance neglected:
τ = (n k_t / R)(V − n k_b q̇), so A = diag(n k_t / R) and back-EMF adds the damping
diag(n² k_t k_b / R) q̇ to Cq̇ + G.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np

from ..errors import RobotError


@dataclass(frozen=True)
class Actuator:
    """u_m → joint torque: τ = gain ⊙ u_m − damping ⊙ q̇ (per joint).

    ``limit`` bounds |u_m| (the u_max of eq. 31) in the input's own unit ([N·m] or [V]);
    ``armature`` is the rotor inertia reflected through the gearbox, added to M's diagonal
    [kg·m²].
    """

    gain: np.ndarray
    damping: np.ndarray
    limit: np.ndarray
    unit: str
    armature: np.ndarray

    @classmethod
    def torque(cls, limit: np.ndarray) -> Actuator:
        n = len(limit)
        return cls(np.ones(n), np.zeros(n), np.asarray(limit, float), "N·m", np.zeros(n))

    @classmethod
    def dc_motor(
        cls, gear_ratio, torque_constant, back_emf_constant, resistance, rotor_inertia,
        voltage_limit,
    ) -> Actuator:  # fmt: skip
        """Gear ratio n [-], k_t [N·m/A], k_b [V·s/rad], R [Ω], rotor inertia [kg·m²],
        |V| limit [V] (arrays, one entry per joint)."""
        n, kt, kb, r, jm = (
            np.asarray(v, float)
            for v in (gear_ratio, torque_constant, back_emf_constant, resistance, rotor_inertia)
        )
        return cls(
            n * kt / r, n * n * kt * kb / r, np.asarray(voltage_limit, float), "V", jm * n * n
        )


class Arm:
    """A fully actuated serial arm from a URDF, seen from its root (the mount on the base).

    Args:
        urdf: path to the URDF file.
        ee_frame: name of the end-effector frame.
        actuator: the input map; torque inputs with the URDF's effort limits by default.
    """

    def __init__(self, urdf: str | FilePath, ee_frame: str, actuator: Actuator | None = None):
        import pinocchio as pin

        self._pin = pin
        try:
            self.model = pin.buildModelFromUrdf(str(urdf))
        except (ValueError, RuntimeError, OSError) as exc:
            raise RobotError(f"urdf: cannot load {str(urdf)!r} ({exc})") from None
        if not self.model.existFrame(ee_frame):
            names = [f.name for f in self.model.frames if f.name != "universe"]
            raise RobotError(
                f"ee_frame: no frame {ee_frame!r} in {FilePath(urdf).name}; frames are "
                + ", ".join(names)
            )
        if self.model.nq != self.model.nv:
            raise RobotError(
                f"urdf: {FilePath(urdf).name} has joints whose configuration is not a plain "
                f"angle (nq = {self.model.nq}, nv = {self.model.nv}); only revolute and "
                "prismatic joints are supported"
            )
        self.data = self.model.createData()
        self.ee_frame = ee_frame
        self.frame_id = self.model.getFrameId(ee_frame)
        self.n = self.model.nv
        self.joint_names = [self.model.names[i] for i in range(1, self.model.njoints)]
        self.lower = np.array(self.model.lowerPositionLimit, float)
        self.upper = np.array(self.model.upperPositionLimit, float)
        self.actuator = actuator or Actuator.torque(np.array(self.model.effortLimit, float))
        if len(self.actuator.gain) != self.n:
            raise RobotError(
                f"actuator: {len(self.actuator.gain)} entries for an arm of {self.n} joints"
            )
        self.model.armature = np.array(self.model.armature) + self.actuator.armature
        self._zero = np.zeros(self.n)
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def kinematics(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, ...]:
        """h(q) [m], J(q) (3, N), J̇q̇ [m/s²], M(q) (N, N, upper triangle) and Cq̇ + G [N·m],
        in the arm root."""
        pin, model, data, fid = self._pin, self.model, self.data, self.frame_id
        pin.computeAllTerms(model, data, q, dq)
        h = pin.updateFramePlacement(model, data, fid).translation
        jac = pin.getFrameJacobian(model, data, fid, self._lwa)[:3]
        jdq = pin.getFrameClassicalAcceleration(model, data, fid, self._lwa).linear
        return h, jac, jdq, data.M, data.nle

    def accel(self, q: np.ndarray, dq: np.ndarray, u_m: np.ndarray) -> np.ndarray:
        """q̈ of eq. (1) for input u_m (articulated-body algorithm)."""
        act = self.actuator
        tau = act.gain * u_m - act.damping * dq
        return np.array(self._pin.aba(self.model, self.data, q, dq, tau))

    def position(self, q: np.ndarray) -> np.ndarray:
        """h(q), the end-effector position in the arm root [m]."""
        pin = self._pin
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array(self.data.oMf[self.frame_id].translation)

    def link_positions(self, q: np.ndarray) -> np.ndarray:
        """Positions of every joint and of the end-effector in the arm root, for drawing."""
        pin = self._pin
        pin.framesForwardKinematics(self.model, self.data, q)
        pts = [self.data.oMi[i].translation for i in range(1, self.model.njoints)]
        pts.append(self.data.oMf[self.frame_id].translation)
        return np.array(pts)
