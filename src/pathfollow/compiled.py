"""Calling compiled (numba) functions from Python at the cost of their arguments only."""

from __future__ import annotations

from typing import Any

import numba as nb
from numba.core import types


def bind(dispatcher: Any, *args: Any, loose: tuple[int, ...] = ()) -> Any:
    """The compiled ``dispatcher`` for these arguments' types, as a function that skips numba's
    per-call type dispatch (≈ 50 ns an argument instead of ≈ 200). Arguments at ``loose``
    positions are compiled for any memory layout, so a view or a non-contiguous array the
    caller passes later is read correctly; every other argument must keep its type."""
    sig = [nb.typeof(a) for a in args]
    for i in loose:
        sig[i] = types.Array(sig[i].dtype, sig[i].ndim, "A")
    signature = tuple(sig)
    dispatcher.compile(signature)
    return dispatcher.overloads[signature].entry_point
