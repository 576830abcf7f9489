"""One root exception and its children; each is a ``ValueError`` so callers can catch what
they already know.

Every message names the field, the value received and what would be valid.
"""


class PathfollowError(ValueError):
    """Root of every error pathfollow raises on bad input."""


class PathError(PathfollowError):
    """Bad waypoints, an unknown frame, or a curve the chosen frame cannot describe."""


class RobotError(PathfollowError):
    """An unknown robot, frame or joint, or an inconsistent robot description."""


class ScenarioError(PathfollowError):
    """A scenario key that does not exist, or a value it cannot take."""
