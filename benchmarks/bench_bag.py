"""Export of a run as a ROS 2 bag: a two-lap experiment-90 run (170 s at 100 Hz logging),
its time and the bag's size against trajectory.csv's."""

from __future__ import annotations

import shutil
import statistics
import tempfile
import time
from pathlib import Path as FilePath

from common import report
from pathfollow.bag import write_bag
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario


def run() -> None:
    result = run_scenario(load_scenario("experiment-90"))
    folder = FilePath(tempfile.mkdtemp())
    try:
        result.to_csv(folder / "trajectory.csv")
        write_bag(result, folder / "warm")  # imports and the type store, once
        times = []
        for k in range(3):
            start = time.perf_counter()
            write_bag(result, folder / f"bag{k}")
            times.append(time.perf_counter() - start)
        csv_size = (folder / "trajectory.csv").stat().st_size
        bag_size = sum(f.stat().st_size for f in (folder / "bag0").iterdir())
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    rows = len(result.t)
    report(f"bag of experiment-90 ({rows} rows, 170 s): export time", statistics.median(times),
           "s", 5.0)  # fmt: skip
    report("  bag size / trajectory.csv size", bag_size / csv_size, "x", 3.0)
