"""Runs of the same robot and path side by side (path following against trajectory tracking
under one disturbance): where each end-effector went, and how far from the path over time."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path as FilePath

import numpy as np

from ..sim.result import Result
from .drawing import pyplot

_COLORS = ("tab:blue", "tab:red", "tab:green", "tab:purple")


def _label(result: Result) -> str:
    kind = "trajectory tracking" if result.config.reference == "trajectory" else "path following"
    return f"{kind} ({result.name})"


def comparison_figure(results: Sequence[Result], file: str | FilePath,
                      labels: Sequence[str] | None = None) -> None:  # fmt: skip
    """Write ``file``: (a) the top view, the path and each run's end-effector; (b) each
    end-effector's signed offset from the path ξ1 [mm] (the first transversal direction) over
    the arc length η1, the path unrolled onto the axis; (c) its distance from the path ‖ξ1‖
    [mm] over time. A disturbance's interval (the first run's) is shaded."""
    plt = pyplot()
    labels = list(labels) if labels is not None else [_label(r) for r in results]
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.2), width_ratios=(1.0, 1.3, 1.3))
    top, unrolled, over_time = axes
    path = results[0].path
    lo, hi = path.lam_range
    pts = path.point(np.linspace(lo, hi, 800))
    top.plot(pts[:, 0], pts[:, 1], color="0.6", lw=3, label="path")
    disturbance = results[0].disturbance
    window = None
    if disturbance is not None:
        starts = [w for w in (disturbance.hold_base, disturbance.push_interval) if w]
        window = (min(w[0] for w in starts), max(w[1] for w in starts))
    for result, label, color in zip(results, labels, _COLORS, strict=False):
        t, y = result.t, result.true_output()
        cross = result.true_cross_track()
        top.plot(y[:, 0], y[:, 1], color=color, lw=1, label=label)
        xi = result.block("xi1")[:, 0] if result.truth_is_logged else None
        if xi is None:  # the signed offset of the true end-effector
            xi = np.array([path.chart(y[k], np.zeros(path.dim), guess=float(result["lam"][k]))
                           .xi1[0] for k in range(len(t))])  # fmt: skip
        eta = result["eta1"]
        after = t >= (window[0] - 2.0 if window else result.steady_start())
        unrolled.plot(eta[after], 1e3 * xi[after], color=color, lw=1.2, label=label)
        over_time.plot(t, 1e3 * np.maximum(cross, 1e-6), color=color, lw=1.2, label=label)
        if window is not None:
            k = int(np.searchsorted(t, window[0]))
            if k < len(t):
                top.plot(y[k, 0], y[k, 1], "o", color=color, ms=6)
                unrolled.axvline(eta[k], color=color, lw=0.8, ls=":")
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title("top view (dots: where the disturbance began)", fontsize=9)
    top.legend(fontsize=7, loc="best")
    unrolled.axhline(0.0, color="0.6", lw=3)
    unrolled.set_xlabel("η1, arc length along the path [m]")
    unrolled.set_ylabel("ξ1, offset from the path [mm]")
    unrolled.set_title("the end-effectors over the path (the path is the axis)", fontsize=9)
    unrolled.legend(fontsize=7, loc="best")
    over_time.set_yscale("log")
    over_time.set_xlabel("t [s]")
    over_time.set_ylabel("‖ξ1‖, distance from the path [mm]")
    over_time.set_title("deviation over time", fontsize=9)
    if window is not None:
        what = "base held" if disturbance and disturbance.hold_base else "disturbance"
        over_time.axvspan(*window, color="0.85", label=what)
        start = window[0] - 5.0
        over_time.set_xlim(max(start, 0.0), results[0].t[-1])
        over_time.set_ylim(bottom=1e-3)
    over_time.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)
