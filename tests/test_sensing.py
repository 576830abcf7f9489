"""The sensors: encoders, wheel odometry, the gyro, pose fixes and latency (readings only; what
the controller makes of them is tests/test_estimation.py)."""

import numpy as np
import pytest

from pathfollow.robot import RobotState
from pathfollow.sim.sensing import SensingConfig, Sensors


def _still(q=0.0, pose=(0.0, 0.0, 0.0)) -> RobotState:
    return RobotState(np.array([q]), np.zeros(1), np.array(pose, float))


def test_encoders_quantize_and_give_no_rate():
    sensors = Sensors(SensingConfig(encoder_counts_per_rev=1000.0), dt=1e-3)
    res = 2 * np.pi / 1000
    for k in range(1000):
        r = sensors.read(_still(0.5 * k * 1e-3))
        assert abs(r.q[0] / res - round(r.q[0] / res)) < 1e-9
        assert abs(r.q[0] - 0.5 * k * 1e-3) <= 0.5 * res + 1e-12
        assert r.dq is None
    exact = Sensors(SensingConfig(latency_s=0.002), dt=1e-3).read(
        RobotState(np.array([0.3]), np.array([0.7]), np.zeros(3)))  # fmt: skip
    assert exact.q.tolist() == [0.3] and exact.dq.tolist() == [0.7]


def test_odometry_drifts_like_a_random_walk_and_latency_delays():
    drift = []
    for seed in range(20):
        sensors = Sensors(SensingConfig(odometry_noise=0.01, seed=seed), dt=1e-3)
        for _ in range(1000):
            r = sensors.read(_still())
        drift.append(r.odometry[:2])
        assert not r.exact_pose
    spread = np.std(np.array(drift), axis=0)
    np.testing.assert_allclose(spread, 0.01 * np.sqrt(1.0), rtol=0.5)  # σ √t after 1 s
    sensors = Sensors(SensingConfig(latency_s=0.01), dt=1e-3)
    seen = [sensors.read(_still(float(k))).q[0] for k in range(30)]
    assert seen[-1] == 29 - 10


def test_the_gyro_reads_the_yaw_rate_with_its_noise_and_a_walking_bias():
    dt, rate, steps = 1e-3, 0.2, 20000
    config = SensingConfig(odometry_noise=1e-4, gyro_noise=2e-3, gyro_bias_drift=1e-3, seed=4)
    sensors = Sensors(config, dt)
    readings = np.array([sensors.read(_still(pose=(0.0, 0.0, rate * k * dt))).gyro
                         for k in range(steps)])[1:]  # fmt: skip
    white = np.diff(readings) / np.sqrt(2.0)  # the bias barely moves in one period
    assert np.std(white) == pytest.approx(2e-3 / np.sqrt(dt), rel=0.05)  # ARW σ / √dt
    bias = readings - rate
    smooth = np.convolve(bias, np.ones(1000) / 1000, mode="valid")
    assert 0.0 < np.std(smooth[::1000]) < 0.02  # a walk of 1e-3 √(20 s) ≈ 4.5 mrad/s
    assert np.mean(readings) == pytest.approx(rate, abs=0.02)


def test_pose_fixes_arrive_at_their_rate_with_their_noise():
    config = SensingConfig(odometry_noise=1e-3, localization_noise=0.005, seed=1)
    sensors = Sensors(config, dt=1e-2)  # 10 Hz fixes at 100 Hz: one every tenth period
    pose = np.array([1.0, 2.0, 0.3])
    fixes = [sensors.read(_still(pose=pose)).fix for _ in range(2000)]
    arrived = [k for k, f in enumerate(fixes) if f is not None]
    assert arrived == list(range(10, 2000, 10))
    got = np.array([fixes[k] for k in arrived])
    np.testing.assert_allclose(np.std(got, axis=0), [0.005, 0.005, 0.01], rtol=0.1)
    np.testing.assert_allclose(np.mean(got, axis=0), pose, atol=1e-3)


def test_a_diverged_state_reads_as_not_finite_instead_of_raising():
    sensors = Sensors(SensingConfig(encoder_counts_per_rev=1000.0, odometry_noise=1e-3), dt=1e-3)
    sensors.read(_still())
    r = sensors.read(RobotState(np.array([np.nan]), np.zeros(1), np.array([np.nan, 0.0, 0.0])))
    assert np.isnan(r.q).all() and np.isnan(r.odometry).any()
