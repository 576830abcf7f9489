"""MuJoCo's ``mj_step`` called from compiled code, so that a control period's MuJoCo steps and
the base's own loop between them run in one call (:func:`pathfollow.sim.mujoco_bases.
run_period`) instead of a Python loop that paid 10-20 µs a period for its glue.

MuJoCo's Python bindings wrap its C library, ``libmujoco``, shipped in the ``mujoco`` package;
its functions have a plain C interface (``void mj_step(const mjModel* m, mjData* d)``) and the
bindings give every MjModel and MjData's address (``_address``). :func:`call_mj_step` calls
``mj_step`` through its address, handed to it as an argument like the model's and the data's:
nothing of this process is compiled into the code, so numba's cache of it serves any other.

Where the library is not found (a platform whose file is named otherwise),
:func:`step_addresses` gives None and the plant steps MuJoCo from Python, through the same
compiled loop of the base.
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import numba as nb
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic


@functools.cache
def mj_step_address() -> int | None:
    """The address of ``mj_step`` in the libmujoco the bindings loaded, or None."""
    import mujoco

    folder = Path(mujoco.__file__).resolve().parent
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        for path in sorted(folder.glob(pattern)):
            try:  # the bindings loaded this file already: dlopen hands back the same library
                library = ctypes.CDLL(str(path))
                return ctypes.cast(library.mj_step, ctypes.c_void_p).value
            except (OSError, AttributeError):
                continue
    return None


def step_addresses(model, data) -> np.ndarray | None:
    """(mj_step's address, the model's, the data's) as int64, what :func:`call_mj_step`
    takes; None where ``mj_step`` is not found."""
    step = mj_step_address()
    if step is None:
        return None
    return np.array([step, model._address, data._address], dtype=np.int64)


@intrinsic
def _call_void_2(typingctx, function, first, second):
    """``function(first, second)`` for a C function ``void f(void*, void*)`` at the address
    ``function``, the pointers as integers."""
    signature = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, sig, args):
        pointer = ir.IntType(8).as_pointer()
        kind = ir.FunctionType(ir.VoidType(), [pointer, pointer])
        target = builder.inttoptr(args[0], kind.as_pointer())
        builder.call(target, [builder.inttoptr(args[1], pointer),
                              builder.inttoptr(args[2], pointer)])  # fmt: skip
        return context.get_dummy_value()

    return signature, codegen


@nb.njit(cache=True)
def call_mj_step(addresses):
    """One ``mj_step(model, data)``, ``addresses`` as :func:`step_addresses` gives them."""
    _call_void_2(addresses[0], addresses[1], addresses[2])
