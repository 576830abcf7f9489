"""A path with its moving frame drawn along it."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..path import Path


def path_figure(path: Path, frames: int = 24, title: str | None = None):
    """Top view (p = 2) or 3-D view (p >= 3) of ``path`` with ``frames`` frames along it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lo, hi = path.lam_range
    lam = np.linspace(lo, hi, 600)
    pts = path.point(lam)
    marks = np.linspace(lo, hi, frames, endpoint=not path.closed)
    scale = 0.06 * path.length / max(frames / 8, 1)
    colors = ["tab:red", "tab:green", "tab:blue", "tab:purple"]
    three_d = path.dim >= 3
    fig = plt.figure(figsize=(7, 6))
    ax: Any = fig.add_subplot(projection="3d") if three_d else fig.add_subplot()
    dims = 3 if three_d else 2
    ax.plot(*pts[:, :dims].T, color="0.2", lw=1.5, label="path σ(λ)")
    ax.plot(*path.waypoints[:, :dims].T, "o", color="0.4", ms=4, label="waypoints")
    for m in marks:
        origin = path.point(m)[:dims]
        for j, e in enumerate(path.frame(m)[:dims]):
            seg = np.vstack((origin, origin + scale * e[:dims]))
            ax.plot(*seg.T, color=colors[j % len(colors)], lw=1.2)
    for j in range(min(dims, path.dim)):
        ax.plot([], [], color=colors[j], label=f"e_{j + 1}")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if three_d:
        ax.set_zlabel("z [m]")
        extent = np.ptp(pts[:, :3], axis=0)
        ax.set_box_aspect(np.maximum(extent, 0.1 * float(extent.max()) + 1e-9))  # (a flat path)
    else:
        ax.set_aspect("equal")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or f"{path!r}", fontsize=9)
    fig.tight_layout()
    return fig
