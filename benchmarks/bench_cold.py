"""The first run after an install: ``pathfollow simulate example1 --set duration=1``.

An install is the wheel ``make wheel`` builds (``scripts/build_wheel.py``), which carries the
kernels compiled by the set-up (numba's cache, stamped with the sources' content hash): it is
installed into an empty directory and run from there with no numba cache of the user's
(``NUMBA_CACHE_DIR`` unset), so the only compiled code it can find is what the wheel brought.
The run must compile nothing; the figure has issue 10's limit. Beside it, for comparison: the
same run with no compiled code at all (a fresh ``NUMBA_CACHE_DIR``, which numba reads before
the package's own cache), which is what the set-up pays once and what a source install pays on
its first run."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import report

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import build_wheel  # scripts/build_wheel.py: make wheel's build

COMMAND = ["simulate", "example1", "--set", "duration=1", "--quiet"]


def _quiet(*command: str, **kwargs: object) -> None:
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   **kwargs)  # type: ignore[call-overload]  # fmt: skip


def _first_run_s(env: dict[str, str], out: Path) -> float:
    start = time.perf_counter()
    _quiet(sys.executable, "-m", "pathfollow", *COMMAND, "--out", str(out), env=env,
           cwd=out.parent)  # fmt: skip
    return time.perf_counter() - start


def _kernels(site: Path) -> dict[Path, int]:
    return {p: p.stat().st_mtime_ns for p in site.rglob("__pycache__/*.nb[ic]")}


def run() -> None:
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        site = tmp / "site"
        build_wheel.install(build_wheel.build(tmp / "dist"), site)  # the tree's kernels warm
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
        env["PYTHONPATH"] = str(site)  # ahead of the editable install: the wheel's copy runs
        probe = "import pathfollow; print(pathfollow.__file__)"
        where = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                               text=True, check=True).stdout  # fmt: skip
        assert Path(where.strip()).is_relative_to(site), where  # not the editable install
        shipped = _kernels(site)
        first = _first_run_s(env, tmp / "first")
        after = _kernels(site)
        compiled = sum(1 for p, t in after.items() if shipped.get(p) != t)
        cold = _first_run_s({**env, "NUMBA_CACHE_DIR": str(tmp / "empty")}, tmp / "cold")
    report("first run after installing the wheel (example1, 1 s)", first, "s", 10.0)
    report("  kernel cache files it wrote (0: it compiled nothing)", compiled, "", 0.0)
    report("  the same with no compiled code at all (numba compiles)", cold, "s")
