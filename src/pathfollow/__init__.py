"""pathfollow: path following for wheeled mobile manipulators.

One controller moves the arm and the base together so that the end-effector follows a spline
path, after Gill, Kulić and Nielsen, *Path Following for Mobile Manipulators*.
"""

from .errors import PathError, PathfollowError, RobotError, ScenarioError
from .path import Chart, Path

__all__ = ["Chart", "Path", "PathError", "PathfollowError", "RobotError", "ScenarioError"]
__version__ = "0.1.0"
