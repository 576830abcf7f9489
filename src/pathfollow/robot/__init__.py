"""Robot models: the arm from a URDF (Pinocchio), the wheeled base (eq. 3), the output (eq. 6)."""

from .arm import Actuator, Arm, example_robot_names
from .base import KINDS, Base
from .factory import make_robot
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
    "example_robot_names",
    "make_robot",
    "output_kinematics",
    "paper_robot",
]
