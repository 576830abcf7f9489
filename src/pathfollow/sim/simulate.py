"""The simulation loop: controller and plant, with a zero-order hold or continuous control.

* Hold (``continuous=False``, as on a robot): the controller runs every 1/control_rate s; its
  u_m, γ_b and γ_s are held while the plant is integrated over the period by RK4.
* Continuous (``continuous=True``, for analysis): the control law is evaluated at every RK4
  stage and its own states (γ_b of eq. 8, the PI integral) are integrated with the plant's.
  In a nominal simulation the transversal and tangential dynamics are then exactly linear,
  to integration accuracy.

A run stops early, with its reason recorded, when the output leaves the chart's tube or a
state stops being finite; everything logged until then is kept.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from ..control.controller import Controller, Measurement, MeasurementError
from ..errors import ScenarioError
from ..robot.model import RobotState
from .mujoco_plant import MujocoPlant
from .plant import NominalPlant
from .result import Result, column_names
from .sensing import SensingConfig, Sensors


def simulate(
    controller: Controller,
    initial: RobotState,
    duration: float,
    control_rate: float = 1000.0,
    log_rate: float = 100.0,
    continuous: bool = False,
    gamma_b0: np.ndarray | None = None,
    plant: NominalPlant | MujocoPlant | None = None,
    progress: Callable[[float], None] | None = None,
    name: str = "",
    sensing: SensingConfig | None = None,
) -> Result:
    """Run ``controller`` on ``plant`` (the nominal model by default) for ``duration`` s.

    ``sensing`` (hold mode only) makes the controller see encoder counts, differentiated
    rates, drifting odometry and a latency instead of the true state.
    """
    for arg, value in (("duration", duration), ("control_rate", control_rate),
                       ("log_rate", log_rate)):  # fmt: skip
        if isinstance(value, bool) or not isinstance(value, int | float | np.number):
            raise ScenarioError(f"{arg}: got {value!r}; expected a positive number")
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(f"{arg}: got {value!r}; expected a positive number")
    if log_rate > control_rate * (1 + 1e-9):
        raise ScenarioError(f"log_rate: got {log_rate!r}; expected at most control_rate = "
                            f"{control_rate!r} [Hz] (one row per control step)")  # fmt: skip
    initial = controller._checked(initial, "initial")
    robot = controller.robot
    plant = plant or NominalPlant(robot)
    dt = 1.0 / control_rate
    steps = round(duration * control_rate)
    if steps < 1:
        raise ScenarioError(f"duration: got {duration!r}; expected at least one control period, "
                            f"1/control_rate = {dt:g} s")  # fmt: skip
    log_every = max(1, round(control_rate / log_rate))
    n, db = robot.n, robot.base.delta_b
    lay = controller.layout
    controller.reset(gamma_b0)
    nominal = plant if isinstance(plant, NominalPlant) else None
    if continuous and nominal is None:
        raise ScenarioError(
            "continuous_control: true integrates the law with the plant, which needs the "
            "nominal model (plant.engine = 'model')"
        )
    X = plant.reset(initial)
    nx = len(X)
    rho = controller.config.rho
    columns = column_names(robot)
    rows: list[np.ndarray] = []
    step_times: list[float] = []
    reason = "completed"
    yaw_variation = 0.0
    t = 0.0
    report_every = max(1, steps // 100)
    in_tube = lay["in_tube"].start

    m = robot.p - 1
    # continuous mode's state: the plant's, γ_b, the speed loop's integral, then ∫ξ1
    Z = np.concatenate((X, controller.gamma_b, [0.0], np.zeros(m)))
    i_int = nx + db
    sensors = None
    if sensing is not None and not sensing.exact:
        if continuous:
            raise ScenarioError(
                "continuous_control: true evaluates the law on the exact state; it cannot be "
                "combined with [sensing]"
            )
        sensors = Sensors(sensing, dt)

    def stage(Zs: np.ndarray, ts: float, guess: float | None) -> tuple[np.ndarray, np.ndarray]:
        state = _state(Zs, n, nx)
        diag = controller.evaluate_raw(state, Zs[nx:i_int], Zs[i_int], ts, guess, None,
                                       Zs[i_int + 1 :])  # fmt: skip
        u = controller._u
        dZ = np.empty_like(Zs)
        assert nominal is not None
        dZ[:nx] = nominal.derivative(Zs[:nx], u[:n], Zs[nx : nx + db], u[n + db :])
        dZ[nx : nx + db] = rho * Zs[nx : nx + db] + u[n : n + db]
        dZ[i_int] = diag[lay["integral_rate"]][0]
        dZ[i_int + 1 :] = diag[lay["xi"]]
        return dZ, diag

    try:
        for k in range(steps + 1):
            t = k * dt
            if continuous:
                start = time.perf_counter()
                guess = controller.lam
                k1, diag = stage(Z, t, guess)
                step_times.append(time.perf_counter() - start)
                diag = diag.copy()
                u = controller._u.copy()
                gamma_b = Z[nx : nx + db].copy()
                controller.lam = float(diag[0])
                X = Z[:nx]
                if not np.all(np.isfinite(diag)):
                    reason = f"state not finite at t = {t:.3f} s"
                    break
            else:
                meas = Measurement(X[:n], X[n : 2 * n], X[2 * n : 2 * n + 3], X[2 * n + 3 :])
                if sensors is not None:
                    meas = sensors.measure(meas)
                gamma_b = controller.gamma_b
                start = time.perf_counter()
                try:
                    command = controller.step(meas, dt)
                except MeasurementError:  # the plant's state (or what was sensed) went bad
                    reason = f"state not finite at t = {t:.3f} s"
                    failure = getattr(plant, "failure", None)
                    if failure:
                        reason += f" ({failure})"
                    break
                step_times.append(time.perf_counter() - start)
                diag = controller._diag
                u = command.u
            logging = k % log_every == 0 or k == steps  # the final state is always logged
            if logging:
                rows.append(np.concatenate(([t], diag, X, gamma_b, u)))
            if diag[in_tube] < 0.5:
                margin = diag[lay["tube_margin"]][0]
                reason = f"left the tube at t = {t:.3f} s (1 − κξ = {margin:.3g})"
                if not logging:  # the row where it left is kept
                    rows.append(np.concatenate(([t], diag, X, gamma_b, u)))
                break
            if k == steps:
                break
            theta_before = X[2 * n + 2]
            if continuous:
                guess = controller.lam
                k2, _ = stage(Z + 0.5 * dt * k1, t + 0.5 * dt, guess)
                k3, _ = stage(Z + 0.5 * dt * k2, t + 0.5 * dt, guess)
                k4, _ = stage(Z + dt * k3, t + dt, guess)
                Z = Z + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                X = Z[:nx]
            else:
                X = plant.advance(dt, command.u_m, command.gamma_b, command.gamma_s)
            turn = float(X[2 * n + 2] - theta_before)  # MuJoCo's yaw is wrapped to (−π, π]
            if math.isfinite(turn):  # (a diverged state ends the run at the next step)
                yaw_variation += abs((turn + math.pi) % (2.0 * math.pi) - math.pi)
            if continuous and not np.all(np.isfinite(X)):
                reason = f"state not finite at t = {t + dt:.3f} s"
                break
            if progress is not None and k % report_every == 0:
                progress(k / steps)
    except np.linalg.LinAlgError:  # a state gone non-finite reaches the solver
        reason = f"state not finite at t = {t:.3f} s (the control law cannot be solved)"
    except Exception as exc:  # a run that started keeps what it logged, and says why it stopped
        reason = f"stopped by an error at t = {t:.3f} s ({type(exc).__name__}: {exc})"
    data = np.array(rows) if rows else np.empty((0, len(columns)))
    return Result(
        name=name,
        columns=columns,
        data=data,
        controller=controller,
        control_rate=control_rate,
        duration=duration,
        termination=reason,
        base_yaw_total_variation=yaw_variation,
        step_seconds=np.array(step_times),
        continuous=continuous,
        sensing_exact=sensors is None,
    )


def _state(X: np.ndarray, n: int, nx: int) -> RobotState:
    return RobotState(X[:n], X[n : 2 * n], X[2 * n : 2 * n + 3], X[2 * n + 3 : nx])
