"""The estimator's cost per control step: experiment-90-mujoco's sensing (20,000-count
encoders, odometry, gyro, 5 ms latency) and the harsh one (1024 counts, 10 ms, fixes)."""

from __future__ import annotations

import numpy as np

from common import median_seconds, report
from pathfollow.estimation import Estimator
from pathfollow.scenarios import load_scenario
from pathfollow.sim.sensing import Sensors


def _per_step(overrides: list[str]) -> float:
    scenario = load_scenario("experiment-90-mujoco", overrides)
    robot = scenario.build_robot()
    controller = scenario.build_controller(robot, scenario.build_path())
    truth = scenario.initial_state(robot, controller)
    sensing, dt = scenario.build_sensing(), 1e-3
    sensors = Sensors(sensing, dt)
    estimator = Estimator(robot, sensing, scenario.build_estimation(), dt)
    readings = [sensors.read(truth) for _ in range(40)]  # the readings, ahead
    u_m, gamma_b, gamma_s = np.full(robot.n, 0.5), np.array([0.1, 0.02]), np.zeros(0)
    at = iter(range(10**9))

    def call():
        estimator.update(readings[next(at) % 40], u_m, gamma_b, gamma_s)

    return median_seconds(call) * 1e6


def run() -> None:
    report("estimator update, experiment-90-mujoco's sensing", _per_step([]), "µs", 5.0)
    harsh = ["sensing.encoder_counts_per_rev=1024", "sensing.latency_s=0.01",
             "sensing.localization_noise=0.005"]  # fmt: skip
    report("  with 1024 counts, 10 ms latency, pose fixes", _per_step(harsh), "µs", 5.0)
