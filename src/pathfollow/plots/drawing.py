"""What every figure draws with: matplotlib off screen, the arm and the base footprint of a
logged instant in the world."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..robot.model import world_from_base
from ..sim.result import Result


def pyplot() -> Any:
    """matplotlib.pyplot with the Agg backend (files, no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def base_pose(result: Result, k: int) -> np.ndarray:
    """(x [m], y [m], θ [rad]) of the base at logged row k."""
    return np.array([result["base_x"][k], result["base_y"][k], result["base_theta"][k]])


def arm_in_world(result: Result, k: int) -> np.ndarray:
    """The arm's joints and tool at logged row k, in the world (K, 3) [m], from the mount up."""
    robot = result.robot
    links = robot.mount.to_base(robot.arm.link_positions(result.block("q")[k]))
    links = np.vstack((np.array([robot.mount.x, robot.mount.y, 0.0]), links))
    return world_from_base(base_pose(result, k), links)


def footprint(result: Result, k: int) -> np.ndarray:
    """The base's outline at logged row k, in the world (5, 2) [m], closed."""
    length, width = result.robot.base.footprint
    corners = np.array([[length / 2, width / 2, 0.0], [length / 2, -width / 2, 0.0],
                        [-length / 2, -width / 2, 0.0], [-length / 2, width / 2, 0.0],
                        [length / 2, width / 2, 0.0]])  # fmt: skip
    return world_from_base(base_pose(result, k), corners)[:, :2]


def obstacle_outline(obstacle, t: float = 0.0, points: int = 48) -> np.ndarray:
    """An obstacle's footprint in the plane at time t [s] (K, 2) [m], closed: a cylinder's or
    a sphere's circle, a box's turned rectangle."""
    cx = obstacle.center[0] + obstacle.velocity[0] * t
    cy = obstacle.center[1] + obstacle.velocity[1] * t
    if obstacle.shape == "box":
        hx, hy = 0.5 * obstacle.size[0], 0.5 * obstacle.size[1]
        local = np.array([[hx, hy], [hx, -hy], [-hx, -hy], [-hx, hy], [hx, hy]])
        c, s = np.cos(obstacle.yaw), np.sin(obstacle.yaw)
        return local @ np.array([[c, s], [-s, c]]) + (cx, cy)
    a = np.linspace(0.0, 2.0 * np.pi, points)
    return np.column_stack((cx + obstacle.radius * np.cos(a), cy + obstacle.radius * np.sin(a)))


def draw_obstacles(ax: Any, result: Result, t: float = 0.0, label: bool = True) -> list:
    """The obstacles' footprints in a top view at time t [s] (a moving one's track dashed);
    returns the patches drawn (for an animation to move)."""
    patches = []
    for i, obstacle in enumerate(result.obstacles):
        outline = obstacle_outline(obstacle, t)
        (patch,) = ax.fill(outline[:, 0], outline[:, 1], color="0.35", alpha=0.55, zorder=5,
                           label="obstacle" if label and i == 0 else None)  # fmt: skip
        patches.append(patch)
        if any(obstacle.velocity) and len(result.t):
            ends = np.array([obstacle.center[:2], obstacle.center[:2]])
            ends[1] += np.array(obstacle.velocity) * result.t[-1]
            ax.plot(ends[:, 0], ends[:, 1], color="0.35", lw=0.8, ls=":", zorder=5)
    return patches


def draw_obstacles_3d(ax: Any, result: Result) -> None:
    """The obstacles as wireframes in a 3-D view (where they are at t = 0)."""
    for i, obstacle in enumerate(result.obstacles):
        outline = obstacle_outline(obstacle)
        z0, z1 = _vertical_extent(obstacle)
        kw = {"color": "0.35", "lw": 0.8}
        for z in (z0, z1):
            ax.plot(outline[:, 0], outline[:, 1], np.full(len(outline), z), **kw,
                    label="obstacle" if i == 0 and z == z0 else None)  # fmt: skip
        step = max(1, len(outline) // 8)
        for x, y in outline[::step]:
            ax.plot([x, x], [y, y], [z0, z1], **kw)


def _vertical_extent(obstacle) -> tuple[float, float]:
    z = obstacle.center[2]
    half = obstacle.half_extents[2]
    return z - half, z + half
