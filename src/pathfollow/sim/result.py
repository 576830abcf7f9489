"""A simulation's result, as data: the logged signals by name, what ran (robot, path, the
controller's configuration, gains and limits), how it ended. Its numbers are computed in
:mod:`pathfollow.sim.metrics`, its figures drawn by :mod:`pathfollow.plots`."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

import numpy as np

from ..control.step import DIAGNOSTICS
from ..layout import columns
from ..robot.model import MobileManipulator

if TYPE_CHECKING:
    from ..control.controller import ControllerConfig
    from ..control.limits import HardLimits
    from ..control.obstacles import Obstacle, ObstacleData
    from ..control.redundancy import Limits
    from ..control.step import Gains
    from ..path import Path
    from .disturbance import DisturbanceConfig


def column_names(robot: MobileManipulator) -> list[str]:
    """Columns of the log, in order: t, the step's diagnostics
    (:data:`pathfollow.control.step.DIAGNOSTICS`), the plant's state X
    (:class:`pathfollow.robot.model.StateLayout`), γ_b, u, and the true output y_true (the
    plant's own tool pose as y: MuJoCo's tool site on the MuJoCo plant)."""
    db, ni = robot.base.delta_b, robot.n_inputs
    return [
        "t", *columns(DIAGNOSTICS, robot.p), *robot.state_layout.columns(),
        *(f"gamma_{i + 1}" for i in range(db)), *(f"u_{i + 1}" for i in range(ni)),
        *(f"y_true_{i + 1}" for i in range(robot.p)),
    ]  # fmt: skip


@dataclass
class Result:
    """Signals of one run, one row per logged instant; ``result["xi1_1"]`` is a column."""

    name: str
    columns: list[str]
    data: np.ndarray
    robot: MobileManipulator
    path: Path
    config: ControllerConfig
    gains: Gains
    limits: Limits
    control_rate: float
    duration: float
    termination: str
    base_yaw_total_variation: float
    step_seconds: np.ndarray
    settle_s: float | None = None
    wall_s: float = 0.0
    continuous: bool = False
    sensing_exact: bool = True
    #: the plant: "model" (the controller's own, whose tool is where the controller computes
    #: it when sensing is exact) or another engine ("mujoco"), whose tool pose is the truth
    engine: str = "model"
    #: what went wrong after the run, in writing its outputs (a figure that could not be
    #: drawn): part of the diagnosis
    notes: list[str] = field(default_factory=list)
    #: the hard limits the controller kept (:class:`~pathfollow.control.limits.HardLimits`)
    #: and the name of each of its rows (the ``binding_limit`` column indexes them)
    hard_limits: HardLimits | None = None
    limit_names: list[str] = field(default_factory=list)
    #: the most η2ref asked [m/s]: the speed the base carries the tool at
    #: (:attr:`pathfollow.control.Controller.speed_cap`; inf for none)
    speed_cap: float = math.inf
    #: what disturbed the plant (:class:`~pathfollow.sim.disturbance.DisturbanceConfig`)
    disturbance: DisturbanceConfig | None = None
    #: the obstacles the controller kept clear of (:mod:`pathfollow.control.obstacles`)
    obstacles: list[Obstacle] = field(default_factory=list)
    obstacle_data: ObstacleData | None = None
    #: the largest excess over each kind of hard limit at any control period, logged or not
    #: (:mod:`pathfollow.sim.violations`, in its ``KINDS`` order), or None
    period_excess: np.ndarray | None = None

    @property
    def truth_is_logged(self) -> bool:
        """Whether the controller's logged view (``xi1_*``, ``eta1``, ``speed_error``) is the
        truth: exact sensing on the controller's own model. Otherwise the true figures come
        from ``y_true_*``, the plant's own tool (:mod:`pathfollow.sim.metrics`)."""
        return self.sensing_exact and self.engine == "model"

    def __getitem__(self, column: str) -> np.ndarray:
        try:
            return self.data[:, self.columns.index(column)]
        except ValueError:
            raise KeyError(f"no signal {column!r}; signals are {', '.join(self.columns)}") from None

    def block(self, prefix: str) -> np.ndarray:
        """All columns ``prefix_1 … prefix_k`` as one (T, k) array."""
        cols = [i for i, c in enumerate(self.columns) if c.rsplit("_", 1)[0] == prefix
                and c.rsplit("_", 1)[-1].isdigit()]  # fmt: skip
        return self.data[:, cols]

    @property
    def t(self) -> np.ndarray:
        return self["t"]

    def describe(self, column: str) -> tuple[str, str]:
        """(meaning, unit) of a column, from the spec it comes from: the step's
        :data:`~pathfollow.control.step.DIAGNOSTICS`, the state X, γ_b or u. Raises KeyError
        for a column the run does not have."""
        if column not in self.columns:
            raise KeyError(f"no signal {column!r}; signals are {', '.join(self.columns)}")
        name, _, index = column.rpartition("_")
        stem = name if index.isdigit() else column
        for f in DIAGNOSTICS:
            if f.name == stem:
                return f.meaning, f.unit
        n, prismatic = self.robot.n, self.robot.arm.prismatic
        joint = int(index) - 1 if index.isdigit() else 0
        arm_unit = "m" if stem in ("q", "dq") and prismatic[joint] else "rad"
        units = {
            "t": ("time", "s"),
            "q": ("joint position", arm_unit),
            "dq": ("joint rate", arm_unit + "/s"),
            "base_x": ("base position x", "m"),
            "base_y": ("base position y", "m"),
            "base_theta": ("base heading θ", "rad"),
            "psi": ("steering angle ψ", "rad"),
            "gamma": ("base velocity input γ_b (state of eq. 8)", ""),
            "u": ("input u = (u_m, u_b, γ_s) of eq. (33)", ""),
            "y_true": (
                "the true output y, from the plant's own tool pose",
                "rad" if index == "4" else "m",
            ),
        }
        meaning, unit = units[stem]
        if stem == "u" and joint < n:
            unit = self.robot.arm.actuator.unit
        return meaning, unit

    def label(self, column: str) -> str:
        """A figure label for ``column``: its name and unit, e.g. ``"xi1_1 [m]"``."""
        unit = self.describe(column)[1]
        return f"{column} [{unit}]" if unit else column

    def steady_start(self) -> float:
        """Start of the steady-state window [s]: ``settle_s`` if set, else the later of
        10 time constants of the slowest outer-loop pole and a fifth of the duration."""
        if self.settle_s is not None:
            return float(self.settle_s)
        cfg = self.config
        slowest = min(abs(v) for v in (*cfg.transversal_poles, *cfg.tangential_poles))
        return float(min(max(10.0 / slowest, 0.2 * self.duration), 0.9 * self.duration))

    def summary(self) -> dict[str, Any]:
        """The numbers of the run (:func:`pathfollow.sim.metrics.summary`; docs/scenarios.md)."""
        from . import metrics

        return metrics.summary(self)

    def diagnosis(self) -> list[str]:
        """What went wrong, with when (:func:`pathfollow.sim.metrics.diagnosis`)."""
        from . import metrics

        return metrics.diagnosis(self)

    def true_cross_track(self) -> np.ndarray:
        """The true end-effector's distance from the path [m]
        (:func:`pathfollow.sim.metrics.true_cross_track`)."""
        from . import metrics

        return metrics.true_cross_track(self)

    def true_speed_error(self) -> np.ndarray:
        """η2 − η2ref of the true end-effector [m/s]."""
        from . import metrics

        return metrics.true_speed_error(self)

    def true_output(self) -> np.ndarray:
        """y of the true end-effector, (T, p)."""
        from . import metrics

        return metrics.true_output(self)

    def estimate_error(self) -> np.ndarray:
        """‖y − ŷ‖ [m]: the true end-effector against where the controller put it."""
        from . import metrics

        return metrics.estimate_error(self)

    def iso9283_stations(self) -> Any:
        """The attained paths behind the ISO 9283 figures, or None."""
        from . import metrics

        return metrics.iso9283_stations(self)

    def to_csv(self, file: str | FilePath) -> None:
        """trajectory.csv: the columns, then one row per logged instant (10 digits)."""
        with open(file, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(self.columns)
            for row in self.data:
                writer.writerow([f"{v:.10g}" for v in row])

    def write_summary(self, file: str | FilePath) -> None:
        """summary.json: strict JSON (a number that is not finite is written as null)."""
        FilePath(file).write_text(json.dumps(_finite_or_none(self.summary()), indent=2) + "\n")


def _finite_or_none(value: Any) -> Any:
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    return value
