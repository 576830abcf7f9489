"""pathfollow: path following for wheeled mobile manipulators.

One controller moves the arm and the base together so that the end-effector follows a spline
path, after Gill, Kulić and Nielsen, *Path Following for Mobile Manipulators*.
"""

from .kernel_cache import install as _install_kernel_cache

_install_kernel_cache()  # before any kernel is defined: one stamp for all their sources

from .errors import PathError, PathfollowError, RobotError, ScenarioError  # noqa: E402
from .path import Chart, Path  # noqa: E402

__all__ = ["Chart", "Path", "PathError", "PathfollowError", "RobotError", "ScenarioError"]
__version__ = "0.1.0"
