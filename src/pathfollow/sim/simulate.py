"""The simulation loop: controller and plant, with a zero-order hold or continuous control.

* Hold (``continuous=False``, as on a robot; :func:`_held_loop`): the controller runs every
  1/control_rate s; its u_m, γ_b and γ_s are held while the plant advances over the period.
* Continuous (``continuous=True``, for analysis; :func:`_continuous_loop`): the control law is
  evaluated at every RK4 stage and its own states (γ_b of eq. 8, the integrals) are integrated
  with the plant's. In a nominal simulation the transversal and tangential dynamics are then
  exactly linear, to integration accuracy. It needs a plant that gives Ẋ
  (:class:`~pathfollow.sim.interface.ContinuousPlant`).

Both loops log through one :class:`_Log`. A run stops early, with its reason recorded, when
the output leaves the chart's tube or a state stops being finite; everything logged until
then is kept.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..compiled import bind
from ..control.controller import (
    MIN_CONTROL_RATE,
    Controller,
    ControllerState,
    Measurement,
    MeasurementError,
)
from ..errors import STOPS, ConfigError, stopped_how
from ..robot.model import RobotState
from .disturbance import DisturbanceConfig, Disturbances
from .interface import ContinuousPlant, Plant
from .plant import NominalPlant
from .result import Result, column_names
from .sensing import SensingConfig, Sensors
from .violations import excess_work, track_excess

if TYPE_CHECKING:
    from ..estimation import EstimationConfig, Estimator


RUNAWAY_M, RUNAWAY_FACTOR = 100.0, 10.0
"""A run has diverged when its output is farther from the path than RUNAWAY_M [m] plus
RUNAWAY_FACTOR times the start's cross-track distance: no robot this models gets there by
following, and a run past it would report figures of 1e40 mm as a completed run."""


class _Log:
    """The run's rows (t, diagnostics, X, γ_b, u, the true output), every ``every``-th step
    and the last; the yaw's total variation; the step times; and why the run ended.

    The true output is the plant's own: ``true_output(diagnostics)`` is called for the rows
    logged only (it asks the plant for its tool pose)."""

    def __init__(self, controller: Controller, every: int, steps: int,
                 progress: Callable[[float], None] | None,
                 true_output: Callable[[np.ndarray], np.ndarray]):  # fmt: skip
        self.true_output = true_output
        self.rows: list[np.ndarray] = []
        self.step_seconds: list[float] = []
        self.every, self.steps, self.progress = every, steps, progress
        self.report_every = max(1, steps // 100)
        self.reason = "completed"
        self.t = 0.0  # the step being taken [s]
        self.yaw_variation = 0.0
        sl = controller.diagnostics_slices
        self.in_tube_index, self._margin = sl["in_tube"].start, sl["tube_margin"].start
        self._xi1 = sl["xi1"]
        #: the cross-track error [m] past which the run has diverged (set at the first row)
        self.runaway_m = math.inf
        #: the largest excess over each kind of hard limit at any control period
        #: (:mod:`pathfollow.sim.violations`), or None without hard limits
        hard = controller.hard_limits
        self.excess = None if hard is None else excess_work(hard, controller.gains.rho)

    def record(self, k: int, t: float, diag, X, gamma_b, u) -> bool:
        """Log step k if due; False when the output has left the tube (the run ends there,
        with that row kept), or when the plant's state is not finite (what the controller
        measured may be older, with latency: the run ends before that row)."""
        logging = k % self.every == 0 or k == self.steps
        # (a sum of floats is finite when each is, short of 1e307: 0.5 µs, np.isfinite 2.3)
        if logging and not math.isfinite(sum(X.tolist())):
            self.reason = f"state not finite at t = {t:.3f} s"
            return False
        if logging:
            cross = math.hypot(*diag[self._xi1].tolist())
            if k == 0:
                self.runaway_m = RUNAWAY_M + RUNAWAY_FACTOR * cross
            elif not cross <= self.runaway_m:  # (a NaN too) the figures after this are noise
                start = (self.runaway_m - RUNAWAY_M) / RUNAWAY_FACTOR
                self.reason = (f"diverged at t = {t:.3f} s (the output {cross:.3g} m from its "
                               f"path, farther than {RUNAWAY_M:g} m + {RUNAWAY_FACTOR:g} × its "
                               f"start's {start:.3g} m)")  # fmt: skip
                self.rows.append(np.concatenate(([t], diag, X, gamma_b, u, self.true_output(diag))))
                return False
        if logging:
            self.rows.append(np.concatenate(([t], diag, X, gamma_b, u, self.true_output(diag))))
        if diag[self.in_tube_index] < 0.5:
            self.reason = f"left the tube at t = {t:.3f} s (1 − κξ = {diag[self._margin]:.3g})"
            if not logging:
                self.rows.append(np.concatenate(([t], diag, X, gamma_b, u, self.true_output(diag))))
            return False
        return True

    def moved(self, k: int, theta_before: float, theta_after: float) -> bool:
        """After a step: the yaw's variation (MuJoCo's yaw is wrapped to (−π, π]), progress.
        False when the heading is not finite (the plant diverged)."""
        turn = theta_after - theta_before
        if -math.pi < turn < math.pi:  # the common case, no wrap
            self.yaw_variation += abs(turn)
        elif math.isfinite(turn):
            self.yaw_variation += abs((turn + math.pi) % (2.0 * math.pi) - math.pi)
        else:
            return False
        if k % self.report_every == 0 and self.progress is not None:
            self.progress(k / self.steps)
        return True


MAX_CONTROL_STEPS = 100_000_000
"""The most control steps one run may take: about 28 h of simulated time at 1 kHz, half an hour
or more of computing; a larger product of duration and control_rate is a typo, not a run."""


def check_control_rate(rate: float) -> None:
    """Refuse a control rate of :data:`MIN_CONTROL_RATE` or less (a :class:`ConfigError`)."""
    if not rate > MIN_CONTROL_RATE:
        raise ConfigError("control_rate", rate, f"expected more than {MIN_CONTROL_RATE:g} Hz "
                          "(a period under a second)", repr(rate))  # fmt: skip


def simulate(
    controller: Controller,
    initial: RobotState,
    duration: float,
    control_rate: float = 1000.0,
    log_rate: float = 100.0,
    continuous: bool = False,
    gamma_b0: np.ndarray | None = None,
    plant: Plant | None = None,
    progress: Callable[[float], None] | None = None,
    name: str = "",
    sensing: SensingConfig | None = None,
    estimation: EstimationConfig | None = None,
    disturbance: DisturbanceConfig | None = None,
) -> Result:
    """Run ``controller`` on ``plant`` (the nominal model by default) for ``duration`` s.

    ``sensing`` (hold mode only) gives the controller what sensors read (encoder counts,
    drifting odometry, a gyro, pose fixes, a latency) instead of the true state, which
    ``estimation`` (:mod:`pathfollow.estimation`) turns into its state estimate.
    ``disturbance`` (hold mode only; :mod:`pathfollow.sim.disturbance`) holds the wheels or
    pushes the end-effector for a while, unknown to the controller.

    Ctrl-C (KeyboardInterrupt) or a termination signal (:class:`~pathfollow.errors.Terminated`)
    during the run is raised again with the run so far as its ``result`` (its termination
    "interrupted at t = … s" or "terminated at t = … s").
    """
    for arg, value in (("duration", duration), ("control_rate", control_rate),
                       ("log_rate", log_rate)):  # fmt: skip
        if isinstance(value, bool) or not isinstance(value, int | float | np.number):
            raise ConfigError(arg, value, "expected a positive number", repr(value))
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(arg, value, "expected a positive number", repr(value))
    check_control_rate(control_rate)
    if log_rate > control_rate * (1 + 1e-9):
        raise ConfigError(
            "log_rate",
            log_rate,
            f"expected at most control_rate = {control_rate!r} [Hz] (one row per control step)",
            repr(log_rate),
        )
    _check_configs(progress, sensing, estimation, disturbance)
    initial = controller._checked(initial, "initial")
    controller.check_start(initial)
    robot = controller.robot
    plant = NominalPlant(robot) if plant is None else plant
    if not isinstance(plant, Plant):
        raise ConfigError("plant", plant, "expected a Plant (reset, advance, state, "
                          "tool_position, layout, failure)", type(plant).__name__)  # fmt: skip
    dt = 1.0 / control_rate
    periods = duration * control_rate  # may be inf for two huge finite numbers
    if periods > MAX_CONTROL_STEPS:
        raise ConfigError("duration", duration, f"at control_rate = {control_rate:g} Hz that is "
                          f"{periods:.3g} control steps; expected at most "
                          f"{MAX_CONTROL_STEPS:.0e} (about 28 h at 1 kHz)",
                          f"{duration:g}")  # fmt: skip
    steps = round(periods)
    if steps < 1:
        raise ConfigError("duration", duration, "expected at least one control period, "
                          f"1/control_rate = {dt:g} s", repr(duration))  # fmt: skip
    if continuous and not isinstance(plant, ContinuousPlant):
        raise ConfigError("continuous", True, "continuous control integrates the law with the "
                          "plant, which needs a plant that gives its derivative (the nominal "
                          "model)", "true")  # fmt: skip
    if continuous and controller.config.reference == "trajectory":
        raise ConfigError("continuous", True, "continuous control integrates the path "
                          "follower's states; trajectory tracking (controller.reference) runs "
                          "with a zero-order hold", "true")  # fmt: skip
    disturbances = None
    if disturbance is not None and disturbance.active:
        if continuous:
            raise ConfigError("continuous", True, "a disturbance acts on the plant between "
                              "control periods; continuous control has none", "true")  # fmt: skip
        disturbances = Disturbances(disturbance, plant, controller)
    sensors = None
    if sensing is not None and not sensing.exact:
        if continuous:
            raise ConfigError(
                "continuous",
                True,
                "continuous control evaluates the law on the "
                "exact state; it cannot be combined with sensing",
                "true",
            )
        from ..estimation import Estimator

        sensors = _Sensing(Sensors(sensing, dt), Estimator(robot, sensing, estimation, dt))
    controller.reset(gamma_b0)
    X = plant.reset(initial)

    def true_output(diag: np.ndarray) -> np.ndarray:  # the plant's own tool, as y
        return robot.output_of_tool(*plant.tool_pose())

    if continuous or (sensors is None and getattr(plant, "engine", "") == "model"):
        # the controller's own model on the exact state (continuous control integrates that
        # itself): its y is the plant's tool (a test holds the two to 1e-12), so the log
        # takes it from the step's diagnostics
        y = controller.diagnostics_slices["y"]

        def true_output(diag: np.ndarray) -> np.ndarray:
            return diag[y]

    log = _Log(controller, max(1, round(control_rate / log_rate)), steps, progress, true_output)
    stopped: BaseException | None = None
    try:
        if continuous:
            assert isinstance(plant, ContinuousPlant)
            _continuous_loop(controller, plant, X, dt, log)
        else:
            _held_loop(controller, plant, X, dt, log, sensors, disturbances)
    except Exception as exc:  # a run that started keeps what it logged, and says why it stopped
        first = (str(exc).strip().splitlines() or [""])[0]  # (numba's errors run to 90 lines)
        first = first if len(first) <= 300 else first[:300] + " …"
        log.reason = f"stopped by an error at t = {log.t:.3f} s ({type(exc).__name__}: {first})"
    except STOPS as exc:  # Ctrl-C, a termination signal: the run so far goes with it
        stopped = exc
        word = stopped_how(exc)
        log.reason = f"{word} at t = {log.t:.3f} s"
    columns = column_names(robot)
    data = np.array(log.rows) if log.rows else np.empty((0, len(columns)))
    result = Result(
        name=name,
        columns=columns,
        data=data,
        robot=robot,
        path=controller.path,
        config=controller.config,
        gains=controller.gains,
        limits=controller.limits,
        hard_limits=controller.hard_limits,
        limit_names=controller.limit_names,
        control_rate=control_rate,
        duration=duration,
        termination=log.reason,
        notes=[*controller.notes, *getattr(plant, "notes", ())],  # (a plant may have none)
        speed_cap=controller.speed_cap,
        base_yaw_total_variation=log.yaw_variation,
        step_seconds=np.array(log.step_seconds),
        continuous=continuous,
        sensing_exact=sensors is None,
        engine=getattr(plant, "engine", type(plant).__name__),
        disturbance=disturbance if disturbances is not None else None,
        obstacles=controller.obstacles,
        obstacle_data=controller.obstacle_data,
        period_excess=None if log.excess is None else log.excess.largest.copy(),
    )
    if stopped is not None:
        stopped.result = result  # type: ignore[attr-defined]
        raise stopped
    return result


def _check_configs(progress, sensing, estimation, disturbance) -> None:
    """Refuse an argument of :func:`simulate` of the wrong kind (a ConfigError naming it),
    before the run starts rather than with Python's error in its first period."""
    from ..estimation import EstimationConfig

    if progress is not None and not callable(progress):
        raise ConfigError("progress", progress, "expected a function of the share of the run "
                          "done (0 to 1), or None", type(progress).__name__)  # fmt: skip
    for name, value, kind in (("sensing", sensing, SensingConfig),
                              ("estimation", estimation, EstimationConfig),
                              ("disturbance", disturbance, DisturbanceConfig)):  # fmt: skip
        if value is not None and not isinstance(value, kind):
            raise ConfigError(name, value, f"expected {kind.__name__}(...) or None",
                              type(value).__name__)  # fmt: skip


class _Sensing(NamedTuple):
    """The sensors on the plant and the estimator the controller's measurement comes from."""

    sensors: Sensors
    estimator: Estimator


def _held_loop(controller: Controller, plant: Plant, X: np.ndarray, dt: float, log: _Log,
               sensors: _Sensing | None, disturbances: Disturbances | None) -> None:  # fmt: skip
    """The controller every dt, its command held while the plant advances over dt (the
    disturbances, if any, set on the plant before it does)."""
    lay = plant.layout
    in_tube, theta = log.in_tube_index, lay.theta
    gamma_now = controller.state.arrays.gamma_b  # advanced in place by each step
    gamma_before = gamma_now.copy()
    u_now, excess = controller.last_u, log.excess  # every period's excess over the limits
    track = None if excess is None else bind(track_excess, excess, X, u_now, gamma_before,
                                             loose=(1, 2, 3))  # fmt: skip
    sent = controller.sent  # views each step overwrites
    u_m, gamma_b_sent, gamma_s = sent
    now = X.copy()  # the plant's state, copied in each step, and the measurement's views of it
    truth = Measurement(now[lay.q], now[lay.dq], now[lay.base], now[lay.psi])
    if sensors is not None:
        read, estimate = sensors.sensors.read, sensors.estimator.update
        disturbance = sensors.estimator.disturbance  # a view each estimate overwrites, or None
    else:
        disturbance = None
    for k in range(log.steps + 1):
        t = log.t = k * dt
        if disturbances is not None:  # what holds or pushes the plant over this period
            disturbances.apply(t)
        measurement = truth if sensors is None else estimate(read(truth), *sent)
        gamma_before[:] = gamma_now  # γ_b before the step, for the log
        start = time.perf_counter()
        try:
            command = controller.step(measurement, dt, disturbance)
        except MeasurementError:  # the plant's state (or what was sensed) went bad
            log.reason = f"state not finite at t = {t:.3f} s"
            if plant.failure:
                log.reason += f" ({plant.failure})"
            return
        log.step_seconds.append(time.perf_counter() - start)
        if track is not None:
            track(excess, X, u_now, gamma_before)
        if k % log.every == 0 or k == log.steps or command.record[in_tube] < 0.5:
            if not log.record(k, t, command.diagnostics, X, gamma_before, command.u):
                return
        if k == log.steps:
            return
        turn_from = X.item(theta)
        X = plant.advance(dt, u_m, gamma_b_sent, gamma_s)
        now[:] = X
        if not log.moved(k, turn_from, X.item(theta)):  # the plant's pose diverged
            log.reason = f"state not finite at t = {t + dt:.3f} s"
            if plant.failure:
                log.reason += f" ({plant.failure})"
            return


def _continuous_loop(controller: Controller, plant: ContinuousPlant, X: np.ndarray, dt: float,
                     log: _Log) -> None:  # fmt: skip
    """RK4 on Z = (X, γ_b, ∫(η2 − η2ref), ∫ξ1), the law evaluated at every stage."""
    lay = plant.layout
    nx, db, n = lay.size, controller.robot.base.delta_b, controller.robot.n
    m = controller.robot.p - 1
    at_gamma, at_speed = slice(nx, nx + db), nx + db
    at_xi = slice(nx + db + 1, nx + db + 1 + m)
    rho = controller.gains.rho
    sl = controller.diagnostics_slices
    Z = np.concatenate((X, controller.state.gamma_b, [0.0], np.zeros(m)))
    guess: float | None = None

    def rates(Zs: np.ndarray, ts: float):
        """Ż at Zs and the command there."""
        state = RobotState(Zs[lay.q], Zs[lay.dq], Zs[lay.base], Zs[lay.psi])
        law = ControllerState(Zs[at_gamma], float(Zs[at_speed]), Zs[at_xi], ts, guess)
        command = controller.evaluate(state, law)
        u = command.u
        dZ = np.empty_like(Zs)
        dZ[:nx] = plant.derivative(Zs[:nx], u[:n], Zs[at_gamma], u[n + db :])
        dZ[at_gamma] = rho * Zs[at_gamma] + u[n : n + db]
        dZ[at_speed] = command.diagnostics[sl["speed_error"]][0]
        dZ[at_xi] = command.diagnostics[sl["xi1"]]
        return dZ, command

    for k in range(log.steps + 1):
        t = log.t = k * dt
        start = time.perf_counter()
        try:
            r1, command = rates(Z, t)
        except MeasurementError:
            log.reason = f"state not finite at t = {t:.3f} s"
            return
        log.step_seconds.append(time.perf_counter() - start)
        guess = command.lam
        if not np.all(np.isfinite(command.diagnostics)):
            log.reason = f"state not finite at t = {t:.3f} s"
            return
        if log.excess is not None:  # (no bound kernel: this loop is for analysis, not speed)
            track_excess(log.excess, Z[:nx], command.u, Z[at_gamma])
        if not log.record(k, t, command.diagnostics, Z[:nx], Z[at_gamma], command.u):
            return
        if k == log.steps:
            break
        turn_from = Z.item(lay.theta)
        try:
            r2, _ = rates(Z + 0.5 * dt * r1, t + 0.5 * dt)
            r3, _ = rates(Z + 0.5 * dt * r2, t + 0.5 * dt)
            r4, _ = rates(Z + dt * r3, t + dt)
        except MeasurementError:
            log.reason = f"state not finite at t = {t + dt:.3f} s"
            return
        Z = Z + (dt / 6.0) * (r1 + 2.0 * r2 + 2.0 * r3 + r4)  # the stages' rates r1 … r4
        log.moved(k, turn_from, Z.item(lay.theta))
        if not np.all(np.isfinite(Z[:nx])):
            log.reason = f"state not finite at t = {t + dt:.3f} s"
            return
    state = controller.state  # where the run ended
    state.gamma_b, state.speed_integral, state.xi_integral = Z[at_gamma], Z[at_speed], Z[at_xi]
    state.t, state.lam = log.steps * dt, guess
