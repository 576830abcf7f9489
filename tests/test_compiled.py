"""The bound entry points of the compiled kernels, and the notice of a first compilation."""

import numba as nb
import numpy as np

from pathfollow import compiled


def test_a_bound_kernel_reads_views_in_any_layout_and_tells_when_it_compiles(monkeypatch):
    @nb.njit  # no cache: it has to compile
    def total(a, b):
        return a.sum() + b[0]

    heard: list[str] = []
    monkeypatch.setattr(compiled, "NOTICES", [heard.append])
    dense = np.arange(6.0)
    call = compiled.bind(total, dense, np.ones(1), loose=(0,))
    assert heard == ["total"]  # said once, before compiling
    strided = np.arange(12.0)[::2]  # a view with a stride: read right through the loose layout
    assert call(strided, np.ones(1)) == strided.sum() + 1.0
    assert call(dense, np.full(1, 2.0)) == dense.sum() + 2.0
    compiled.bind(total, dense, np.ones(1), loose=(0,))
    assert heard == ["total"]  # compiled already: nothing more to say
