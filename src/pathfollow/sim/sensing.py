"""What the controller sees on a robot: encoder counts, numerically differentiated rates,
odometry that drifts, optional absolute pose fixes, and a latency. (Paper Sec. 5: joint angles
from encoders, q̇ by numerical differentiation, the base pose from the Husky's odometry.)

Odometry integrates the true motion plus a random walk, so its error grows as √t. A
localization source (motion capture, a laser scan matched to a map) gives noisy absolute
fixes of the pose at a rate; the estimate is pulled toward each fix by a complementary
filter of time constant ``localization_blend_s``, which bounds the drift.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..robot.model import RobotState
from ..settings import check_settings, setting


@dataclass(frozen=True)
class SensingConfig:
    """Measurement model.

    Attributes:
        encoder_counts_per_rev: counts per joint revolution, a resolution of 2π/counts for
            every joint (in metres for a prismatic one); 0 reads the exact angles and rates.
        odometry_noise: σ of the odometry's random walk [m/√s] (position; the heading walks
            with σ / 0.5 m [rad/√s]); 0 reads the exact pose.
        latency_s: age of every measurement when the controller receives it [s].
        seed: of the noise.
        velocity_filter_hz: cutoff of the first-order low-pass on the differentiated encoder
            angles [Hz] (a raw difference of counts at 1 kHz is mostly quantization noise).
        localization_noise: σ of absolute pose fixes [m] (heading σ / 0.5 m [rad]); 0 = no
            fixes, odometry alone.
        localization_rate_hz: how often a fix arrives [Hz].
        localization_blend_s: time constant of the pull toward the fixes [s].
    """

    encoder_counts_per_rev: float = setting(
        0.0, "count", "joint encoder counts per revolution (0: exact)"
    )
    odometry_noise: float = setting(
        0.0, "nonneg", "σ of the odometry random walk [m/√s] (0: exact)"
    )
    latency_s: float = setting(0.0, "nonneg", "age of every measurement [s]")
    seed: int = setting(0, "count", "seed of the noise")
    velocity_filter_hz: float = setting(
        30.0, "positive", "low-pass on differentiated encoders [Hz]"
    )
    localization_noise: float = setting(
        0.0, "nonneg", "σ of absolute pose fixes [m] (0: odometry alone)"
    )
    localization_rate_hz: float = setting(10.0, "positive", "rate of the pose fixes [Hz]")
    localization_blend_s: float = setting(
        1.0, "positive", "time constant of the pull to the fixes [s]"
    )

    def __post_init__(self) -> None:
        check_settings(self)

    @property
    def exact(self) -> bool:
        return (self.encoder_counts_per_rev == 0.0 and self.odometry_noise == 0.0
                and self.latency_s == 0.0 and self.localization_noise == 0.0)  # fmt: skip


class Sensors:
    """Turns the plant's true state into the controller's measurement, once per control step."""

    def __init__(self, config: SensingConfig, dt: float):
        self.config, self.dt = config, dt
        self._rng = np.random.default_rng(config.seed)
        counts = config.encoder_counts_per_rev
        self._res = 2.0 * np.pi / counts if counts else 0.0
        self._delay = max(0, round(config.latency_s / dt))
        self._queue: deque[RobotState] = deque()
        self._q_prev: np.ndarray | None = None
        self._dq: np.ndarray | None = None
        self._alpha = 1.0 - np.exp(-2.0 * np.pi * config.velocity_filter_hz * dt)
        self._true_prev: np.ndarray | None = None
        self._odom: np.ndarray | None = None
        self._fix_every = max(1, round(1.0 / (config.localization_rate_hz * dt)))
        self._fix_gain = 1.0 - np.exp(-self._fix_every * dt / config.localization_blend_s)
        self._steps = 0

    def measure(self, truth: RobotState) -> RobotState:
        """The measurement the controller gets now, of the state ``latency_s`` ago."""
        self._queue.append(self._read(truth))
        while len(self._queue) > self._delay + 1:
            self._queue.popleft()
        return self._queue[0]

    def _read(self, truth: RobotState) -> RobotState:
        q = truth.q
        if self._res:
            q = np.round(truth.q / self._res) * self._res
            if self._q_prev is None or self._dq is None:
                self._dq = np.zeros_like(q)
            else:  # backward difference, low-passed
                raw = (q - self._q_prev) / self.dt
                self._dq = self._dq + self._alpha * (raw - self._dq)
            self._q_prev = q
            dq = self._dq
        else:
            dq = truth.dq
        return RobotState(np.array(q), np.array(dq), self._odometry(truth.base), truth.psi.copy())

    def _odometry(self, pose: np.ndarray) -> np.ndarray:
        sigma, fix_sigma = self.config.odometry_noise, self.config.localization_noise
        if sigma == 0.0 and fix_sigma == 0.0:
            return pose.copy()
        if self._odom is None or self._true_prev is None:
            self._odom, self._true_prev = pose.copy(), pose.copy()
            return pose.copy()
        # the true motion over the step, in the body frame, plus a random walk
        x0, y0, th0 = self._true_prev.tolist()
        x, y, th = pose.tolist()
        c, s = math.cos(th0), math.sin(th0)
        dx, dy = x - x0, y - y0
        forward, lateral = c * dx + s * dy, -s * dx + c * dy
        turn = (th - th0 + math.pi) % (2.0 * math.pi) - math.pi  # yaw may wrap
        w0, w1, w2 = self._rng.normal(scale=sigma * math.sqrt(self.dt), size=3).tolist()
        forward, lateral, turn = forward + w0, lateral + w1, turn + 2.0 * w2
        ox, oy, oth = self._odom.tolist()
        c, s = math.cos(oth), math.sin(oth)
        self._odom = np.array([ox + (c * forward - s * lateral), oy + (s * forward + c * lateral),
                               oth + turn])  # fmt: skip
        self._true_prev = pose.copy()
        self._steps += 1
        if fix_sigma > 0.0 and self._steps % self._fix_every == 0:
            fix = pose + self._rng.normal(scale=fix_sigma, size=3) * np.array([1, 1, 2.0])
            gap = fix - self._odom
            gap[2] = (gap[2] + np.pi) % (2.0 * np.pi) - np.pi
            self._odom = self._odom + self._fix_gain * gap
        return self._odom.copy()
