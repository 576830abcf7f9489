"""Sensing: encoders, odometry drift and latency, absolute pose fixes."""

import numpy as np
import pytest

from pathfollow.robot import RobotState
from pathfollow.sim.sensing import SensingConfig, Sensors


def test_encoders_quantize_and_rates_are_filtered_differences():
    sensors = Sensors(SensingConfig(encoder_counts_per_rev=1000.0), dt=1e-3)
    res = 2 * np.pi / 1000
    rates = []
    for k in range(1000):
        q = np.array([0.5 * k * 1e-3])  # 0.5 rad/s
        m = sensors.measure(RobotState(q, np.array([0.5]), np.zeros(3)))
        assert abs(m.q[0] / res - round(m.q[0] / res)) < 1e-9
        assert abs(m.q[0] - q[0]) <= 0.5 * res + 1e-12
        rates.append(m.dq[0])
    # counts arrive every 12.6 ms: the filtered rate ripples, but is right on average
    assert np.mean(rates[500:]) == pytest.approx(0.5, rel=0.05)


def test_odometry_drifts_like_a_random_walk_and_latency_delays():
    drift = []
    for seed in range(20):
        sensors = Sensors(SensingConfig(odometry_noise=0.01, seed=seed), dt=1e-3)
        for _ in range(1000):
            m = sensors.measure(RobotState(np.zeros(1), np.zeros(1), np.zeros(3)))
        drift.append(m.base[:2])
    spread = np.std(np.array(drift), axis=0)
    np.testing.assert_allclose(spread, 0.01 * np.sqrt(1.0), rtol=0.5)  # σ √t after 1 s
    sensors = Sensors(SensingConfig(latency_s=0.01), dt=1e-3)
    seen = [sensors.measure(RobotState(np.array([k]), np.zeros(1), np.zeros(3))).q[0]
            for k in range(30)]  # fmt: skip
    assert seen[-1] == 29 - 10


def test_pose_fixes_bound_the_odometry_drift():
    """Odometry alone drifts as σ√t; fixes at 10 Hz pulled in over 1 s keep the estimate near."""
    finals = {0.0: [], 0.005: []}
    for fix_sigma, found in finals.items():
        for seed in range(10):
            config = SensingConfig(odometry_noise=0.01, localization_noise=fix_sigma, seed=seed)
            sensors = Sensors(config, dt=1e-2)
            for k in range(10000):  # 100 s, driving a circle of 1 m
                pose = np.array([np.cos(0.1 * k * 1e-2), np.sin(0.1 * k * 1e-2), 0.0])
                pose[2] = 0.1 * k * 1e-2 + np.pi / 2
                m = sensors.measure(RobotState(np.zeros(1), np.zeros(1), pose))
            found.append(np.linalg.norm(m.base[:2] - pose[:2]))
    assert np.sqrt(np.mean(np.square(finals[0.0]))) > 0.05  # σ√t = 0.1 m, and the heading
    assert np.sqrt(np.mean(np.square(finals[0.005]))) < 0.02
