"""Configuration fields that are also scenario keys: declared once, on the dataclass.

A field made with :func:`setting` carries what the scenario loader needs besides its default:
the kind of value it takes (:data:`EXPECTED`), its meaning with its unit, the scenario key when
that is not the field's name, and the conversion between the field's unit and the scenario's
(``steering_limit`` [rad] is ``robot.steering_limit_deg`` [°]). The loader builds its schema
from these (:func:`scenario_keys`) and the dataclass from a scenario's table by name
(:func:`from_scenario`); the dataclass checks the values in its constructor
(:func:`check_settings`), so a library user and a scenario file get the same checks.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable
from typing import Any, NamedTuple

from .errors import ConfigError, shown

#: what each kind of value accepts, as an error says it
EXPECTED = {
    "number": "a finite number",
    "positive": "a positive number",
    "nonneg": "a number >= 0",
    "count": "a whole number >= 0",
    "bool": "true or false",
    "string": "a string",
    "names": "a list of names",
    "numbers": "a list of finite numbers",
    "positives": "a list of positive numbers",
    "nonnegs": "a list of numbers >= 0",
    "nonneg_each": "a number >= 0 (the same for every joint) or a list of them, one a joint",
    "rows": "a list of rows of finite numbers, [[x, y, z], ...]",
    "speed": "a speed [m/s] or a list of [t, v] rows",
    "weights": (
        '"inertia", "identity", a list of positive numbers, a square matrix, or a table '
        "{arm = ..., base = ...}"
    ),
    "intervals": "a table joint_name = [lower, upper] [°]",
    "joint_values": "a table joint_name = a positive number",
}


MAX_MAGNITUDE = 1e12
"""The largest magnitude any number a setting takes may have. No quantity of a robot, a path
or a run comes near it in the units used here (m, s, rad, kg, N·m, V, Hz, counts), and a
larger one is a typo whose square or product overflows (a ``damping_threshold`` of 1e300
used to end in an OverflowError from deep inside the controller)."""


def is_number(v: Any) -> bool:
    """A finite real number (not a bool) of magnitude at most :data:`MAX_MAGNITUDE`."""
    real = isinstance(v, numbers.Real) and not isinstance(v, bool)
    return real and math.isfinite(v) and abs(v) <= MAX_MAGNITUDE


def too_large(v: Any) -> bool:
    """A finite real number beyond :data:`MAX_MAGNITUDE` (refused with its own words)."""
    real = isinstance(v, numbers.Real) and not isinstance(v, bool)
    return real and math.isfinite(v) and abs(v) > MAX_MAGNITUDE


#: the kinds whose values are not numbers: a number given there is wrong whatever its size
_NOT_NUMBERS = frozenset(EXPECTED[k] for k in ("bool", "string", "names"))


def expected(what: str, value: Any) -> str:
    """``what`` a setting expects, as an error says it, with the magnitude bound named when
    ``value`` (or a number in it) is finite but beyond it."""
    if what in _NOT_NUMBERS:
        return what
    items = value if isinstance(value, list | tuple) else [value]
    if any(too_large(v) for v in items):
        return f"{what} (of magnitude at most {MAX_MAGNITUDE:g})"
    return what


#: the scalar kinds' tests
SCALAR: dict[str, Callable[[Any], bool]] = {
    "number": is_number,
    "positive": lambda v: is_number(v) and v > 0,
    "nonneg": lambda v: is_number(v) and v >= 0,
    "count": lambda v: is_number(v) and v >= 0 and float(v).is_integer(),
    "bool": lambda v: isinstance(v, bool),
    "string": lambda v: isinstance(v, str),
}


def finite_vector(value: Any, name: str, count: int, what: str) -> tuple[float, ...]:
    """``value`` as ``count`` finite floats, or a :class:`ConfigError` naming ``name`` that
    says it expected ``what``."""
    import numpy as np

    if isinstance(value, bool) or (isinstance(value, list | tuple)
                                   and any(isinstance(v, bool) for v in value)):  # fmt: skip
        raise ConfigError(name, value, f"expected {what}", shown(value))
    try:
        arr = np.array(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ConfigError(name, value, f"expected {what}", shown(value)) from None
    if arr.shape != (count,) or not np.all(np.isfinite(arr)):
        raise ConfigError(name, value, f"expected {what}", shown(value))
    if np.any(np.abs(arr) > MAX_MAGNITUDE):
        raise ConfigError(name, value, f"expected {expected(what, arr.tolist())}", shown(value))
    return tuple(float(v) for v in arr)


def _same(value: Any) -> Any:
    return value


class Setting(NamedTuple):
    """What a :func:`setting` field says of itself (its ``metadata["setting"]``)."""

    kind: str
    meaning: str
    key: str | None
    to_scenario: Callable[[Any], Any]
    from_scenario: Callable[[Any], Any]


class ScenarioKey(NamedTuple):
    """One scenario key that a configuration field backs."""

    field: str
    kind: str
    default: Any  # in the scenario's unit
    meaning: str
    from_scenario: Callable[[Any], Any]


def setting(
    default: Any, kind: str, meaning: str, *, key: str | None = None,
    to_scenario: Callable[[Any], Any] = _same, from_scenario: Callable[[Any], Any] = _same,
) -> Any:  # fmt: skip
    """A dataclass field with ``default`` that is the scenario key ``key`` (default: the
    field's name) of ``kind`` (:data:`EXPECTED`), meaning ``meaning`` (with its unit);
    ``to_scenario`` / ``from_scenario`` convert between the field's unit and the key's."""
    if kind not in EXPECTED:
        raise AssertionError(f"unknown kind {kind!r}")
    spec = Setting(kind, meaning, key, to_scenario, from_scenario)
    return dataclasses.field(default=default, metadata={"setting": spec})


def _settings(cls: type) -> list[tuple[dataclasses.Field, Setting]]:
    return [(f, f.metadata["setting"]) for f in dataclasses.fields(cls) if "setting" in f.metadata]


def scenario_keys(cls: type) -> dict[str, ScenarioKey]:
    """The scenario keys of ``cls``'s :func:`setting` fields, in their order."""
    out = {}
    for f, s in _settings(cls):
        default = f.default if f.default is None else s.to_scenario(f.default)
        if isinstance(default, tuple):
            default = list(default)
        out[s.key or f.name] = ScenarioKey(f.name, s.kind, default, s.meaning, s.from_scenario)
    return out


def scenario_values(cls: type, table: dict[str, Any]) -> dict[str, Any]:
    """``cls``'s :func:`setting` fields by name, from a scenario table (its keys converted to
    the fields' units)."""
    out = {}
    for key, spec in scenario_keys(cls).items():
        value = table[key]
        out[spec.field] = value if value is None else spec.from_scenario(value)
    return out


def from_scenario(cls: type, table: dict[str, Any], **given: Any) -> Any:
    """``cls`` built by name from a scenario table; ``given`` are fields the caller works out
    itself (they replace the table's)."""
    return cls(**{**scenario_values(cls, table), **given})


def check_settings(config: Any, skip: tuple[str, ...] = ()) -> None:
    """Check every scalar :func:`setting` field of ``config`` against its kind (a
    :class:`ConfigError` naming the field); None is allowed where it is the default."""
    for f, s in _settings(type(config)):
        value = getattr(config, f.name)
        if f.name in skip or s.kind not in SCALAR or (value is None and f.default is None):
            continue
        if not SCALAR[s.kind](value):
            raise ConfigError(f.name, value, f"expected {expected(EXPECTED[s.kind], value)}")
