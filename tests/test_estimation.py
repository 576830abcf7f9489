"""The estimators: joints through the arm's model, the pose from odometry, gyro and fixes, the
latency predicted over, the disturbance handed to the controller; and their refusals."""

import numpy as np
import pytest

from pathfollow.errors import ConfigError
from pathfollow.estimation import EstimationConfig, Estimator
from pathfollow.estimation.joints import steady_state_gain
from pathfollow.robot import RobotState
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario
from pathfollow.sim.plant import NominalPlant
from pathfollow.sim.sensing import SensingConfig, Sensors

SIMPLE = EstimationConfig(joints="difference", base="odometry", latency_compensation=False)


def _arm_run(sensing: SensingConfig, config: EstimationConfig, mass_scale: float = 1.0,
             seconds: float = 4.0):  # fmt: skip
    """The paper's arm on the nominal plant under a swinging voltage; the estimates and the
    truth at every period after the first second."""
    scenario = load_scenario("example1")
    robot = scenario.build_robot()
    plant = NominalPlant(robot, mass_scale=mass_scale)
    dt = 1e-3
    lay = plant.layout
    q0 = np.radians([90.0, 45.0, -80.0, 0.0])
    X = plant.reset(RobotState(q0, np.zeros(4), np.zeros(3)))
    sensors, estimator = Sensors(sensing, dt), Estimator(robot, sensing, config, dt)
    u, gamma = np.zeros(4), np.zeros(2)
    est, true = [], []
    for k in range(int(seconds / dt)):
        truth = lay.unpack(X)
        e = estimator.update(sensors.read(truth), u, gamma, np.zeros(0))
        if k * dt >= 1.0:
            est.append(np.r_[e.q, e.dq, e.base])
            true.append(np.r_[truth.q, truth.dq, truth.base])
        hold = np.clip(20.0 * (q0 - e.q) - 4.0 * e.dq, -24.0, 24.0)  # a PD on the estimate
        u = hold + 6.0 * np.sin(2.0 * np.pi * 0.7 * k * dt + np.arange(4))
        X = plant.advance(dt, u, gamma, np.zeros(0))
    return np.array(est), np.array(true), estimator


def test_the_joint_filter_through_the_model_reads_rates_a_difference_cannot():
    sensing = SensingConfig(encoder_counts_per_rev=1024.0)
    rms = {}
    for name, config in (("kalman", EstimationConfig()), ("difference", SIMPLE)):
        est, true, _ = _arm_run(sensing, config)
        err = est - true
        rms[name] = np.sqrt(np.mean(err**2, axis=0))
    half_count = np.pi / 1024
    assert np.all(rms["kalman"][:4] < half_count)  # angles: within the count they read
    assert np.all(rms["kalman"][4:8] < 0.2 * rms["difference"][4:8])  # rates: 5 × better
    assert np.all(rms["kalman"][4:8] < 0.02)  # [rad/s]


def test_the_disturbance_the_model_misses_is_estimated():
    """Links 30 % heavier than the model: the filter's disturbance is the difference between
    the plant's accelerations and the model's."""
    sensing = SensingConfig(encoder_counts_per_rev=20000.0)
    est, true, estimator = _arm_run(sensing, EstimationConfig(), mass_scale=1.3, seconds=6.0)
    rate_error = np.sqrt(np.mean((est - true)[:, 4:8] ** 2, axis=0))
    assert np.all(rate_error < 0.01)
    assert np.abs(estimator.disturbance).max() > 0.05  # gravity's share, at least
    without = EstimationConfig(disturbance_feedforward=False)
    assert Estimator(estimator.robot, sensing, without).disturbance is None


def test_the_latency_is_predicted_over_with_the_commands_sent():
    sensing = SensingConfig(latency_s=0.01)  # exact encoders, 10 periods late
    errors = {}
    for name, config in (("compensated", EstimationConfig()),
                         ("late", EstimationConfig(latency_compensation=False))):  # fmt: skip
        est, true, _ = _arm_run(sensing, config)
        errors[name] = np.sqrt(np.mean((est - true)[:, :8] ** 2, axis=0))
    assert np.all(errors["compensated"] < 0.05 * errors["late"])


def test_a_gyro_and_fixes_bound_the_pose_drift():
    """Driving a 1 m circle for 100 s with wheel odometry of 1 cm/√s: odometry alone drifts by
    decimetres, the gyro halves its heading error, fixes of 5 mm at 10 Hz bound it all."""
    robot = load_scenario("example1").build_robot()
    dt = 1e-2
    finals: dict[str, list] = {"odometry": [], "gyro": [], "fixes": []}
    for seed in range(8):
        for name in finals:
            sensing = SensingConfig(odometry_noise=0.01, gyro_noise=0.005 if name != "odometry"
                                    else 1e3, localization_noise=0.005 if name == "fixes"
                                    else 0.0, seed=seed)  # fmt: skip
            config = SIMPLE if name == "odometry" else EstimationConfig(latency_compensation=False)
            sensors, estimator = Sensors(sensing, dt), Estimator(robot, sensing, config, dt)
            for k in range(10000):
                w = 0.1 * k * dt
                pose = np.array([np.cos(w), np.sin(w), w + np.pi / 2])
                truth = RobotState(np.zeros(4), np.zeros(4), pose)
                e = estimator.update(sensors.read(truth), np.zeros(4), np.zeros(2), np.zeros(0))
            finals[name].append(np.linalg.norm(e.base[:2] - pose[:2]))
    rms = {name: np.sqrt(np.mean(np.square(v))) for name, v in finals.items()}
    assert rms["odometry"] > 0.05
    assert rms["gyro"] < 0.7 * rms["odometry"]
    assert rms["fixes"] < 0.01


def test_the_disturbance_handed_to_the_controller_cancels_a_mass_error():
    """experiment-90 on the nominal plant with links 30 % heavier and 20,000-count encoders:
    with the filter's disturbance in the linearization the true speed error drops."""
    sets = ["duration=40.0", "plant.mass_scale=1.3", "sensing.encoder_counts_per_rev=20000"]
    speed = {}
    for on in (True, False):
        s = run_scenario(load_scenario("experiment-90", [
            *sets, f"estimation.disturbance_feedforward={str(on).lower()}"])).summary()  # fmt: skip
        assert s["termination"] == "completed"
        speed[on] = s["speed_error_rms_ss"]
    assert speed[True] < 0.5 * speed[False]


def test_a_filter_without_a_steady_state_is_refused():
    with pytest.raises(ConfigError, match=r"^joint_accel_noise: got 1e-300; the joint filter"):
        steady_state_gain(1e-3, 2 * np.pi / 1024, 1e-300, 1e-300)
    with pytest.raises(ConfigError, match=r"^joints: got 'median'; expected one of kalman"):
        EstimationConfig(joints="median")
    with pytest.raises(ConfigError, match=r"^base: got 'gps'; expected one of ekf, odometry"):
        EstimationConfig(base="gps")
