"""Flat records defined once: a field list from which every offset, slice and column derives.

The compiled step writes its results into one flat float64 array (one copy per step hands
them to Python). What sits where is written once, as a tuple of :class:`Field`; from it come

* the offsets the compiled code writes to (:func:`offsets`, a named tuple of ints that numba
  reads by name: ``out[lay.eta1]``; its class from :func:`offsets_type`),
* the slices Python reads back (:func:`slices`), the properties of
  :class:`pathfollow.control.Command`, and
* the column names of a run's log and CSV file (:func:`columns`): ``xi1_1``, ``xi1_2``, ….

Sizes are symbols resolved against the record's dimensions: ``"1"``, ``"p"`` (the output
dimension), ``"m"`` (p − 1, the transversal directions), ``"pp"`` (p × p).
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Field:
    """One named entry of a flat record: ``size`` is a symbol (``"1"``, ``"p"``, ``"m"``,
    ``"pp"``); ``unit`` and ``meaning`` document it (docs, figure labels)."""

    name: str
    size: str = "1"
    unit: str = ""
    meaning: str = ""
    flag: bool = False  # a 0/1 entry read back as a bool


def dimensions(p: int) -> dict[str, int]:
    """The size symbols for output dimension p."""
    return {"1": 1, "p": p, "m": p - 1, "pp": p * p}


def _sizes(fields: tuple[Field, ...], p: int) -> list[tuple[str, int]]:
    dims = dimensions(p)
    return [(f.name, dims[f.size]) for f in fields]


def offsets_type(name: str, fields: tuple[Field, ...], module: str) -> Any:
    """A named tuple class with one int per field (and ``size``), to be bound to ``name`` in
    ``module`` (so that numba's on-disk cache, which pickles argument types, finds it)."""
    cls = namedtuple(name, [*(f.name for f in fields), "size"])  # type: ignore[misc]
    cls.__module__ = module
    return cls


def offsets(cls: Any, fields: tuple[Field, ...], p: int) -> Any:
    """An instance of ``cls`` (from :func:`offsets_type`): each field's first index, and the
    record's length ``size``."""
    starts, at = [], 0
    for _, count in _sizes(fields, p):
        starts.append(at)
        at += count
    made: Any = cls(*starts, at)
    return made


def slices(fields: tuple[Field, ...], p: int) -> dict[str, slice]:
    """Each field's slice of the flat record."""
    out, at = {}, 0
    for name, size in _sizes(fields, p):
        out[name] = slice(at, at + size)
        at += size
    return out


def size(fields: tuple[Field, ...], p: int) -> int:
    return sum(s for _, s in _sizes(fields, p))


def columns(fields: tuple[Field, ...], p: int) -> list[str]:
    """Column names: a field of size 1 keeps its name, a vector field gets ``name_1 … name_k``."""
    out: list[str] = []
    for f, (name, count) in zip(fields, _sizes(fields, p), strict=True):
        out.extend([name] if f.size == "1" else [f"{name}_{i + 1}" for i in range(count)])
    return out
