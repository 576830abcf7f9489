"""State estimation: the robot's state from encoders, wheel odometry, a gyro and pose fixes,
for the controller (:class:`Estimator`, configured by :class:`EstimationConfig`)."""

from .estimator import EstimationConfig, Estimator

__all__ = ["EstimationConfig", "Estimator"]
