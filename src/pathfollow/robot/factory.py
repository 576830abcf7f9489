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
    return Arm(model, arm.ee_frame, actuator)
