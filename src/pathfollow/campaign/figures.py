"""Figures of a sweep: a heat map over two grid keys, scatter plots over random keys, and the
map of a region of attraction (which starts converged), each coloured by a chosen figure."""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import Any

import numpy as np

from ..plots.drawing import pyplot


def write_sweep_figures(
    rows: list[dict[str, Any]], grid_keys: list[str], random_keys: list[str], color: str,
    folder: FilePath,
) -> list[str]:  # fmt: skip
    """The figures that apply; returns their file names."""
    written = []
    numeric = [k for k in grid_keys if all(_number(r.get(k)) is not None for r in rows)]
    if len(numeric) >= 2:
        written.append(_heat_map(rows, numeric[0], numeric[1], color, folder))
    if random_keys:
        written.append(_scatter(rows, random_keys, color, folder))
    return written


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or value is None:
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def _values(rows: list[dict[str, Any]], key: str) -> np.ndarray:
    return np.array([np.nan if _number(r.get(key)) is None else _number(r.get(key)) for r in rows])


def _heat_map(rows, x_key: str, y_key: str, color: str, folder: FilePath) -> str:
    plt = pyplot()
    xs = sorted({float(r[x_key]) for r in rows})
    ys = sorted({float(r[y_key]) for r in rows})
    grid = np.full((len(ys), len(xs)), np.nan)
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            cell = [v for r in rows if float(r[x_key]) == x and float(r[y_key]) == y
                    and (v := _number(r.get(color))) is not None]  # fmt: skip
            if cell:
                grid[i, j] = float(np.mean(cell))
    fig, ax = plt.subplots(figsize=(6.5, 5))
    image = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto")
    ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
    ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
    for i in range(len(ys)):
        for j in range(len(xs)):
            text = "failed" if np.isnan(grid[i, j]) else f"{grid[i, j]:.3g}"
            ax.text(j, i, text, ha="center", va="center", color="w", fontsize=8)
    ax.set_xlabel(x_key)
    ax.set_ylabel(y_key)
    fig.colorbar(image, label=color)
    ax.set_title(f"sweep: {color} (mean over the samples of each cell)", fontsize=10)
    return _save(plt, fig, folder, "sweep_heatmap.png")


def _scatter(rows, random_keys: list[str], color: str, folder: FilePath) -> str:
    plt = pyplot()
    x = _values(rows, random_keys[0])
    y = _values(rows, random_keys[1]) if len(random_keys) > 1 else _values(rows, color)
    c = _values(rows, color)
    ok = np.array([bool(r.get("converged")) for r in rows])
    fig, ax = plt.subplots(figsize=(6.5, 5))
    points = ax.scatter(x[ok], y[ok], c=c[ok], cmap="viridis", s=18, label="converged")
    ax.scatter(x[~ok], y[~ok], marker="x", color="tab:red", s=22, label="did not converge")
    ax.set_xlabel(random_keys[0])
    ax.set_ylabel(random_keys[1] if len(random_keys) > 1 else color)
    if ok.any():
        fig.colorbar(points, label=color)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title(f"sweep: {len(rows)} runs, coloured by {color}", fontsize=10)
    return _save(plt, fig, folder, "sweep_scatter.png")


def attraction_map(rows: list[dict[str, Any]], path: Any, folder: FilePath) -> str:
    """The starts on the top view of the path: converged, or not and why."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 6))
    lo, hi = path.lam_range
    pts = path.point(np.linspace(lo, hi, 600))
    ax.plot(pts[:, 0], pts[:, 1], color="0.15", lw=2, label="path", zorder=3)
    starts = np.array([_xy(r["initial.ee_xy"]) for r in rows])
    ok = np.array([bool(r.get("converged")) for r in rows])
    ax.scatter(starts[ok, 0], starts[ok, 1], s=10, color="tab:green", label="converged")
    reasons = sorted({_reason(r) for r, good in zip(rows, ok, strict=True) if not good})
    markers = ["x", "^", "s", "D", "v", "P"]
    for k, reason in enumerate(reasons):
        mine = np.array([not good and _reason(r) == reason
                         for r, good in zip(rows, ok, strict=True)])  # fmt: skip
        ax.scatter(starts[mine, 0], starts[mine, 1], s=24, marker=markers[k % len(markers)],
                   label=f"not: {reason} ({mine.sum()})")  # fmt: skip
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title(f"region of attraction: {ok.sum()} of {len(rows)} starts converge", fontsize=10)
    return _save(plt, fig, folder, "attraction.png")


def _save(plt: Any, fig: Any, folder: FilePath, name: str) -> str:
    fig.tight_layout()
    fig.savefig(folder / name, dpi=110)
    plt.close(fig)
    return name


def _xy(value: Any) -> tuple[float, float]:
    if isinstance(value, str):
        value = [float(v) for v in value.strip("[]").split(",")]
    return float(value[0]), float(value[1])


def _reason(row: dict[str, Any]) -> str:
    """A short class of why a start did not converge."""
    text = str(row.get("reason", ""))
    for needle, label in (("left the tube", "left the tube"), ("not finite", "diverged"),
                          ("diverged", "diverged"),
                          ("rank loss", "rank loss of β"), ("limits", "input limits"),
                          ("cross-track", "did not settle"), ("speed error", "did not settle"),
                          ("Error", "error")):  # fmt: skip
        if needle in text:
            return label
    return text[:40] or "unknown"
