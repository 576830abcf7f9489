"""One root exception and its children; each is a ``ValueError`` so callers can catch what
they already know.

Every message names the field, the value received and what would be valid; :func:`shown`
writes the value as the user gave it.
"""

import math
from typing import Any

import numpy as np


def shown(value: Any) -> str:
    """``value`` as the user wrote it: numpy arrays and numbers as plain lists and numbers
    (no ``np.float64(...)``), long values shortened."""
    if hasattr(value, "tolist"):  # a numpy array or scalar
        value = value.tolist()
    if isinstance(value, list | tuple):
        value = [v.tolist() if hasattr(v, "tolist") else v for v in value]
    text = repr(value)
    return text if len(text) <= 120 else text[:100] + " ... " + text[-15:]


def shown_point(point: Any, digits: int = 4) -> str:
    """A point for a message, ``[100, 0, 0.8]``: each coordinate to ``digits`` significant
    digits, those below 1e-9 of the largest shown as 0 (not numpy's ``[ 1.e+02 -2.e-15
    8.e-01]``)."""
    values = [float(v) for v in np.ravel(point)]
    scale = max((abs(v) for v in values), default=0.0)
    return "[" + ", ".join(f"{(0.0 if abs(v) <= 1e-9 * scale else v) + 0.0:.{digits}g}"
                           for v in values) + "]"  # fmt: skip


def float_vector(value: Any) -> np.ndarray:
    """``value`` as a contiguous float64 array (itself when it is one), or a TypeError or
    ValueError for text, a complex number or what numpy cannot read as real numbers: the
    caller names the field and checks the shape."""
    if isinstance(value, str | bytes) or np.iscomplexobj(value):
        raise TypeError("not real numbers")
    return np.ascontiguousarray(value, dtype=float)


def is_duration(dt: Any) -> bool:
    """True for a positive, finite number of seconds (not a bool): a step's or a hold's dt."""
    number = not isinstance(dt, bool) and isinstance(dt, int | float | np.floating)
    return number and math.isfinite(dt) and dt > 0.0


class Terminated(BaseException):
    """SIGTERM (e.g. from ``timeout``), raised by the command line's handler as Ctrl-C raises
    KeyboardInterrupt. :func:`pathfollow.sim.simulate` stopped by either keeps the run so far
    as the exception's ``result`` (its termination says when), and re-raises it."""


#: what stops a run from outside: Ctrl-C, a termination signal
STOPS = (KeyboardInterrupt, Terminated)


def stopped_how(stop: BaseException) -> str:
    """The word a run's termination and the command line's last line use: "terminated" for
    SIGTERM (:class:`Terminated`), "interrupted" for Ctrl-C."""
    return "terminated" if isinstance(stop, Terminated) else "interrupted"


def run_so_far(stop: BaseException) -> Any:
    """The run (a :class:`~pathfollow.sim.Result`) that a stop (:data:`STOPS`) carries as its
    ``result``, or None when it came before the run started."""
    return getattr(stop, "result", None)


class PathfollowError(ValueError):
    """Root of every error pathfollow raises on bad input."""


class ScenarioError(PathfollowError):
    """A scenario key that does not exist, or a value it cannot take."""


_UNSET: Any = object()


class ConfigError(PathfollowError):
    """A value the library cannot take, with its fields.

    Attributes:
        name: the argument or field as the library calls it (``"transversal_poles"``,
            ``"weights[3]"``); the scenario loader maps it to the key the user wrote.
        value: what was given (absent for a message of its own, see ``detail``).
        requirement: what would be valid (``"expected two negative real poles [1/s]"``).
        shown_value: how the message writes ``value`` (default :func:`shown`).
        detail: everything after ``name:`` in the message; by default
            ``got <shown_value>; <requirement>``.
    """

    def __init__(
        self, name: str, value: Any = _UNSET, requirement: str = "",
        shown_value: str | None = None, detail: str | None = None,
    ):  # fmt: skip
        self.name, self.value, self.requirement = name, value, requirement
        self.shown_value = shown(value) if shown_value is None else shown_value
        self.detail = f"got {self.shown_value}; {requirement}" if detail is None else detail
        super().__init__(f"{name}: {self.detail}")

    @property
    def key(self) -> str:
        """``name`` without its index or note: ``"weights[3]"`` → ``"weights"``."""
        return self.name.split("[")[0].split(" ")[0]

    def renamed(self, key: str) -> ScenarioError:
        """The same error under the scenario key ``key`` (its index and note kept)."""
        return ScenarioError(f"{key}{self.name[len(self.key) :]}: {self.detail}")


class PathError(ConfigError):
    """Bad waypoints, an unknown frame, or a curve the chosen frame cannot describe."""


class RobotError(ConfigError):
    """An unknown robot, frame or joint, or an inconsistent robot description."""
