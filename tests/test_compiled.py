"""The bound entry points of the compiled kernels, and the notice of a first compilation."""

import os
import subprocess
import sys
from pathlib import Path

import numba as nb
import numpy as np
import pytest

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


def test_the_wheel_carries_the_compiled_kernels_and_its_first_run_compiles_none(tmp_path):
    """Issue 10's first run: ``make wheel`` packs numba's cache from the set-up; installed in
    another directory (other file times, same content), a first step loads every kernel it
    needs from there and writes no cache file (numba stamps its cache by the sources' hash)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    import build_wheel  # make wheel's build (the tree's kernels are warm: the set-up did it)

    site = tmp_path / "site"
    build_wheel.install(build_wheel.build(tmp_path / "dist"), site)
    shipped = {p: p.stat().st_mtime_ns for p in site.rglob("__pycache__/*.nb[ic]")}
    assert any(p.name.startswith("step.control_law") for p in shipped)
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = str(site)
    probe = PROBE + "import pathfollow; print(pathfollow.__file__)\n"
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True,
                         check=True, cwd=tmp_path).stdout.split()  # fmt: skip
    assert Path(out[-1]).is_relative_to(site)  # the wheel's copy ran, not the editable one
    after = {p: p.stat().st_mtime_ns for p in site.rglob("__pycache__/*.nb[ic]")}
    assert after == shipped  # nothing compiled, nothing written


COVERAGE = """
import gc, sys
from pathlib import Path
from numba.core.registry import CPUDispatcher
from pathfollow import cli
from pathfollow.errors import PathfollowError
from pathfollow.run import write_run
from pathfollow.scenarios import builtin_names, load_scenario

def loaded():
    return {(d.py_func.__module__, d.py_func.__qualname__, str(s)) for d in gc.get_objects()
            if isinstance(d, CPUDispatcher) and d.py_func.__module__.startswith("pathfollow")
            for s in d.signatures}

cli.main(["compile", "--quiet"])
before = loaded()
runs = [(name, []) for name in builtin_names()]
runs += [(name, ["path.frame='rotation-minimizing'"]) for name in ("panda-fixed", "ur5-car")]
for k, (name, extra) in enumerate(runs):
    try:  # a few steps, or the whole run where a disturbance comes later
        scenario = load_scenario(name, ["duration=0.05", *extra])
    except PathfollowError:
        scenario = load_scenario(name, extra)
    write_run(scenario, Path(sys.argv[1]) / f"{k}-{name}", force=True)
for entry in sorted(loaded() - before):
    print(*entry, sep=" | ")
"""


def test_pathfollow_compile_leaves_nothing_for_a_built_in_run_to_compile(tmp_path):
    """What ``pathfollow compile`` (make's set-up, ``make wheel``) loads is every kernel
    signature that a built-in scenario's run and its written outputs (metrics, figures) use,
    and two of them with the rotation-minimizing frame that no built-in has:
    so a first run after the set-up, or after installing the wheel, compiles nothing. Each
    signature it would compile is a line here."""
    out = subprocess.run([sys.executable, "-c", COVERAGE, str(tmp_path)], capture_output=True,
                         text=True, check=True).stdout  # fmt: skip
    assert out == ""


def test_every_kernel_is_stamped_with_all_the_kernel_sources():
    """numba stamps a cache with its own file's hash; a kernel inlines other modules'
    functions, so pathfollow's caches carry one stamp of every numba module instead."""
    import importlib
    import pkgutil

    import pathfollow
    from pathfollow.kernel_cache import LOCATORS

    kernels = []
    for info in pkgutil.walk_packages(pathfollow.__path__, "pathfollow."):
        if info.name.endswith("__main__"):  # it runs the command line
            continue
        try:
            module = importlib.import_module(info.name)
        except ImportError:  # an optional extra that is not installed
            continue
        for value in vars(module).values():
            cache = getattr(getattr(value, "_cache", None), "_impl", None)
            if cache is not None and getattr(value, "__module__", "") == info.name:
                kernels.append((info.name, value.__name__, type(cache._locator)))
    assert len(kernels) > 30
    in_tree = next(c for c in LOCATORS if "InTree" in c.__name__)
    assert all(locator is in_tree for *_, locator in kernels), kernels


def test_the_stamp_follows_every_kernel_module_and_not_where_it_lies(tmp_path):
    from pathfollow.kernel_cache import package_stamp

    def tree(root):
        (root / "sub").mkdir(parents=True)
        (root / "a.py").write_text("import numba\n\ndef f(x):\n    return x\n")
        (root / "sub" / "b.py").write_text("import numba as nb  # a kernel module\n")
        (root / "cli.py").write_text("print('no kernels here')\n")
        return root

    first = package_stamp(tree(tmp_path / "one"))
    assert package_stamp(tree(tmp_path / "elsewhere" / "two")) == first  # a packed copy
    (tmp_path / "one" / "cli.py").write_text("print('edited')\n")
    assert package_stamp(tmp_path / "one") == first  # no kernel there: caches stay
    (tmp_path / "one" / "sub" / "b.py").write_text("import numba as nb  # edited\n")
    assert package_stamp(tmp_path / "one") != first  # a callee edited: every kernel again


@nb.njit  # no cache: a test's kernel
def _write_through(tool, hard, state):
    tool.gravity[2] = -1.5
    hard.dq_max[0] = 0.25
    state.t[0] = 3.0
    return hard.rate + hard.psi_max


def test_the_plans_records_are_the_controllers_own_arrays():
    """The plan holds each record as a structref (control/records.py): the same arrays, so
    what the step writes is what the controller's records read, and their numbers as given."""
    from pathfollow.control import records, step
    from pathfollow.scenarios import load_scenario

    scenario = load_scenario("ur5-car")
    robot, path = scenario.build_robot(), scenario.build_path()
    controller = scenario.build_controller(robot, path)
    tool, hard, state = robot.arm.tool_frame, controller.hard_limits, controller.state.arrays
    both = _write_through(records.structref_of(tool), records.structref_of(hard),
                          step._state_ref(*state))  # fmt: skip
    assert both == hard.rate + hard.psi_max
    assert tool.gravity[2] == -1.5 and hard.dq_max[0] == 0.25 and state.t[0] == 3.0


def test_buffers_read_from_python_by_name_and_name_what_they_lack():
    from pathfollow.control.qp import qp_work

    work = qp_work(4, 1, 6)
    assert work.x.shape == (4,) and work.first.shape == (6,)
    work.last[:] = 2  # the same memory the compiled solver reads
    assert (work.last == 2).all()
    with pytest.raises(AttributeError, match="QPWork has no field 'nothing'"):
        _ = work.nothing
