"""Sweep throughput on Ray: runs per minute of 30-s example1 runs with 1 and 2 workers, and
the sweep's overhead per run: its wall time after Ray has started, times the workers, over
the runs' own time (each worker's first run loads the compiled code), minus 1."""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path as FilePath

from common import report
from pathfollow.campaign.plan import grid_plan
from pathfollow.campaign.runner import run_sweep

RUNS = 16


def _sweep(workers: int) -> tuple[float, float]:
    """(runs per minute, Ray's start included; overhead per run [fraction], excluded)."""
    import ray

    specs = grid_plan([("controller.speed", [0.08 + 0.002 * k for k in range(RUNS)])], [], 1, 0)
    folder = FilePath(tempfile.mkdtemp())
    try:
        start = time.perf_counter()
        outcome = run_sweep("example1", ["duration=30.0"], specs, folder, workers)
        wall = time.perf_counter() - start
    finally:
        shutil.rmtree(folder, ignore_errors=True)
        if ray.is_initialized():
            ray.shutdown()
    own = sum(float(r["wall_s"]) for r in outcome.rows)
    return 60.0 * RUNS / wall, (wall - outcome.ray_start_s) * workers / own - 1.0


def run() -> None:
    _sweep(2)  # warm: Ray's files, the workers' compiled code
    one, overhead_one = _sweep(1)
    two, overhead_two = _sweep(2)
    report("sweep of 30-s example1 runs, 1 worker: runs per minute", one, "/min")
    report("  2 workers: runs per minute", two, "/min")
    report("  ratio 2 / 1 workers", two / one, "x", 1.7, at_least=True)
    report("  overhead per run, 1 worker", 100 * overhead_one, "%")
    report("  overhead per run, 2 workers", 100 * overhead_two, "%", 10.0)
