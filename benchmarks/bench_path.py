"""Path benchmarks: a warm chart call, its independence of path size, building a big path."""

from __future__ import annotations

import time

import numpy as np

from common import median_seconds, report
from pathfollow import Path


def _loop(n: int) -> np.ndarray:
    """A closed 3-D loop through n waypoints, about 0.5 m apart."""
    t = np.linspace(0.0, 2.0 * np.pi, n)
    radius = max(0.5 * n / (2.0 * np.pi), 2.0)
    pts = np.c_[radius * np.cos(t), 0.8 * radius * np.sin(t), 0.3 * np.sin(3.0 * t)]
    pts[-1] = pts[0]
    return pts


def _warm_chart_us(path: Path) -> float:
    lam0 = 0.3 * path.length
    y = path.point(lam0) + 0.02 * path.frame(lam0)[1]
    ydot = 0.1 * path.frame(lam0)[0]
    state = {"lam": path.project(y, guess=lam0)}

    def call():
        state["lam"] = path.chart(y, ydot, guess=state["lam"]).lam

    return median_seconds(call) * 1e6


def run() -> None:
    small = Path.from_waypoints(_loop(10), closed=True)
    start = time.perf_counter()
    big = Path.from_waypoints(_loop(100_000), closed=True)
    build = time.perf_counter() - start
    # in turns, best of three rounds each: a burst of load on this shared machine should not
    # land on one of the two only
    t_small = t_big = float("inf")
    for _ in range(3):
        t_small = min(t_small, _warm_chart_us(small))
        t_big = min(t_big, _warm_chart_us(big))
    report("path.chart, warm, p = 3, 10 waypoints", t_small, "µs", 10.0)
    report("Path.from_waypoints, 100,000 waypoints", build, "s", 5.0)
    report("path.chart, warm, p = 3, 100,000 waypoints", t_big, "µs")
    report("  ratio 100,000 / 10 waypoints", t_big / t_small, "x", 1.5)
