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

import itertools
import math
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import NamedTuple

import numpy as np

from .. import native_stderr
from ..errors import RobotError
from ..linalg import along, second_difference


class ToolFrame(NamedTuple):
    """Views of Pinocchio's data at the end-effector frame's parent joint, which
    :meth:`Arm.law_terms` (or ``computeAllTerms``) writes in place, and the frame's fixed
    placement on that joint: what the compiled step makes the frame's pose and J̇q̇ from
    (:func:`~pathfollow.robot.model.tool_terms`)."""

    joint_rotation: np.ndarray  # (3, 3) data.oMi[parent].rotation, in the arm root
    joint_translation: np.ndarray  # (3,) data.oMi[parent].translation [m]
    joint_velocity: np.ndarray  # (6,) data.v[parent], in the joint's frame (linear, angular)
    # (6,) data.a_gf[parent], the same frame: the bias acceleration (q̈ = 0) less gravity,
    # as nonLinearEffects' pass (and computeAllTerms) leaves it
    joint_acceleration_gf: np.ndarray
    rotation: np.ndarray  # (3, 3) the frame's placement on its joint
    translation: np.ndarray  # (3,) [m]
    gravity: np.ndarray  # (3,) the model's gravity in the arm root [m/s²]


class ArmTerms(NamedTuple):
    """What Pinocchio computes at (q, q̇), in the arm's root frame (:meth:`Arm.kinematics`)."""

    position: np.ndarray  # h(q) (3,) [m]
    rotation: np.ndarray  # (3, 3)
    jacobian: np.ndarray  # (6, N): linear rows, then angular
    jdq: np.ndarray  # J̇q̇ (6,) [m/s², rad/s²]
    mass: np.ndarray  # M(q) (N, N), upper triangle filled (as ``crba`` leaves it)
    nle: np.ndarray  # C q̇ + G (N,) [N·m]


#: the step of :meth:`Arm.holding_terms`' second difference [rad or m] on the fastest joint,
#: between its truncation error (∝ h²) and its rounding (∝ ε|G| / h²); a test holds it to
#: 1e-5 of a central difference of ∂G/∂q along q̇
HOLDING_STEP = 1e-3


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
    def torque(cls, limit: np.ndarray, armature: np.ndarray | None = None) -> Actuator:
        """Torque (or force) inputs, |u| <= limit; ``armature`` [kg·m²] adds reflected rotor
        inertia to M's diagonal (0 by default)."""
        n = len(limit)
        arm = np.zeros(n) if armature is None else np.asarray(armature, float)
        return cls(np.ones(n), np.zeros(n), np.asarray(limit, float), "N·m", arm)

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


def example_robot_names() -> list[str]:
    """Robots that example-robot-data ships (empty when it is not installed)."""
    try:
        import example_robot_data as erd
    except ImportError:
        return []
    return sorted(erd.ROBOTS)


def _example_loader(name: str):
    """example-robot-data's loader class of ``name``, with its table's known slip corrected:
    5.0.0 maps ``"ur3"`` to the UR5's loader, so that ``erd.load("ur3")`` is a UR5 (a 0.425 m
    upper arm instead of the UR3's 0.244 m) under the UR3's name."""
    import example_robot_data as erd

    loaders = erd.robots_loader
    if name == "ur3" and erd.ROBOTS[name] is getattr(loaders, "UR5Loader", None):
        return loaders.UR3Loader
    return erd.ROBOTS[name]


def urdf_model(urdf: str | FilePath):
    """The whole Pinocchio model of a URDF file and its joints that cannot be driven (joint →
    why, :func:`_check_urdf_xml`); a :class:`RobotError` naming ``urdf`` when the file is
    missing or the parser refuses it (with the parser's own first reason)."""
    import pinocchio as pin

    if not FilePath(urdf).is_file():
        raise RobotError("urdf", detail=f"no file {str(urdf)!r}")
    undriven = _check_urdf_xml(FilePath(urdf))
    printed: list[str] = []
    try:
        with native_stderr.captured(printed):  # urdfdom prints its own parse errors to fd 2
            model = pin.buildModelFromUrdf(str(urdf))
    except (ValueError, RuntimeError, OSError) as exc:
        # the parser's first reason ("Joint [j1] is of type REVOLUTE but it does not
        # specify limits") says more than the binding's "does not contain a valid URDF"
        reasons = [line.split("Error:", 1)[1].strip() for line in printed if "Error:" in line]
        reason = reasons[0] if reasons and reasons[0] else str(exc)
        raise RobotError("urdf", detail=f"cannot load {str(urdf)!r} ({reason})") from None
    return model, undriven


def example_robot(name: str):
    """example-robot-data's robot ``name`` (its wrapper: ``.model``, ``.q0``), loaded from the
    installed package (no download); a :class:`RobotError` naming ``arm`` when it is not
    there."""
    names = example_robot_names()
    if not names:
        raise RobotError(
            "arm",
            detail="example-robot-data is not installed; pip install example-robot-data-loaders",
        )
    if name not in names:
        nearest = _nearest_names(str(name), names)
        raise RobotError("arm", detail=f"no robot {name!r} in example-robot-data; {nearest}"
                         "robots are " + ", ".join(names))  # fmt: skip
    return _example_loader(name)(verbose=False).robot


#: words in a frame's name that mark a tool: :func:`tip_frames` lists such frames first, in
#: this order, wherever they sit on the chain (UR's ``tool0`` and Talos'
#: ``wrist_left_ft_tool_link`` have frames hanging from them)
TOOL_WORDS = ("tcp", "tool", "eef", "end_effector", "grasp")


def tip_frames(model) -> list[str]:
    """The candidates for the model's end-effector: its link and operational frames that a
    joint moves and whose name has a word of :data:`TOOL_WORDS`, then the frames at the tips
    of its chains (no other frame hangs from them), those behind the most joints first (an
    arm's before a head's or a wheel's)."""
    import pinocchio as pin

    def depth(joint: int) -> int:
        count = 0
        while joint > 0:
            joint, count = model.parents[joint], count + 1
        return count

    parents = {frame.parentFrame for frame in model.frames}
    kinds = (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
    moved = [(i, frame.name, depth(frame.parentJoint)) for i, frame in enumerate(model.frames)
             if frame.parentJoint > 0 and frame.type in kinds]  # fmt: skip
    named = [name for word in TOOL_WORDS for _, name, _ in moved if word in name.lower()]
    tips = [name for i, name, _ in sorted(moved, key=lambda f: -f[2]) if i not in parents]
    return list(dict.fromkeys([*named, *tips]))


#: how many of :func:`tip_frames` a missing ``ee_frame``'s error names
TIP_FRAMES_SHOWN = 8


def missing_tool_frame(model, where: str) -> RobotError:
    """The error for an arm given without ``ee_frame``: it names the candidates
    (:func:`tip_frames`), the likely tools first. No frame is chosen for the user: a chain's
    tip is as often a finger, a camera or a wheel as the tool."""
    tips = tip_frames(model)
    shown = ", ".join(tips[:TIP_FRAMES_SHOWN])
    more = f" and {len(tips) - TIP_FRAMES_SHOWN} more" if len(tips) > TIP_FRAMES_SHOWN else ""
    tail = f"; candidates in {where}: {shown}{more}" if tips else ""
    return RobotError("ee_frame", detail="missing; name the end-effector frame of the arm "
                      f"(the point that follows the path){tail}")  # fmt: skip


class Arm:
    """A fully actuated serial arm, seen from its root (the mount on the base).

    Build it with :meth:`from_urdf` or :meth:`from_example_robot_data`: both keep only the
    joints on the chain from the root to ``ee_frame`` and lock every other joint (fingers,
    head, wheels) at its neutral position.

    Args:
        model: a Pinocchio model whose every joint is a plain angle or distance.
        ee_frame: name of the end-effector frame.
        actuator: the input map; torque inputs with the model's effort limits by default.
    """

    @classmethod
    def from_urdf(
        cls, urdf: str | FilePath, ee_frame: str, actuator: Actuator | None = None,
        locked: list[str] | tuple[str, ...] = (), effort_limits=None,
    ) -> Arm:  # fmt: skip
        """The arm of a URDF file, reduced to the chain from its root to ``ee_frame``; the
        joints named in ``locked`` are held at their neutral position too. ``effort_limits``
        (one per joint [N·m or N]) bound the inputs where the model gives no effort limit."""
        model, undriven = urdf_model(urdf)
        where = FilePath(urdf).name
        chain = _chain_model(model, ee_frame, where, locked)
        for j in range(1, chain.njoints):  # (off the chain, or locked, they do no harm)
            name = chain.names[j].removesuffix(_UNIQUE)
            if name in undriven:
                raise RobotError("urdf", detail=f"joint {name!r} of {where} {undriven[name]}")
        return cls(chain, ee_frame, actuator, effort_limits)

    @classmethod
    def from_example_robot_data(
        cls, name: str, ee_frame: str, actuator: Actuator | None = None,
        locked: list[str] | tuple[str, ...] = (), effort_limits=None,
    ) -> Arm:  # fmt: skip
        """A robot shipped by example-robot-data (no download), reduced to its arm
        (``effort_limits`` as for :meth:`from_urdf`)."""
        wrapper = example_robot(name)
        model = wrapper.model
        chain = _chain_model(model, ee_frame, name, locked)
        arm = cls(chain, ee_frame, actuator, effort_limits)
        reference = _reference_angles(model, getattr(wrapper, "q0", None), arm.joint_names)
        arm.reference = None if reference is None else _into_limits(reference, arm)
        return arm

    def __init__(self, model, ee_frame: str, actuator: Actuator | None = None,
                 effort_limits=None):  # fmt: skip
        import pinocchio as pin

        self._pin = pin
        self.model = model
        _check_frame(model, ee_frame, "the model")
        if model.nq != model.nv:
            raise RobotError(
                "arm",
                detail=f"a joint's configuration is not a plain angle or distance "
                f"(nq = {model.nq}, nv = {model.nv}); only revolute and prismatic joints",
            )
        self.data = self.model.createData()
        self.ee_frame = ee_frame
        self.frame_id = frame_id(self.model, ee_frame)
        self.n = self.model.nv
        self.joint_names = [self.model.names[i] for i in range(1, self.model.njoints)]
        #: True for prismatic joints (positions in m, inputs in N), False for revolute
        self.prismatic = [
            "Prismatic" in self.model.joints[i].shortname()
            or self.model.joints[i].shortname().startswith("JointModelP")
            for i in range(1, self.model.njoints)
        ]
        #: per joint, the factor from a scenario's ``_deg`` value to the model's position:
        #: π/180 for a revolute joint (degrees), 1 for a prismatic one (metres)
        self.scenario_unit = np.where(self.prismatic, 1.0, math.pi / 180.0)
        self.lower = np.array(self.model.lowerPositionLimit, float)
        self.upper = np.array(self.model.upperPositionLimit, float)
        #: the model's reference posture [rad] where it has one (example-robot-data's q0,
        #: from its SRDF, when that is not just the neutral configuration), else None
        self.reference: np.ndarray | None = None
        names = [self.model.names[j] for j in range(1, self.model.njoints)]
        #: the joints the model gives no effort bound (inf, 0 or none: a URDF's continuous
        #: joint without ``<limit>``), each with the bound assumed for it [N·m or N]: the
        #: largest the model gives a joint of its kind (:func:`assumed_limits`)
        self.assumed_effort: dict[str, float] = {}
        #: the joints given an armature [kg·m² or kg] because their own bodies have no
        #: inertia (robot.factory's gimbal armature); empty when the scenario gives one
        self.assumed_armature: dict[str, float] = {}
        if actuator is None:
            instead = _bounds_or_none(effort_limits, len(names))
            model_effort = np.asarray(self.model.effortLimit, float)
            unbounded = ~(np.isfinite(model_effort) & (model_effort > 0.0))
            if effort_limits is not None and instead is None and unbounded.any():
                joints = ", ".join(names)
                raise RobotError("input_limits", effort_limits, f"expected {len(names)} positive "
                                 f"numbers [N·m or N], one per joint: {joints}")  # fmt: skip
            limit, self.assumed_effort = assumed_limits(
                model_effort, names, self.prismatic, "effort", instead
            )
            actuator = Actuator.torque(limit)
        #: the same for velocity limits [rad/s or m/s], written into the model's
        #: ``velocityLimit``; a model that gives no joint of a kind one keeps none (unbounded)
        speed, self.assumed_velocity = assumed_limits(self.model.velocityLimit, names,
                                                      self.prismatic, "velocity")  # fmt: skip
        self.model.velocityLimit = speed
        self.actuator = actuator
        if len(self.actuator.gain) != self.n:
            raise RobotError(
                "actuator",
                detail=f"{len(self.actuator.gain)} entries for an arm of {self.n} joints",
            )
        self.model.armature = np.array(self.model.armature) + self.actuator.armature
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._world = pin.Convention.WORLD  # crba's, which also makes data.oMi and data.J
        self._no_rotation = np.asfortranarray(np.eye(3))  # Pinocchio's rotations are F-ordered
        #: views of Pinocchio's data.M (upper triangle) and data.nle, written in place by each
        #: :meth:`law_terms` or :meth:`frame_terms` (so the step need not wrap them anew)
        self.mass, self.nle = self.data.M, self.data.nle
        #: a view of Pinocchio's data.J (6, N), each joint's motion in the world frame, which
        #: computeAllTerms writes in place; and per velocity 1.0 if it moves the end-effector's
        #: frame (its parent joint's support), 0.0 if not (a finger on another branch). The
        #: step makes the frame's Jacobian from them (:func:`~pathfollow.robot.model.
        #: tool_jacobian`), as Pinocchio's getFrameJacobian does, without a call for it
        self.joint_jacobians = joints_view(self.data.J)
        parent = self.model.frames[self.frame_id].parentJoint
        placement = self.model.frames[self.frame_id].placement
        #: the views the step makes the frame's pose and J̇q̇ from (:class:`ToolFrame`)
        self.tool_frame = ToolFrame(
            self.data.oMi[parent].rotation, self.data.oMi[parent].translation,
            self.data.v[parent].np, self.data.a_gf[parent].np,
            np.array(placement.rotation), np.array(placement.translation),
            np.array(self.model.gravity.linear, dtype=float),
        )  # fmt: skip
        #: Pinocchio data for :meth:`holding_terms` (two: G at q ± h q̇ at once), and q ± h q̇
        self._holding_data, self._ahead_data = self.model.createData(), self.model.createData()
        self._shifted = (np.zeros(self.model.nq), np.zeros(self.model.nq))
        self.support = np.zeros(self.n)
        for joint in self.model.supports[parent]:
            if joint > 0:
                j = self.model.joints[joint]
                self.support[j.idx_v : j.idx_v + j.nv] = 1.0

    def check_joints_move(self) -> None:
        """Refuse a kept joint that cannot move: position limits with lower >= upper (a URDF
        ``<limit>`` without ``lower`` and ``upper`` gives 0 and 0), or no inertia moved (M(q)
        singular at the neutral posture: a chain's last links without mass or inertia, whose
        inputs then give an infinite acceleration and a non-finite state in the first step)."""
        pin = self._pin
        stuck = np.flatnonzero(np.isfinite(self.lower) & np.isfinite(self.upper)
                               & (self.upper <= self.lower))  # fmt: skip
        if len(stuck):
            i = int(stuck[0])
            why = ("its lower limit above its upper one" if self.upper[i] < self.lower[i]
                   else "a URDF <limit> without lower and upper means 0 and 0")  # fmt: skip
            raise RobotError(
                "arm",
                detail=f"joint {self.joint_names[i]!r} cannot move: its position limits are "
                f"[{self.lower[i]:g}, {self.upper[i]:g}] ({why}); give it limits, or lock it "
                "(robot.locked_joints)",
            )
        M = pin.crba(self.model, self.data, pin.neutral(self.model))
        M = np.triu(M) + np.triu(M, 1).T
        diagonal = np.diag(M)
        scale = max(float(np.max(np.abs(diagonal))), 1e-300)
        eigen = np.linalg.eigvalsh(M)
        if eigen[0] > 1e-12 * scale:
            return
        weak = int(np.argmin(diagonal))
        raise RobotError(
            "arm",
            detail=f"joint {self.joint_names[weak]!r} moves no inertia (M(q) is singular at "
            f"the neutral posture: smallest eigenvalue {eigen[0]:.3g} against a largest "
            f"diagonal entry {scale:.3g}): the links it carries have no mass or inertia in "
            "the model; give them some, or give an armature [kg·m²] (robot.armature)",
        )

    def kinematics(self, q: np.ndarray, dq: np.ndarray, rotation: bool = True) -> ArmTerms:
        """In the arm root: the end-effector's position h(q) [m] and rotation (3, 3), its
        Jacobian (6, N) (linear rows, then angular), J̇q̇ (6,) [m/s², rad/s²],
        M(q) (N, N, upper triangle) and Cq̇ + G [N·m], as :class:`ArmTerms`. With
        ``rotation=False`` the rotation is a placeholder (an output without the pitch)."""
        position, rot, jacobian, jdq = self.frame_terms(q, dq, rotation)
        return ArmTerms(position, rot, jacobian, jdq, self.mass, self.nle)

    def law_terms(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Pinocchio's pass at (q, q̇) for the compiled step, which reads what it writes in
        place: M and the joints' placements and Jacobians (:attr:`mass`,
        :attr:`joint_jacobians`: ``crba`` in the world convention), Cq̇ + G and the joints'
        velocities and bias accelerations (:attr:`nle`, :attr:`tool_frame`:
        ``nonLinearEffects``). Two of Pinocchio's algorithms instead of ``computeAllTerms``
        (:meth:`all_terms`), which also makes the centre of mass, the centroidal momentum,
        the energies and J̇ the step does not read: 3.4 µs against 4.4 for TIAGo's arm (its
        step 7 % faster), the same 2.5 µs for the paper's 4 joints, where the second call
        costs what the terms left out do (a test holds the step's terms to
        computeAllTerms')."""
        pin, model, data = self._pin, self.model, self.data
        pin.crba(model, data, q, self._world)
        pin.nonLinearEffects(model, data, q, dq)

    def all_terms(self, q: np.ndarray, dq: np.ndarray) -> None:
        """:meth:`law_terms` and J̇ (``data.dJ``, which the obstacles' rows read), by
        Pinocchio's ``computeAllTerms``."""
        self._pin.computeAllTerms(self.model, self.data, q, dq)

    def frame_terms(self, q: np.ndarray, dq: np.ndarray, rotation: bool = True) -> tuple:
        """Pinocchio's pass at (q, q̇): the first four of :meth:`kinematics`' terms; M and
        Cq̇ + G are then in :attr:`mass` and :attr:`nle`, which Pinocchio writes in place."""
        pin, model, data, fid, lwa = self._pin, self.model, self.data, self.frame_id, self._lwa
        pin.computeAllTerms(model, data, q, dq)
        pose = pin.updateFramePlacement(model, data, fid)
        return (
            pose.translation, pose.rotation if rotation else self._no_rotation,
            joints_view(pin.getFrameJacobian(model, data, fid, lwa)),
            pin.getFrameClassicalAcceleration(model, data, fid, lwa).vector,
        )  # fmt: skip

    def accel(self, q: np.ndarray, dq: np.ndarray, u_m: np.ndarray) -> np.ndarray:
        """q̈ of eq. (1) for input u_m (articulated-body algorithm)."""
        act = self.actuator
        tau = act.gain * u_m - act.damping * dq
        return np.array(self._pin.aba(self.model, self.data, q, dq, tau))

    def conditioning(self, q: np.ndarray) -> float:
        """σ_min / σ_max of the tool's position Jacobian at q: 0 at a singular posture (a
        stretched arm), 1 when the tool moves equally easily in every direction."""
        pin = self._pin
        data = self.model.createData()
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J = joints_view(pin.computeFrameJacobian(self.model, data, q, self.frame_id, lwa))[:3]
        sv = np.linalg.svd(J, compute_uv=False)
        return float(sv[-1] / sv[0]) if sv[0] > 0 else 0.0

    def shown_positions(self, q) -> list[float]:
        """Joint positions as a scenario's ``_deg`` keys write them: degrees for a revolute
        joint, metres for a prismatic one (rounded to 6 significant digits)."""
        return [float(f"{v:.6g}") for v in np.asarray(q, dtype=float) / self.scenario_unit]

    def start_outside(self, q: np.ndarray, reach: np.ndarray | float = 0.0) -> str | None:
        """The first joint of ``q`` more than ``reach`` [rad or m, per joint or one for all]
        outside its range, said in the scenario's units, or None when every joint is within."""
        reach = np.broadcast_to(np.asarray(reach, dtype=float), q.shape)
        out = np.flatnonzero((q < self.lower - reach - 1e-9) | (q > self.upper + reach + 1e-9))
        if not len(out):
            return None
        i = int(out[0])
        unit, scale = self.position_unit(i), 1.0 / self.scenario_unit[i]
        more = f"more than {reach[i] * scale:g}{unit} " if reach[i] > 0 else ""
        return (f"joint {self.joint_names[i]!r} starts at {q[i] * scale:.6g}{unit}, {more}"
                f"outside its range [{self.lower[i] * scale:.6g}, {self.upper[i] * scale:.6g}]"
                f"{unit}")  # fmt: skip

    def position_unit(self, i: int) -> str:
        """The scenario's unit of joint i's position, as a message writes it after a number:
        " m" (prismatic) or "°"."""
        return " m" if self.prismatic[i] else "°"

    def holding_share(self, q: np.ndarray, effort: np.ndarray) -> float:
        """The largest share of its bound ``effort`` [N·m or N, per joint] a joint needs to
        hold the arm still at q against gravity, max |G_i(q)| / effort_i: above 1 the arm
        cannot hold itself there (a counterbalanced arm whose springs the model lacks: PR2's
        shoulder needs 39 N·m of its 30)."""
        return float(np.max(np.abs(self.gravity_torque(q)) / effort))

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """G(q): each joint's torque [N·m] or force [N] that holds the arm still at q."""
        return np.array(self._pin.computeGeneralizedGravity(self.model, self._holding_data, q))

    def holding_terms(self, q: np.ndarray, dq: np.ndarray, gravity: np.ndarray,
                      jacobian: np.ndarray, curvature: np.ndarray) -> None:  # fmt: skip
        """The terms of the holding rows (:func:`~pathfollow.control.limits.holding_rows`) at
        (q, q̇), written in place: G(q) (n,), ∂G/∂q (n, n) (Pinocchio's
        computeGeneralizedGravityDerivatives) and q̇ᵀ∇²G_i q̇ (n,), the second difference of G
        along q̇ (a step of :data:`HOLDING_STEP` rad on the fastest joint), on Pinocchio
        data of their own (the step reads what the law's pass left in :attr:`data`): three
        Pinocchio calls."""
        pin, model, data = self._pin, self.model, self._holding_data
        jacobian[:] = pin.computeGeneralizedGravityDerivatives(model, data, q)
        gravity[:] = data.g  # (which the derivatives' pass computes too)
        ahead, behind = self._shifted
        h = along(q, dq, HOLDING_STEP, ahead, behind)
        if h == 0.0:
            curvature[:] = 0.0
            return
        second_difference(pin.computeGeneralizedGravity(model, self._ahead_data, ahead), gravity,
                          pin.computeGeneralizedGravity(model, data, behind), h,
                          curvature)  # fmt: skip

    def well_conditioned_posture(self, middle: np.ndarray, samples: int = 512,
                                 effort: np.ndarray | None = None,
                                 holding: float = 1.0) -> np.ndarray:  # fmt: skip
        """The posture, among ``middle`` and ``samples`` seeded draws within ±90° of it
        (inside the limits), where the tool's position Jacobian is best conditioned
        (:meth:`conditioning`): a preferred posture for an arm whose limits say nothing
        (±360°: the middle is a stretched, singular arm). With ``effort``, only postures the
        arm holds against gravity with at most ``holding`` of it (:meth:`holding_share`)
        compete; if none does, the one that needs the least."""
        rng = np.random.default_rng(0)  # reproducible: the same robot, the same posture
        lo = np.maximum(self.lower, middle - 0.5 * np.pi)
        hi = np.minimum(self.upper, middle + 0.5 * np.pi)

        def score(q: np.ndarray) -> float:  # a posture held: its conditioning in [0, 1]
            share = 0.0 if effort is None else self.holding_share(q, effort)
            return self.conditioning(q) if share <= holding else -share

        best, best_score = middle, score(middle)
        for _ in range(samples):
            q = rng.uniform(lo, hi)
            c = score(q)
            if c > best_score:
                best, best_score = q, c
        return best

    def reach(self) -> tuple[np.ndarray, float]:
        """The first joint's origin in the arm root [m], and a bound [m] on the tool's
        distance from it at any posture: the chain's segments (from each joint's origin to
        the next, the last to the tool) are rigid under a revolute joint, which turns them
        about its own origin, so their lengths add up to a bound; a prismatic joint adds
        its travel from its neutral position (an unbounded one makes the bound inf)."""
        pin, model = self._pin, self.model
        data = model.createData()
        q0 = pin.neutral(model)
        pin.forwardKinematics(model, data, q0)
        pin.updateFramePlacements(model, data)
        parent = model.frames[self.frame_id].parentJoint
        chain = [j for j in model.supports[parent] if j > 0]
        points = [np.array(data.oMi[j].translation) for j in chain]
        points.append(np.array(data.oMf[self.frame_id].translation))
        bound = sum(float(np.linalg.norm(b - a)) for a, b in itertools.pairwise(points))
        for j in chain:
            v = model.joints[j].idx_v
            if self.prismatic[v]:
                bound += max(abs(self.lower[v] - q0[v]), abs(self.upper[v] - q0[v]))
        return np.array(points[0]), bound

    def position(self, q: np.ndarray) -> np.ndarray:
        """h(q), the end-effector position in the arm root [m]."""
        return self.pose(q)[0]

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The end-effector's position [m] and rotation matrix in the arm root."""
        pin = self._pin
        pin.framesForwardKinematics(self.model, self.data, q)
        placement = self.data.oMf[self.frame_id]
        return np.array(placement.translation), np.array(placement.rotation)

    def link_positions(self, q: np.ndarray) -> np.ndarray:
        """Positions of every joint and of the end-effector in the arm root, for drawing."""
        pin = self._pin
        pin.framesForwardKinematics(self.model, self.data, q)
        pts = [self.data.oMi[i].translation for i in range(1, self.model.njoints)]
        pts.append(self.data.oMf[self.frame_id].translation)
        return np.array(pts)


def _check_urdf_xml(file: FilePath) -> dict[str, str]:
    """A URDF must be an XML document whose root is <robot>: said in one line, before
    urdfdom sees it. Returns its joints that cannot be driven, {joint: why}, refused when on
    the chain to the end-effector and not locked: a <mimic> joint (Pinocchio reads it as a
    free one, which the controller would drive as a joint of its own), and a moving joint
    whose <axis> is zero (it moves nothing; the error had said its links had no inertia)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(file).getroot()
    except ET.ParseError as exc:
        raise RobotError("urdf", detail=f"{str(file)!r} is not XML ({exc})") from None
    except OSError as exc:
        raise RobotError("urdf", detail=f"cannot read {str(file)!r} ({exc.strerror})") from None
    if root.tag != "robot":
        raise RobotError(
            "urdf", detail=f"{str(file)!r} has root element <{root.tag}>; a URDF's is <robot>"
        )
    undriven = {}
    for joint in root.iter("joint"):
        name = str(joint.get("name"))
        mimic = joint.find("mimic")
        axis = joint.find("axis")
        if mimic is not None:
            undriven[name] = (
                f"mimics {str(mimic.get('joint'))!r} (<mimic>) on the chain to the end-effector; "
                "the controller would drive it as a joint of its own: lock it "
                "(robot.locked_joints) or remove the tag"
            )
        elif joint.get("type") in _MOVING and axis is not None and _zero_axis(axis.get("xyz")):
            undriven[name] = (
                f'has a zero axis (<axis xyz="{axis.get("xyz")}">) on the chain to the '
                "end-effector: it moves nothing; give it a direction, or lock it "
                "(robot.locked_joints)"
            )
    return undriven


#: the URDF joint types that move along or about their <axis>
_MOVING = ("revolute", "continuous", "prismatic")


def _zero_axis(xyz: str | None) -> bool:
    """True when an <axis xyz="..."> reads as three zeros (a text that does not read as
    three numbers is left to urdfdom, which says so)."""
    try:
        values = [float(v) for v in (xyz or "").split()]
    except ValueError:
        return False
    return len(values) == 3 and all(v == 0.0 for v in values)


def _check_frame(model, ee_frame: str, where: str) -> None:
    frame_id(model, ee_frame, where)


#: when several frames share the end-effector's name (a link and the joint that moves it,
#: say), the first of these types is the one meant
_FRAME_PREFERENCE = ("BODY", "OP_FRAME", "FIXED_JOINT", "JOINT", "SENSOR")


def frame_id(model, name: str, where: str = "the model") -> int:
    """The id of the frame ``name``: a body (link) or operational frame before a joint frame
    of the same name; a :class:`RobotError` listing the frames when there is none, or the
    candidates when the name is ambiguous within one type."""
    import pinocchio as pin

    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    if not ids:
        names = list(dict.fromkeys(f.name for f in model.frames if f.name != "universe"))
        nearest = _nearest_names(name, names)
        raise RobotError("ee_frame", detail=f"no frame {name!r} in {where}; {nearest}frames "
                         "are " + ", ".join(names))  # fmt: skip
    for kind in _FRAME_PREFERENCE:
        typed = [i for i in ids if model.frames[i].type == getattr(pin.FrameType, kind)]
        if len(typed) == 1:
            return typed[0]
        if typed:
            candidates = ", ".join(f"#{i} (parent joint {model.names[model.frames[i].parentJoint]})"
                                   for i in typed)  # fmt: skip
            raise RobotError(
                "ee_frame",
                detail=f"{len(typed)} {kind.lower()} frames are named {name!r} in {where}: "
                f"{candidates}; rename one in the URDF",
            )
    return ids[0]


def _nearest_names(name: str, names: list[str]) -> str:
    """The names nearest ``name`` among ``names`` (a model's frames, example-robot-data's
    robots; those that hold it or it holds, then difflib's close matches), as the start of
    an error's detail ("" when none is near): a robot's frames run to hundreds (baxter's
    146), and the one meant is rarely found by reading them all."""
    import difflib

    low = name.lower()
    holding = [
        f
        for f in names
        if (len(low) >= 3 and low in f.lower()) or (len(f) >= 4 and f.lower() in low)
    ]  # (a letter or two is in every name)
    close = difflib.get_close_matches(name, names, n=NEAREST_NAMES, cutoff=0.6)
    nearest = list(dict.fromkeys([*holding, *close]))[:NEAREST_NAMES]
    return f"the nearest names: {', '.join(nearest)}; " if nearest else ""


#: how many of the nearest names an unknown ``ee_frame`` or ``arm`` error gives first
NEAREST_NAMES = 5


def _chain_model(model, ee_frame: str, where: str, locked_names=()):
    """``model`` with every joint off the root-to-``ee_frame`` chain, and every joint named
    in ``locked_names``, locked at neutral; a free-flyer or planar joint at the chain's root
    (a floating base) is locked too, so the arm's root is the mount; continuous joints become
    revolute joints without position limits (:func:`_plain_angles`)."""
    import pinocchio as pin

    _check_frame(model, ee_frame, where)
    names = [model.names[j] for j in range(1, model.njoints)]
    for name in locked_names:
        if name not in names:
            raise RobotError("locked_joints", detail=f"no joint {name!r} in {where}; joints are "
                             + ", ".join(names))  # fmt: skip
    joint = model.frames[frame_id(model, ee_frame, where)].parentJoint
    chain: list[int] = []
    while joint > 0:
        chain.insert(0, joint)
        joint = model.parents[joint]
    floating = [j for j in chain[:1] if _kind(model, j) in FLOATING]
    chain = [j for j in chain if j not in floating]
    if not chain:
        raise RobotError("ee_frame", detail=f"{ee_frame!r} is not moved by any joint of {where}")
    for j in chain:
        if model.joints[j].nv != 1:
            raise RobotError(
                "arm",
                detail=f"joint {model.names[j]!r} of {where} is a {_kind(model, j)} joint (with "
                f"{model.joints[j].nv} degrees of freedom) inside the chain; only revolute, "
                "continuous and prismatic joints are supported",
            )
    if all(model.names[j] in locked_names for j in chain):
        raise RobotError("locked_joints", list(locked_names), f"it locks every joint that "
                         f"moves {ee_frame!r}; at least one must move")  # fmt: skip
    locked = [j for j in range(1, model.njoints)
              if j not in chain or model.names[j] in locked_names]  # fmt: skip
    if locked:
        # Pinocchio's reduction finds frames by name alone: a joint that shares its name with
        # a link (SO-100's "gripper"), or a fixed joint that does (Z1's "gripperStator" on
        # B1), makes it refuse, so every frame and joint carries a unique name through it,
        # and gets its own back after
        model = model.copy()  # (the caller's model keeps its names)
        bodies = {f.name for f in model.frames if f.type != pin.FrameType.JOINT}
        for j in range(1, model.njoints):
            if model.names[j] in bodies:
                model.names[j] = model.names[j] + _UNIQUE
        seen: set[str] = set()
        for k, frame in enumerate(model.frames):
            if frame.type == pin.FrameType.JOINT and frame.name in bodies:
                frame.name = frame.name + _UNIQUE
            elif frame.name in seen:  # the second of two frames of one name
                frame.name = f"{frame.name}{_UNIQUE}{k}"
            seen.add(frame.name)
        model = pin.buildReducedModel(model, locked, pin.neutral(model))
        for j in range(1, model.njoints):
            model.names[j] = model.names[j].split(_UNIQUE)[0]
        for frame in model.frames:
            frame.name = frame.name.split(_UNIQUE)[0]
    return _plain_angles(model)


_UNIQUE = "\x00joint"


def _reference_angles(model, q0, joint_names: list[str]) -> np.ndarray | None:
    """The chain's joint angles in the full model's reference configuration ``q0`` (a
    continuous joint's cos/sin pair read as its angle); None without one, or when it is only
    the neutral configuration (example-robot-data gives q0 = neutral to robots without an
    SRDF reference state)."""
    import pinocchio as pin

    if q0 is None or len(q0) != model.nq or np.allclose(q0, pin.neutral(model)):
        return None
    angles = []
    for name in joint_names:
        joint = model.joints[model.getJointId(name)]
        i = joint.idx_q
        if joint.nq == 2:  # continuous: (cos, sin)
            angles.append(float(np.arctan2(q0[i + 1], q0[i])))
        else:
            angles.append(float(q0[i]))
    return np.array(angles)


def _into_limits(angles: np.ndarray, arm: Arm) -> np.ndarray:
    """``angles`` with each revolute joint's angle that lies outside its limits by whole
    turns taken the turns back inside (the same posture: Kinova's SRDF home gives
    j2s6s200_joint_3 −90°, a joint whose range is [19°, 341°], where it is at 270°)."""
    turn = 2.0 * np.pi
    inside = angles.copy()
    for i, (a, lo, hi) in enumerate(zip(angles, arm.lower, arm.upper, strict=True)):
        if arm.prismatic[i] or lo <= a <= hi or not (np.isfinite(lo) and np.isfinite(hi)):
            continue
        wrapped = lo + (a - lo) % turn
        if wrapped <= hi:
            inside[i] = wrapped
    return inside


#: root joints that are a floating base, locked at neutral: the arm's root is then the mount
FLOATING = ("free-flyer", "planar")


def _kind(model, j: int) -> str:
    """A joint's kind in words: free-flyer, planar, spherical, continuous, revolute, …"""
    short = model.joints[j].shortname()
    for key, word in (("FreeFlyer", "free-flyer"), ("Planar", "planar"),
                      ("Spherical", "spherical"), ("Unbounded", "continuous"),
                      ("RUB", "continuous"), ("Translation", "translation")):  # fmt: skip
        if key in short:
            return word
    return "prismatic" if short.startswith(("JointModelP", "JointModelPrismatic")) else "revolute"


def _plain_angles(model):
    """``model`` with its continuous joints (a cos/sin pair each in Pinocchio) as revolute
    joints about the same axis without position limits, so that q is one angle a joint."""
    import pinocchio as pin

    if model.nq == model.nv:
        return model
    out = pin.Model()
    out.name, out.gravity = model.name, model.gravity
    for j in range(1, model.njoints):
        joint = model.joints[j]
        short = joint.shortname()
        v = slice(joint.idx_v, joint.idx_v + joint.nv)
        q = slice(joint.idx_q, joint.idx_q + joint.nq)
        if joint.nq == 2 and joint.nv == 1:  # continuous
            if short.startswith("JointModelRUB"):  # about x, y or z
                plain = getattr(pin, f"JointModelR{short[-1]}")()
            else:  # about any axis
                plain = pin.JointModelRevoluteUnaligned(np.array(joint.extract().axis))
            lower, upper = np.array([-np.inf]), np.array([np.inf])
        else:
            plain = joint
            lower, upper = model.lowerPositionLimit[q], model.upperPositionLimit[q]
        limits = (model.effortLimit[v], model.velocityLimit[v], lower, upper)
        added = out.addJoint(model.parents[j], plain, model.jointPlacements[j], model.names[j],
                             *limits)  # fmt: skip
        out.inertias[added] = model.inertias[j]
    for name in ("armature", "damping", "friction", "rotorInertia", "rotorGearRatio"):
        if hasattr(model, name) and len(getattr(model, name)) == model.nv:
            setattr(out, name, np.array(getattr(model, name)))
    for frame in list(model.frames)[1:]:
        out.addFrame(pin.Frame(frame.name, frame.parentJoint, frame.parentFrame,
                               frame.placement, frame.type, frame.inertia), False)  # fmt: skip
    return out


def _bounds_or_none(values, n: int) -> np.ndarray | None:
    """``values`` as n positive finite bounds, or None where they are not (the controller's
    own check of its input limits names what is wrong with them)."""
    if values is None:
        return None
    try:
        arr = np.array(values, dtype=float).ravel()
    except (TypeError, ValueError):
        return None
    if arr.shape != (n,) or not np.all(np.isfinite(arr) & (arr > 0.0)):
        return None
    return arr


def assumed_limits(
    limit, names: list[str], prismatic: list[bool], kind: str,
    given_instead: np.ndarray | None = None,
) -> tuple[np.ndarray, dict[str, float]]:  # fmt: skip
    """The arm's ``kind`` ("effort" or "velocity") limits from the model's, one per joint
    named in ``names``: a joint given none (inf, 0 or NaN: a URDF's continuous joint has no
    ``<limit>``, Bravo 7's three rolls) is bounded at the largest the model gives another
    joint of its kind (revolute or prismatic: N·m and N, rad/s and m/s are not compared).
    Eq. (31) scales each input by its bound, so a torque without one cannot be scaled, and
    a light wrist without a velocity bound spun up to 500 rad/s while the QP leant on it.
    Returns the limits and the assumed ones by joint name. A joint that no joint of its
    kind gives a figure to assume from is refused for its effort and left without a
    velocity limit (as a model without any). ``given_instead``, one bound per joint (the
    scenario's ``controller.input_limits``), is taken where the model gives none, before
    anything is assumed."""
    limit = np.array(limit, float)
    linear = np.array(prismatic, bool)
    given = np.isfinite(limit) & (limit > 0.0)
    if given_instead is not None:
        limit[~given] = given_instead[~given]
        given = np.ones_like(given)
    assumed = {}
    for i in (int(k) for k in np.flatnonzero(~given)):
        same = given & (linear == linear[i])
        if not np.any(same) and kind == "velocity":  # nothing to assume: it stays unbounded
            continue
        if not np.any(same):
            what = "prismatic" if linear[i] else "revolute"
            raise RobotError(
                "arm",
                detail=f"the model gives joint {names[i]!r} no {kind} limit "
                f"({limit[i]:g}), nor any other {what} joint one to assume from; "
                "give input limits (controller.input_limits in a scenario; make_robot's "
                "effort_limits in the library)",
            )
        limit[i] = assumed[names[i]] = float(np.max(limit[same]))  # (same: given ones only)
    return limit, assumed


def joints_view(matrix: np.ndarray) -> np.ndarray:
    """A (6, N) Jacobian of Pinocchio's (data.J, data.dJ, a frame's) as a (6, N) view of its
    memory, N = 1 too: for a single joint eigenpy hands the (6, 1) matrix over as a vector
    of 6, which the compiled step cannot index by joint and an SVD refuses."""
    return matrix if matrix.ndim == 2 else matrix.reshape(matrix.shape[0], 1)
