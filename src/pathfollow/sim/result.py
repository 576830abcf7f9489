"""A simulation's result: named signals, the summary of the run, CSV and figures."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from ..control.step import DIAGNOSTICS
from ..layout import columns
from ..robot.model import MobileManipulator

if TYPE_CHECKING:
    from ..control.controller import Controller


class _Truth(NamedTuple):
    """The true end-effector at every logged instant, against the path and the estimate."""

    cross: np.ndarray  # ‖ξ1‖ [m]
    eta: np.ndarray  # η1 [m]
    estimate: np.ndarray  # ‖y − ŷ‖, position only [m]
    y: np.ndarray  # (T, p)


def column_names(robot: MobileManipulator) -> list[str]:
    """Columns of the log, in order: t, the step's diagnostics
    (:data:`pathfollow.control.step.DIAGNOSTICS`), the plant's state X
    (:class:`pathfollow.robot.model.StateLayout`), γ_b and u."""
    db, ni = robot.base.delta_b, robot.n_inputs
    return [
        "t", *columns(DIAGNOSTICS, robot.p), *robot.state_layout.columns(),
        *(f"gamma_{i + 1}" for i in range(db)), *(f"u_{i + 1}" for i in range(ni)),
    ]  # fmt: skip


@dataclass
class Result:
    """Signals of one run, one row per logged instant; ``result["xi1_1"]`` is a column."""

    name: str
    columns: list[str]
    data: np.ndarray
    controller: Controller
    control_rate: float
    duration: float
    termination: str
    base_yaw_total_variation: float
    step_seconds: np.ndarray
    settle_s: float | None = None
    wall_s: float = 0.0
    continuous: bool = False
    sensing_exact: bool = True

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
    def robot(self) -> MobileManipulator:
        return self.controller.robot

    @property
    def t(self) -> np.ndarray:
        return self["t"]

    def steady_start(self) -> float:
        """Start of the steady-state window [s]: ``settle_s`` if set, else the later of
        10 time constants of the slowest outer-loop pole and a fifth of the duration."""
        if self.settle_s is not None:
            return float(self.settle_s)
        cfg = self.controller.config
        slowest = min(abs(v) for v in (*cfg.transversal_poles, *cfg.tangential_poles))
        return float(min(max(10.0 / slowest, 0.2 * self.duration), 0.9 * self.duration))

    def summary(self) -> dict[str, Any]:
        """The numbers of the run (see docs/scenarios.md for each field)."""
        ctrl = self.controller
        path, arm = ctrl.path, self.robot.arm
        t = self.t
        settle = self.steady_start()
        ss = t >= settle
        cross = self.true_cross_track()
        speed_err = self["speed_error"]
        true_speed = self.true_speed_error()
        q = self.block("q")
        violation = np.maximum(q - arm.upper, arm.lower - q).max() if len(q) else 0.0
        logged = len(t) > 0
        eta = self["eta1"]
        eta_end = float(eta[-1]) if logged else None
        eta_start = float(eta[0]) if logged else None
        ref = ctrl.config.speed
        return {
            "scenario": self.name,
            "termination": self.termination,
            "duration_s": self.duration,
            "simulated_s": float(t[-1]) if len(t) else 0.0,
            "control_rate_hz": self.control_rate,
            "continuous_control": self.continuous,
            "settle_s": settle,
            "cross_track_max_ss": float(cross[ss].max()) if ss.any() else None,
            "cross_track_rms_ss": float(np.sqrt(np.mean(cross[ss] ** 2))) if ss.any() else None,
            "cross_track_max_ss_measured": float(
                np.linalg.norm(self.block("xi1"), axis=1)[ss].max()
            )
            if ss.any()
            else None,
            "estimate_error_max_ss": float(self.estimate_error()[ss].max()) if ss.any() else None,
            "speed_ref": ref
            if isinstance(ref, int | float)
            else [[float(v) for v in r] for r in ref],
            "speed_error_rms_ss": float(np.sqrt(np.mean(true_speed[ss] ** 2)))
            if ss.any()
            else None,
            "speed_error_rms_ss_measured": float(np.sqrt(np.mean(speed_err[ss] ** 2)))
            if ss.any()
            else None,
            "base_yaw_total_variation": float(self.base_yaw_total_variation),
            "joint_limit_violation_max": float(max(violation, 0.0)),
            "sigma_min_beta_min": float(self["sigma_min_beta"].min()) if logged else None,
            "left_tube": bool(np.any(self["in_tube"] < 0.5)) or "left the tube" in self.termination,
            # laps travelled, whatever the start: η1 is continuous across the seam
            "laps": float((eta_end - eta_start) / path.length)
            if path.closed and eta_end is not None and eta_start is not None
            else 0.0,
            "eta1_initial": eta_start,
            "eta1_final": eta_end,
            "path_length": path.length,
            "wall_s": float(self.wall_s),
            "controller_step_us_median": float(np.median(self.step_seconds) * 1e6)
            if len(self.step_seconds)
            else None,
            "input_saturation_fraction": self._saturation()[0],
            "iso9283": self.iso9283(),
            "diagnosis": self.diagnosis(),
        }

    def true_cross_track(self) -> np.ndarray:
        """‖ξ1‖ of the true end-effector [m], from the plant's logged state. The logged
        ``xi1_*`` are what the controller computed from its measurements; without [sensing]
        the two agree."""
        if self.sensing_exact:
            return np.linalg.norm(self.block("xi1"), axis=1)
        return self._truth().cross

    def true_speed_error(self) -> np.ndarray:
        """η2 − η2ref of the true end-effector [m/s]: with [sensing], η2 is the central
        difference of the true η1 at the log rate; without, the logged value."""
        if self.sensing_exact:
            return self["speed_error"]
        eta = self._truth().eta
        return np.gradient(eta, self.t) - self["eta2_ref"]

    def iso9283(self) -> dict[str, float | int] | None:
        """ISO 9283 path characteristics of the true end-effector after settling, over the
        whole laps that follow (:mod:`pathfollow.sim.iso9283`); None when they do not apply."""
        from .iso9283 import iso9283

        st, speed = self.iso9283_stations(), self.controller.config.speed
        return iso9283(st, speed) if st is not None and isinstance(speed, int | float) else None

    def iso9283_stations(self) -> Any:
        """The attained paths at every station behind :meth:`iso9283`, or None."""
        from .iso9283 import stations

        args = self._iso9283_args()
        return None if args is None else stations(*args)

    def _iso9283_args(self) -> tuple | None:
        cfg = self.controller.config
        if not len(self.t) or not isinstance(cfg.speed, int | float) or cfg.target_eta is not None:
            return None  # no rows, a speed profile or position mode: no constant command
        eta = self["eta1"] if self.sensing_exact else self._truth().eta
        speed = self.true_speed_error() + self["eta2_ref"]
        return (self.t, eta, self.true_output(), speed, float(cfg.speed), self.controller.path,
                self.steady_start())  # fmt: skip

    def true_output(self) -> np.ndarray:
        """y of the true end-effector, (T, p), from the plant's logged state; the logged
        ``y_*`` are where the controller put it from its measurements."""
        if self.sensing_exact:
            return self.block("y")
        return self._truth().y

    def estimate_error(self) -> np.ndarray:
        """‖y − ŷ‖ [m]: how far the true end-effector is from where the controller, from its
        measurements, put it (odometry drift, encoder resolution, latency). The true
        cross-track error is at most the measured one plus this."""
        if self.sensing_exact:
            return np.zeros(len(self.t))
        return self._truth().estimate

    def _truth(self) -> _Truth:
        """The true end-effector from the plant's logged state (computed once)."""
        cached = self.__dict__.get("_truth_values")
        if cached is not None and len(cached.cross) == len(self.t):
            return cached
        from ..robot.model import RobotState

        robot, path = self.robot, self.controller.path
        q, dq = self.block("q"), self.block("dq")
        base = np.c_[self["base_x"], self["base_y"], self["base_theta"]]
        psi = self.block("psi") if robot.base.delta_s else np.zeros((len(q), 0))
        zero = np.zeros(robot.p)
        cross, eta = np.empty(len(q)), np.empty(len(q))
        y_true = np.empty((len(q), robot.p))
        for k in range(len(q)):
            y_true[k] = robot.output(RobotState(q[k], dq[k], base[k], psi[k]))
            chart = path.chart(y_true[k], zero, guess=float(self["lam"][k]))
            cross[k], eta[k] = np.linalg.norm(chart.xi1), chart.eta1
        estimate = np.linalg.norm((y_true - self.block("y"))[:, :3], axis=1)
        truth = _Truth(cross, eta, estimate, y_true)
        self.__dict__["_truth_values"] = truth
        return truth

    def _saturation(self) -> tuple[float, float | None]:
        """Fraction of logged instants where an arm input exceeds its limit, and the first."""
        n = self.robot.n
        if not len(self.t):
            return 0.0, None
        u_m = self.block("u")[:, :n]
        over = np.any(np.abs(u_m) > self.robot.arm.actuator.limit * (1 + 1e-9), axis=1)
        first = float(self.t[np.argmax(over)]) if over.any() else None
        return float(np.mean(over)), first

    def diagnosis(self) -> list[str]:
        """What went wrong, with when: leaving the tube, a non-finite state, rank loss of β,
        arm inputs beyond their limits, a cross-track error that never settled."""
        out = []
        if self.termination != "completed":
            out.append(f"stopped early: {self.termination}")
        if not len(self.t):
            return out
        sigma = self["sigma_min_beta"]
        low = sigma < self.controller.config.damping_threshold
        if low.any():
            out.append(f"rank loss of β (σ_min < damping threshold) from t = "
                       f"{self.t[np.argmax(low)]:.3f} s")  # fmt: skip
        fraction, first = self._saturation()
        if first is not None:
            out.append(f"arm inputs beyond their limits in {100 * fraction:.0f} % of the logged "
                       f"instants, first at t = {first:.3f} s (the nominal plant does not clip "
                       "them; MuJoCo's actuators do)")  # fmt: skip
        cross = self.true_cross_track()
        ss = self.t >= self.steady_start()
        if ss.any() and cross[ss].max() > 0.015:
            line = (f"the cross-track error stays large: {1e3 * cross[ss].max():.1f} mm at "
                    f"most after {self.steady_start():g} s")  # fmt: skip
            measured = np.linalg.norm(self.block("xi1"), axis=1)[ss].max()
            if not self.sensing_exact and measured <= 0.015:
                off = 1e3 * self.estimate_error()[ss].max()
                line += (f"; as measured, {1e3 * measured:.1f} mm: the rest is the estimate of "
                         f"the end-effector, off by up to {off:.1f} mm (odometry drift, "
                         "encoders, latency)")  # fmt: skip
            out.append(line)
        speed = self.true_speed_error()
        if ss.any() and np.sqrt(np.mean(speed[ss] ** 2)) > 0.01:
            out.append(f"the speed error stays large: {1e3 * np.sqrt(np.mean(speed[ss] ** 2)):.1f}"
                       f" mm/s rms after {self.steady_start():g} s")  # fmt: skip
        return out

    # figures (matplotlib): each returns the figure it drew
    def top_view(self, interval: float = 2.0) -> Any:
        """Top view with base snapshots every ``interval`` s (paper Figs. 4, 7, 10)."""
        from ..plots.run_figures import top_view

        return top_view(self, interval)

    def view_3d(self, interval: float = 4.0) -> Any:
        """3-D view with the arm drawn every ``interval`` s (paper Fig. 6)."""
        from ..plots.run_figures import view_3d

        return view_3d(self, interval)

    def joints(self) -> Any:
        """Joint positions with the preferred intervals and the limits (paper Fig. 8)."""
        from ..plots.run_figures import joints

        return joints(self)

    def virtual_outputs(self) -> Any:
        """η1, η2, ξ1, ξ2 over time (paper Fig. 9)."""
        from ..plots.run_figures import virtual_outputs

        return virtual_outputs(self)

    def to_csv(self, file: str | FilePath) -> None:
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
