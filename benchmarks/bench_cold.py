"""The first run after a fresh install: ``pathfollow simulate example1 --set duration=1`` with
numba's compile caches empty (a fresh NUMBA_CACHE_DIR), then the same run warm."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import report

COMMAND = ["simulate", "example1", "--set", "duration=1", "--quiet"]


def _wall_s(cache: str, out: Path) -> float:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pathfollow", *COMMAND, "--out", str(out)], env=env,
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    return time.perf_counter() - start


def run() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        cache = str(Path(tmp) / "numba-cache")
        cold = _wall_s(cache, Path(tmp) / "cold")
        warm = _wall_s(cache, Path(tmp) / "warm")
    report("first run, compile caches empty (example1, 1 s)", cold, "s", 10.0)
    report("  first run after `pathfollow compile` (make's set-up): warm", warm, "s")
