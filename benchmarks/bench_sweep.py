"""Sweep throughput on Ray: runs per minute of 30-s example1 runs with 1 and 2 workers once
Ray has started (its start, about 2.5 s, is reported apart), and the sweep's overhead per
run: the idle time of each worker between the end of one run and the start of its next,
over the runs' own time."""

from __future__ import annotations

import shutil
import tempfile
from collections import defaultdict
from pathlib import Path as FilePath

from common import report
from pathfollow.campaign.plan import grid_plan
from pathfollow.campaign.runner import run_sweep

RUNS = 16


def _sweep(workers: int) -> tuple[float, float, float]:
    """(runs per minute after Ray's start, overhead per run [fraction], Ray's start [s])."""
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
        by_worker[row["worker"]].append((float(row["started"]), float(row["ended"])))
    idle = sum(b[0] - a[1] for runs in by_worker.values()
               for a, b in zip(sorted(runs), sorted(runs)[1:], strict=False))  # fmt: skip
    own = sum(float(r["wall_s"]) for r in outcome.rows)
    throughput = 60.0 * RUNS / (outcome.wall_s - outcome.ray_start_s)
    return throughput, idle / own, outcome.ray_start_s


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
    _sweep(2)  # warm: Ray's files, the workers' compiled code
    one, overhead_one, _ = _sweep(1)
    two, overhead_two, start = _sweep(2)
    report("sweep of 30-s example1 runs, 1 worker: runs per minute", one, "/min")
    report("  2 workers: runs per minute", two, "/min")
    report("  ratio 2 / 1 workers", two / one, "x", 1.7, at_least=True)
    report("  overhead per run, 1 worker (idle between runs)", 100 * overhead_one, "%", 10.0)
    report("  overhead per run, 2 workers (idle between runs)", 100 * overhead_two, "%", 10.0)
    report("  Ray's start (not in the figures above)", start, "s")
    report("  two plain processes, no Ray: ratio to one (the machine's ceiling)",
           _machine_ceiling(), "x")  # fmt: skip
