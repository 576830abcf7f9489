"""The robot as a URDF for viewers (Foxglove's 3-D panel, RViz): the base, the mount and the
arm's kept joints, drawn with simple shapes.

Link names follow the frames that :mod:`pathfollow.bag` publishes on ``/tf``: ``base_link``
(the base frame of eq. 6, on the ground), ``arm_root`` (the mount), ``<joint>_link`` for each
kept joint (the joint's own frame, as in the MuJoCo plant) and ``tool`` (the end-effector
frame). Geometry is for looking at, not for collision: a box of the base's footprint, a
sphere at each joint and a cylinder from each joint to the next.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np

from .model import MobileManipulator

BASE_LINK, ARM_ROOT, TOOL = "base_link", "arm_root", "tool"
LINK_RADIUS = 0.03  # [m] of the drawn links
BASE_COLOUR, ARM_COLOUR = "0.35 0.35 0.4 1", "0.9 0.45 0.1 1"


def link_name(joint: str) -> str:
    """The frame (and URDF link) that a kept joint moves."""
    return f"{joint}_link"


def arm_tree(robot: MobileManipulator) -> list[tuple[str, str]]:
    """(parent frame, child frame) of each kept joint, in the model's order."""
    model = robot.arm.model
    names = [model.names[i] for i in range(model.njoints)]
    tree = []
    for i in range(1, model.njoints):
        parent = model.parents[i]
        tree.append((ARM_ROOT if parent == 0 else link_name(names[parent]), link_name(names[i])))
    return tree


def tool_parent(robot: MobileManipulator) -> str:
    """The frame the tool is fixed to."""
    model = robot.arm.model
    joint = model.frames[robot.arm.frame_id].parentJoint
    return ARM_ROOT if joint == 0 else link_name(model.names[joint])


def urdf(robot: MobileManipulator, name: str = "pathfollow_robot") -> str:
    """The URDF text of ``robot``: parseable by urdfdom and Pinocchio, its forward
    kinematics that of the controller's model."""
    import pinocchio as pin

    arm = robot.arm
    model = arm.model
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    length, width = robot.base.footprint
    height = float(np.clip(robot.mount.z, 0.05, 0.4))
    out = [f'<?xml version="1.0"?>\n<robot name={quoteattr(name)}>']
    out.append(_material("base", BASE_COLOUR) + _material("arm", ARM_COLOUR))
    out.append(_link(BASE_LINK, [_box((0.0, 0.0, height / 2), (length, width, height))]))
    out.append(_link(ARM_ROOT, []))
    mount = robot.mount
    out.append(_fixed("mount", BASE_LINK, ARM_ROOT, (mount.x, mount.y, mount.z), (0, 0, mount.yaw)))
    tool_placement = model.frames[arm.frame_id].placement
    tool_joint = model.frames[arm.frame_id].parentJoint
    for i, (parent, child) in enumerate(arm_tree(robot), start=1):
        ends = [model.jointPlacements[j].translation for j in range(1, model.njoints)
                if model.parents[j] == i]  # fmt: skip
        if tool_joint == i:
            ends.append(tool_placement.translation)
        shapes = [_sphere(1.4 * LINK_RADIUS)] + [
            _cylinder(e) for e in ends if np.linalg.norm(e) > 1e-6
        ]
        out.append(_link(child, shapes))
        placement = model.jointPlacements[i]
        S = np.array(data.joints[i].S).ravel()
        prismatic = arm.prismatic[i - 1]
        axis = S[:3] if prismatic else S[3:]
        kind = "prismatic" if prismatic else "revolute"
        lower, upper = arm.lower[i - 1], arm.upper[i - 1]
        if not (np.isfinite(lower) and np.isfinite(upper)):
            kind, limit = "continuous", ""
        else:
            effort = float(arm.actuator.limit[i - 1])
            speed = float(model.velocityLimit[model.joints[i].idx_v])
            limit = (f'<limit lower="{lower:.9g}" upper="{upper:.9g}" effort="{effort:.9g}" '
                     f'velocity="{speed:.9g}"/>')  # fmt: skip
        out.append(
            f'<joint name={quoteattr(model.names[i])} type="{kind}">'
            f"<parent link={quoteattr(parent)}/><child link={quoteattr(child)}/>"
            f"{_origin(placement.translation, pin.rpy.matrixToRpy(placement.rotation))}"
            f'<axis xyz="{_v(axis)}"/>{limit}</joint>'
        )
    out.append(_link(TOOL, []))
    out.append(_fixed("tool_joint", tool_parent(robot), TOOL, tool_placement.translation,
                      pin.rpy.matrixToRpy(tool_placement.rotation)))  # fmt: skip
    out.append("</robot>\n")
    return "\n".join(out)


def _v(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def _origin(xyz, rpy) -> str:
    return f'<origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>'


def _material(name: str, rgba: str) -> str:
    return f'<material name="{name}"><color rgba="{rgba}"/></material>'


def _link(name: str, visuals: list[str]) -> str:
    return f"<link name={quoteattr(name)}>{''.join(visuals)}</link>"


def _fixed(name: str, parent: str, child: str, xyz, rpy) -> str:
    return (f'<joint name={quoteattr(name)} type="fixed"><parent link={quoteattr(parent)}/>'
            f"<child link={quoteattr(child)}/>{_origin(xyz, rpy)}</joint>")  # fmt: skip


def _box(centre, size) -> str:
    return (f"<visual>{_origin(centre, (0, 0, 0))}<geometry><box size=\"{_v(size)}\"/></geometry>"
            '<material name="base"/></visual>')  # fmt: skip


def _sphere(radius: float) -> str:
    return (f'<visual><geometry><sphere radius="{radius:.9g}"/></geometry>'
            '<material name="arm"/></visual>')  # fmt: skip


def _cylinder(end: np.ndarray) -> str:
    """A cylinder from the frame's origin to ``end`` (in the frame)."""
    import pinocchio as pin

    end = np.asarray(end, dtype=float)
    length = float(np.linalg.norm(end))
    turn = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), end / length)
    rpy = pin.rpy.matrixToRpy(turn.toRotationMatrix())
    return (f"<visual>{_origin(end / 2, rpy)}<geometry><cylinder radius=\"{LINK_RADIUS}\" "
            f'length="{length:.9g}"/></geometry><material name="arm"/></visual>')  # fmt: skip
