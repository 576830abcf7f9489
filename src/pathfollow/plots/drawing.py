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
