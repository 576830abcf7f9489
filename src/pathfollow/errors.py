"""One root exception and its children; each is a ``ValueError`` so callers can catch what
they already know.

Every message names the field, the value received and what would be valid; :func:`shown`
writes the value as the user gave it.
"""

from typing import Any


def shown(value: Any) -> str:
    """``value`` as the user wrote it: numpy arrays and numbers as plain lists and numbers
    (no ``np.float64(...)``), long values shortened."""
    if hasattr(value, "tolist"):  # a numpy array or scalar
        value = value.tolist()
    if isinstance(value, list | tuple):
        value = [v.tolist() if hasattr(v, "tolist") else v for v in value]
    text = repr(value)
    return text if len(text) <= 120 else text[:100] + " ... " + text[-15:]


class PathfollowError(ValueError):
    """Root of every error pathfollow raises on bad input."""


class PathError(PathfollowError):
    """Bad waypoints, an unknown frame, or a curve the chosen frame cannot describe."""


class RobotError(PathfollowError):
    """An unknown robot, frame or joint, or an inconsistent robot description."""


class ScenarioError(PathfollowError):
    """A scenario key that does not exist, or a value it cannot take."""
