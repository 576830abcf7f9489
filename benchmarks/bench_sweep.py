"""Sweep throughput on Ray: runs per minute of 30-s example1 runs with 1 and 2 workers in
steady state (each worker from the end of its first run, which imports pathfollow and loads
its compiled code, to the end of its last; Ray's start and that first run are reported
apart), the sweep's overhead per run (each worker's idle time between the end of one run and
the start of its next, over the runs' own time), and the ratio that two plain processes
reach on this machine without Ray, for comparison."""

from __future__ import annotations

import shutil
import tempfile
from collections import defaultdict
from itertools import pairwise
from pathlib import Path as FilePath

from common import report
from pathfollow.campaign.plan import grid_plan
from pathfollow.campaign.runner import run_sweep

RUNS = 24


def _sweep(workers: int) -> tuple[float, float, float, float]:
    """(runs per minute in steady state, overhead per run [fraction], Ray's start [s], the
    workers' first run beyond the others [s])."""
    import ray

    specs = grid_plan([("controller.speed", [0.08 + 0.002 * k for k in range(RUNS)])], [], 1, 0)
    folder = FilePath(tempfile.mkdtemp())
    try:
        outcome = run_sweep("example1", ["duration=30.0"], specs, folder, workers)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
        if ray.is_initialized():
            ray.shutdown()
    by_worker = defaultdict(list)
    for row in outcome.rows:
        by_worker[row["worker"]].append((float(row["started"]), float(row["ended"]),
                                         float(row["wall_s"])))  # fmt: skip
    idle, own, rate, first = 0.0, 0.0, 0.0, []
    for runs in by_worker.values():
        runs.sort()
        idle += sum(b[0] - a[1] for a, b in pairwise(runs))
        own += sum(r[2] for r in runs)
        if len(runs) > 1:
            rate += (len(runs) - 1) / (runs[-1][1] - runs[0][1])
            first.append(runs[0][2] - sum(r[2] for r in runs[1:]) / (len(runs) - 1))
    return 60.0 * rate, idle / own, outcome.ray_start_s, max(first)


_PLAIN = """
import sys, time
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario
run_scenario(load_scenario("example1", ["duration=2.0"]))
start = time.perf_counter()
for _ in range(4):
    run_scenario(load_scenario("example1", ["duration=30.0"]))
print(time.perf_counter() - start)
"""


def _machine_ceiling() -> float:
    """How much faster two independent processes (no Ray) get through the same runs than
    one: what any scheduler can reach on this machine."""
    import subprocess
    import sys

    def launch():
        return subprocess.Popen([sys.executable, "-c", _PLAIN], stdout=subprocess.PIPE,
                                text=True)  # fmt: skip

    alone = float(launch().communicate()[0])
    pair = [launch(), launch()]
    together = max(float(p.communicate()[0]) for p in pair)
    return 2.0 * alone / together


def run() -> None:
    _sweep(2)  # warm: Ray's files
    one, overhead_one, _, _ = _sweep(1)
    two, overhead_two, start, first = _sweep(2)
    report("sweep of 30-s example1 runs, 1 worker: runs per minute", one, "/min")
    report("  2 workers: runs per minute", two, "/min")
    report("  ratio 2 / 1 workers", two / one, "x", 1.7, at_least=True)
    report("  overhead per run, 1 worker (idle between runs)", 100 * overhead_one, "%", 10.0)
    report("  overhead per run, 2 workers (idle between runs)", 100 * overhead_two, "%", 10.0)
    report("  Ray's start, once a sweep (not in the figures above)", start, "s")
    report("  a worker's first run beyond the others, once a worker", first, "s")
    report("  two plain processes, no Ray: ratio to one (for comparison)",
           _machine_ceiling(), "x")  # fmt: skip
