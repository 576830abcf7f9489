"""Calling compiled (numba) functions from Python at the cost of their arguments only; and
telling the user when a kernel has to be compiled (a first run on this machine).

numba keeps what it compiles in ``__pycache__`` beside the sources (``cache=True``), so only
the first run after an install compiles: ``make setup`` does that once, with
``pathfollow compile``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba as nb
from numba.core import types
from numba.experimental import structref


def bind(dispatcher: Any, *args: Any, loose: tuple[int, ...] = ()) -> Any:
    """The compiled ``dispatcher`` for these arguments' types, as a function that skips numba's
    per-call type dispatch (≈ 50 ns an argument instead of ≈ 200). Arguments at ``loose``
    positions are compiled for any memory layout, so a view or a non-contiguous array the
    caller passes later is read correctly; every other argument must keep its type."""
    sig = [nb.typeof(a) for a in args]
    for i in loose:
        sig[i] = types.Array(sig[i].dtype, sig[i].ndim, "A")
    signature = tuple(sig)
    if signature not in dispatcher.overloads and NOTICES and not _in_cache(dispatcher, signature):
        for notice in NOTICES:
            notice(dispatcher.__name__)
    dispatcher.compile(signature)
    return dispatcher.overloads[signature].entry_point


class StructType(types.StructRef):
    """A numba structref type whose fields have their values' types (literals widened): the
    base of this package's structrefs (register each subclass with
    :func:`numba.experimental.structref.register`)."""

    def preprocess_fields(self, fields: Any) -> Any:
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class Buffers(structref.StructRefProxy):
    """A numba structref whose fields Python reads too (the solver's buffers, say): the
    compiled code gets one pointer, passed at the cost of one reference count where a record
    of arrays costs one an array on each side of every call; Python reads the fields by name
    (:func:`buffers`: the values it was built from, so the same memory the compiled code
    writes). Subclasses are registered with :func:`numba.experimental.structref.define_proxy`
    as any structref proxy."""

    def __getattr__(self, name: str) -> Any:
        try:
            return self.__dict__["_fields"][name]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no field {name!r}") from None


def buffers(constructor: Any, names: list[str], *values: Any) -> Any:
    """``constructor(*values)`` (a compiled function that builds a :class:`Buffers`
    structref from its fields, in the order of ``names``), its fields readable from Python."""
    built = constructor(*values)
    built.__dict__["_fields"] = dict(zip(names, values, strict=True))
    return built


#: called with a kernel's name just before numba compiles it (not found in its cache)
NOTICES: list[Callable[[str], None]] = []


def _in_cache(dispatcher: Any, signature: tuple) -> bool:
    """Whether numba's on-disk cache has ``signature`` (numba's own lookup, which
    ``compile`` repeats; an unreadable cache counts as a miss)."""
    try:
        cache = dispatcher._cache
        return cache.load_overload(signature, dispatcher.targetctx) is not None
    except Exception:  # numba's internals moved: say nothing rather than fail
        return True
