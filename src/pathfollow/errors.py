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


class ConfigError(PathfollowError):
    """A configuration value the library cannot take, with its fields.

    Attributes:
        name: the argument or field as the library calls it (``"transversal_poles"``,
            ``"weights[3]"``); the scenario loader maps it to the key the user wrote.
        value: what was given.
        requirement: what would be valid (``"expected two negative real poles [1/s]"``).
        shown_value: how the message writes ``value`` (default :func:`shown`).
    """

    def __init__(self, name: str, value: Any, requirement: str, shown_value: str | None = None):
        self.name, self.value, self.requirement = name, value, requirement
        self.shown_value = shown(value) if shown_value is None else shown_value
        super().__init__(f"{name}: got {self.shown_value}; {requirement}")

    @property
    def key(self) -> str:
        """``name`` without its index or note: ``"weights[3]"`` → ``"weights"``."""
        return self.name.split("[")[0].split(" ")[0]

    def renamed(self, key: str) -> ScenarioError:
        """The same error under the scenario key ``key`` (its index and note kept)."""
        return ScenarioError(f"{key}{self.name[len(self.key):]}: got {self.shown_value}; "
                             f"{self.requirement}")  # fmt: skip
