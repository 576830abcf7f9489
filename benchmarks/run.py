"""Run every benchmark and print medians: ``make bench`` (or ``python benchmarks/run.py``)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import bench_bag
import bench_cold
import bench_controller
import bench_estimation
import bench_path
import bench_robots
import bench_sweep
from common import FAILURES, machine, machine_speed

SUITES = [bench_path, bench_controller, bench_estimation, bench_robots, bench_bag, bench_sweep,
          bench_cold]  # fmt: skip


def main() -> int:
    print(f"machine: {machine()}")
    print(
        f"machine speed: a plain Python loop of 1e7 additions in {machine_speed():.3f} s "
        "(the best of 3; no limit: for reading figures across machines)"
    )
    print("medians; limits from the issues, 'ok' when met\n")
    for suite in SUITES:
        suite.run()
    if FAILURES:
        print(f"\n{len(FAILURES)} figure(s) past their limit:")
        for line in FAILURES:
            print(f"  {line.strip()}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
