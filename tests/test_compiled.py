"""The bound entry points of the compiled kernels, and the notice of a first compilation."""

import os
import subprocess
import sys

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


PROBE = """
from pathfollow.control import Measurement
from pathfollow.control import obstacles, tracking
from pathfollow.robot import model
from pathfollow.scenarios import load_scenario
scenario = load_scenario("example1")
robot, path = scenario.build_robot(), scenario.build_path()
controller = scenario.build_controller(robot, path)
state = scenario.initial_state(robot, controller)
controller.step(Measurement(state.q, state.dq, state.base, state.psi), 1e-3)
print(len(model.output_kinematics.overloads), len(tracking.tracking_loop.overloads),
      len(obstacles.passes_an_obstacle.overloads))
"""


def test_a_path_follower_without_obstacles_compiles_neither_the_tracker_nor_their_check(
    tmp_path,
):
    """The first run's compilation (issue 10's cold start): control_law's variant for a path
    follower without obstacles leaves both branches out, so numba never types them."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}  # empty: everything compiles
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                         text=True, check=True).stdout.split()  # fmt: skip
    assert out == ["1", "0", "0"]  # the law's parts compiled; the tracker and the check not
