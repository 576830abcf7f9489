"""Build a mobile manipulator from names: an arm (example-robot-data, a URDF, or the paper's),
a base kind, a mount and an output."""

from __future__ import annotations

import math
from pathlib import Path as FilePath

import numpy as np

from ..errors import RobotError
from .arm import Actuator, Arm, example_robot, missing_tool_frame, urdf_model
from .base import KINDS, Base
from .model import MobileManipulator, Mount
from .paper import MOUNT, paper_arm

#: the farthest an arm's root may sit from its base's origin, per coordinate [m]: no base
#: carries an arm further (a mount 1e9 m up ran and reported a cross-track of 1e12 mm)
MAX_MOUNT_OFFSET = 100.0


def make_robot(
    arm: str | None = None,
    urdf: str | FilePath | None = None,
    ee_frame: str | None = None,
    base: str = "diff-drive",
    mount: Mount | None = None,
    output_dim: int = 3,
    pitch_axis: str = "z",
    wheelbase: float = Base.wheelbase,
    steering_limit: float = Base.steering_limit,
    steering_rate_limit: float = Base.steering_rate_limit,
    footprint: tuple[float, float] | None = None,
    locked_joints: list[str] | tuple[str, ...] = (),
    armature: float | list[float] | None = None,
    effort_limits: list[float] | None = None,
) -> MobileManipulator:
    """A robot from an example-robot-data name (``arm``) or a URDF file (``urdf``), or the
    paper's voltage-driven 4-DOF arm when neither is given; torque inputs for the others.

    ``mount`` defaults to the arm root at the base origin (the paper's mount for its arm).
    ``armature`` adds reflected rotor inertia [kg·m²] per joint (one number: the same for
    each) to a torque-driven arm (URDFs rarely carry it; a link with almost no inertia
    otherwise makes the dynamics stiff, and one with none makes M singular, which is refused).
    ``effort_limits`` [N·m or N], one per joint of the arm, bound the inputs of the joints
    the model gives no effort limit (the controller's ``input_limits`` in a scenario); where
    none is given, such a joint takes the largest bound of its kind, or is refused.
    """
    if isinstance(output_dim, bool) or not isinstance(output_dim, int | np.integer):
        raise RobotError("output_dim", output_dim, "valid values are 2, 3, 4 (an integer)")
    if isinstance(locked_joints, str):  # one joint's name
        locked_joints = [locked_joints]
    if not isinstance(locked_joints, list | tuple) or not all(
        isinstance(name, str) for name in locked_joints
    ):
        raise RobotError("locked_joints", locked_joints, "expected a list of joint names")
    if footprint is not None:
        _check_footprint(footprint)
    if mount is not None and not isinstance(mount, Mount):
        raise RobotError("mount", mount, "expected a Mount(x, y, z, yaw) [m, m, m, rad]")
    if mount is not None:
        offset = [mount.x, mount.y, mount.z]
        if not all(math.isfinite(v) for v in [*offset, mount.yaw]):
            raise RobotError("mount", [*offset, mount.yaw], "expected finite numbers")
        if max(abs(v) for v in offset) > MAX_MOUNT_OFFSET:
            raise RobotError("mount", offset, f"expected the arm's root within "
                             f"{MAX_MOUNT_OFFSET:g} m of the base's origin [m]")  # fmt: skip
    if arm is not None and urdf is not None:
        raise RobotError("arm", detail=f"give arm ({arm!r}) or urdf ({str(urdf)!r}), not both")
    if arm is None and urdf is None:
        if ee_frame not in (None, "tool"):
            raise RobotError(
                "ee_frame", detail=f"got {ee_frame!r}; the paper's arm has only 'tool'"
            )
        if armature is not None:
            raise RobotError("armature", armature, "the paper's arm is driven by DC motors "
                             "whose rotor inertia is its own (robot/paper.py); an armature is "
                             "for an arm from arm or urdf")  # fmt: skip
        if locked_joints:
            raise RobotError("locked_joints", list(locked_joints), "the paper's arm has no "
                             "joint to lock; locked_joints is for an arm from arm or "
                             "urdf")  # fmt: skip
        chain, name, default_mount = paper_arm(), "paper", MOUNT
    else:
        if not ee_frame:
            if arm is not None:
                raise missing_tool_frame(example_robot(arm).model, arm)
            raise missing_tool_frame(urdf_model(str(urdf))[0], FilePath(str(urdf)).name)
        if arm is not None:
            chain = Arm.from_example_robot_data(arm, ee_frame, locked=locked_joints,
                                                effort_limits=effort_limits)  # fmt: skip
            name = arm
        else:
            chain = Arm.from_urdf(str(urdf), ee_frame, locked=locked_joints,
                                  effort_limits=effort_limits)  # fmt: skip
            name = FilePath(str(urdf)).stem
        default_mount = Mount()
        if armature is not None:
            chain = _with_armature(chain, armature)
        else:
            chain = _with_gimbal_armature(chain)
        chain.check_joints_move()
    if base not in KINDS:
        raise RobotError("base", detail=f"got {base!r}; valid bases are {', '.join(KINDS)}")
    vehicle = Base(
        base, wheelbase=wheelbase if base == "car-like" else 0.0,
        footprint=footprint or KINDS[base].footprint, steering_limit=steering_limit,
        steering_rate_limit=steering_rate_limit,
        ideal=arm is None and urdf is None and base == "diff-drive",  # the paper's robot
    )  # fmt: skip
    return MobileManipulator(chain, vehicle, mount or default_mount, output_dim,
                             name=f"{name}-{base}", pitch_axis=pitch_axis)  # fmt: skip


def _check_footprint(footprint) -> None:
    """Refuse a footprint that is not two positive lengths [m] (a RobotError)."""
    expected = "expected (length, width) [m], two positive numbers"
    try:
        values = np.asarray(footprint, dtype=float)
    except (TypeError, ValueError):
        raise RobotError("footprint", footprint, expected) from None
    if values.shape != (2,) or not (np.isfinite(values).all() and (values > 0.0).all()):
        raise RobotError("footprint", footprint, expected)


#: the armature a joint without inertia of its own is given where the scenario gives none,
#: as a share of the inertia it moves at the neutral posture, M_jj (:func:`_with_gimbal_armature`)
GIMBAL_ARMATURE_SHARE = 0.01


def _with_gimbal_armature(arm: Arm) -> Arm:
    """``arm`` with an armature of GIMBAL_ARMATURE_SHARE M_jj(neutral) on each joint whose
    own body has no mass, no inertia and no armature: a URDF's spherical joint split into
    three revolute ones through massless links (example-robot-data's ``human``: shoulder,
    lumbar and thoracic Z-X-Y chains). M(q) of such a chain is singular where its first and
    last axes align (the middle angle at ±90°, inside the shoulder's range): the combination
    that turns the two aligned joints against each other moves nothing, so the smallest
    torque difference spins them apart (the human's shoulder went to 1470 rad/s in 3 ms and
    the state became non-finite). A real joint's rotor has inertia; the share keeps M
    regular there and changes the arm's dynamics by at most 1 % of a joint's own. A joint
    that moves no inertia at all (M_jj = 0: a chain's massless last links) gets none and is
    refused by :meth:`~pathfollow.robot.arm.Arm.check_joints_move` as before. The run's notes
    name the joints (``robot.armature`` sets them)."""
    import pinocchio as pin

    model = arm.model
    bare = [model.joints[j].idx_v for j in range(1, model.njoints)
            if model.inertias[j].mass == 0.0 and not np.any(model.inertias[j].inertia)
            and model.armature[model.joints[j].idx_v] == 0.0]  # fmt: skip
    if not bare:
        return arm
    M = pin.crba(model, model.createData(), pin.neutral(model))
    assumed = {arm.joint_names[i]: GIMBAL_ARMATURE_SHARE * float(M[i, i])
               for i in bare if M[i, i] > 0.0}  # fmt: skip
    if not assumed:
        return arm
    values = np.array(arm.actuator.armature, float)
    for name, value in assumed.items():
        values[arm.joint_names.index(name)] += value
    chain = _with_armature(arm, values.tolist())
    chain.assumed_armature = assumed
    return chain


def _with_armature(arm: Arm, armature: float | list[float]) -> Arm:
    values = np.asarray(armature, dtype=float)
    if values.ndim == 0:  # one value for every joint
        values = np.full(arm.n, float(values))
    if values.shape != (arm.n,) or not np.all(np.isfinite(values) & (values >= 0.0)):
        raise RobotError(
            "armature",
            detail=f"got {np.asarray(armature).tolist()}; expected {arm.n} non-negative "
            f"numbers [kg·m²] for {', '.join(arm.joint_names)}",
        )
    actuator = Actuator.torque(arm.actuator.limit, values)
    model = arm.model.copy()
    model.armature = np.array(model.armature) - arm.actuator.armature
    chain = Arm(model, arm.ee_frame, actuator)
    # what the arm was given beside its model: its reference posture (example-robot-data's
    # SRDF) and the words for the limits it assumed (the actuator carries the bounds)
    chain.reference = arm.reference
    chain.assumed_effort = dict(arm.assumed_effort)
    chain.assumed_velocity = dict(arm.assumed_velocity)
    return chain
