"""The wheel that carries the compiled kernels: ``make wheel`` (``python scripts/build_wheel.py
--fresh dist``), and the same build for ``benchmarks/bench_cold.py`` and
``tests/test_compiled.py``.

1. ``pathfollow compile`` into the tree's ``__pycache__`` (numba's cache, stamped with the
   sources' content hash, so it stays valid in another directory); with ``--fresh`` the tree's
   kernels are deleted first, so that no stale entry rides along.
2. A clean copy of what the wheel is built from (``pyproject.toml``, ``README.md``, ``src/``
   with its kernels, without the ``*.egg-info`` or ``build/`` of an earlier build, whose file
   lists would add files to the wheel whatever ``package-data`` says).
3. ``pip wheel`` of that copy, with the environment's setuptools (the dev extra's).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KERNELS = "__pycache__/*.nb[ic]"


def build(out: Path, fresh: bool = False) -> Path:
    """Build the wheel into ``out``; returns its path."""
    if fresh:
        for cached in (ROOT / "src").rglob(KERNELS):
            cached.unlink()
    tree = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}  # the tree's cache
    subprocess.run([sys.executable, "-m", "pathfollow", "compile", "--quiet"], env=tree,
                   check=True)  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as name:
        copy = Path(name) / "pathfollow"
        shutil.copytree(ROOT / "src", copy / "src",
                        ignore=shutil.ignore_patterns("*.egg-info", "*.pyc"))  # fmt: skip
        for file in ("pyproject.toml", "README.md"):
            shutil.copy2(ROOT / file, copy / file)
        # (PYTHONWARNINGS: setuptools takes each __pycache__ for a package left out; here it
        # is data)
        subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps",
                        "--no-build-isolation", "--wheel-dir", name, str(copy)],
                       env={**os.environ, "PYTHONWARNINGS": "ignore"}, check=True)  # fmt: skip
        (made,) = Path(name).glob("pathfollow-*.whl")
        wheel = out / made.name
        shutil.move(made, wheel)  # (replacing one of the same name)
    return wheel


def install(wheel: Path, site: Path) -> None:
    """Install ``wheel`` alone into the directory ``site`` (for PYTHONPATH)."""
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target",
                    str(site), str(wheel)], check=True)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="the directory to write the wheel into")
    parser.add_argument("--fresh", action="store_true", help="compile the kernels afresh")
    args = parser.parse_args(argv)
    print(build(args.out, args.fresh))
    return 0


if __name__ == "__main__":
    sys.exit(main())
