"""Timing helpers: medians over repeated batches, and a description of the machine."""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Callable


def median_seconds(call: Callable[[], object], batch: int = 1000, repeats: int = 21,
                   rounds: int = 3) -> float:  # fmt: skip
    """The time of one call [s]: the median over ``repeats`` batches, the best of ``rounds``
    such medians. (A shared machine has spells of seconds in which everything, plain Python
    too, runs up to twice as slowly; seen on this project's 2-core VM, where a controller's
    Python-only shape check took 0.55 µs in one spell and 1.08 µs in the next. A median
    inside one spell does not see past it; the best of a few rounds usually does.)"""
    call()  # warm (compilation, caches)
    best = float("inf")
    for _ in range(rounds):
        samples = []
        for _ in range(repeats):
            start = time.perf_counter()
            for _ in range(batch):
                call()
            samples.append((time.perf_counter() - start) / batch)
        best = min(best, statistics.median(samples))
    return best


def machine_speed() -> float:
    """A plain Python loop of 10⁷ additions inside a function [s], the best of three: the
    machine's speed at the interpreter, to read figures from different machines against (the
    same code's 4-DOF step took 7.8 µs on one of this project's VMs and 9.2 µs on another;
    this figure was not printed then)."""
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        total = 0
        for i in range(10_000_000):
            total += i
        best = min(best, time.perf_counter() - start)
    return best


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()}"


def report(
    name: str, value: float, unit: str, limit: float | None = None, at_least: bool = False
) -> str:
    """Print one median; ``limit`` is a ceiling, or a floor when ``at_least``."""
    if limit is None:
        mark = ""
    elif at_least:
        mark = "  ok" if value >= limit else f"  UNDER {limit:g}"
    else:
        mark = "  ok" if value <= limit else f"  OVER {limit:g}"
    line = f"{name:<58} {value:10.3f} {unit}{mark}"
    print(line, flush=True)
    if mark.strip() and mark.strip() != "ok":
        FAILURES.append(line)
    return line


#: every reported figure past its limit, for ``run.py``'s exit code
FAILURES: list[str] = []
