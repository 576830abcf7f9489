"""Robot models: the arm from a URDF (Pinocchio), the wheeled base (eq. 3), the output (eq. 6)."""

from .arm import Actuator, Arm
from .base import KINDS, Base
from .model import MobileManipulator, Mount, RobotState, output_kinematics
from .paper import paper_robot

__all__ = [
    "KINDS",
    "Actuator",
    "Arm",
    "Base",
    "MobileManipulator",
    "Mount",
    "RobotState",
    "output_kinematics",
    "paper_robot",
]
