"""What the paper's figures show, measured on a run: which side of the path the base keeps,
when it drives backwards, how its speed follows the path's curvature, how it turns.

Used by ``tests/test_paper_claims.py`` and ``scripts/paper_claims.py`` (the numbers of
docs/paper-reproduction.md); every function reads a :class:`~pathfollow.sim.Result`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .sim.result import Result

#: forward speeds below this count as driving backwards [m/s]
REVERSING_SPEED = 1e-3


def base_side(result: Result) -> np.ndarray:
    """Signed horizontal distance of the base origin from the path [m], at every row:
    positive to the left of the path's direction of travel, negative to its right. Measured
    from the path point closest to the end-effector (λ*), across the path's tangent."""
    path = result.path
    lam = result["lam"]
    point, tangent = path.point(lam)[:, :2], path.point(lam, 1)[:, :2]
    tangent = tangent / np.linalg.norm(tangent, axis=1)[:, None]
    offset = np.c_[result["base_x"], result["base_y"]] - point
    return tangent[:, 0] * offset[:, 1] - tangent[:, 1] * offset[:, 0]


def path_curvature(result: Result) -> np.ndarray:
    """Curvature of the path's horizontal projection at λ* [1/m], at every row."""
    path = result.path
    d1, d2 = path.point(result["lam"], 1)[:, :2], path.point(result["lam"], 2)[:, :2]
    return np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.linalg.norm(d1, axis=1) ** 3


def base_speed(result: Result) -> np.ndarray:
    """The base origin's horizontal speed [m/s], from its logged positions."""
    t = result.t
    return np.hypot(np.gradient(result["base_x"], t), np.gradient(result["base_y"], t))


def forward_speed(result: Result) -> np.ndarray:
    """The base's forward speed in its own frame [m/s] (diff-drive and car-like: γ_b1)."""
    t = result.t
    vx, vy = np.gradient(result["base_x"], t), np.gradient(result["base_y"], t)
    theta = result["base_theta"]
    return np.cos(theta) * vx + np.sin(theta) * vy


class Reversal(NamedTuple):
    """One stretch of driving backwards."""

    start_s: float
    end_s: float
    start_xy: tuple[float, float]
    end_xy: tuple[float, float]
    lap: int  # 1 for the first lap of η1


def reversals(result: Result, after_s: float = 0.0, min_s: float = 0.5) -> list[Reversal]:
    """The stretches after ``after_s`` in which the base drives backwards for at least
    ``min_s`` seconds."""
    t, v = result.t, forward_speed(result)
    back = (v < -REVERSING_SPEED) & (t >= after_s)
    edges = np.flatnonzero(np.diff(np.r_[0, back.astype(int), 0]))
    length = result.path.length
    out = []
    for i, j in zip(edges[::2], edges[1::2] - 1, strict=True):
        if t[j] - t[i] >= min_s:
            lap = int((result["eta1"][i] - result["eta1"][0]) // length) + 1
            out.append(Reversal(float(t[i]), float(t[j]),
                                (float(result["base_x"][i]), float(result["base_y"][i])),
                                (float(result["base_x"][j]), float(result["base_y"][j])),
                                lap))  # fmt: skip
    return out


def speed_at_curvature(result: Result, settled: np.ndarray) -> tuple[float, float, float]:
    """(mean base speed where the path is most curved (top quarter of κ), where it is least
    (bottom quarter), their correlation), over the rows ``settled``."""
    kappa, speed = path_curvature(result)[settled], base_speed(result)[settled]
    high, low = kappa >= np.quantile(kappa, 0.75), kappa <= np.quantile(kappa, 0.25)
    return (
        float(speed[high].mean()),
        float(speed[low].mean()),
        float(np.corrcoef(speed, kappa)[0, 1]),
    )


def heading_turns(result: Result) -> float:
    """How far the base's heading turned over the run, net [turns]."""
    theta = np.unwrap(result["base_theta"])
    return float((theta[-1] - theta[0]) / (2.0 * np.pi))
