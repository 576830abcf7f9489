"""What a robot's sensors report, from the plant's true state: joint encoders, wheel odometry,
a gyro, optional absolute pose fixes, all with a latency. (Paper Sec. 5: joint angles from
encoders, the base pose from the Husky's odometry fused with its IMU.) What the controller
makes of the readings is :mod:`pathfollow.estimation`'s.

* Encoders quantize every joint to 2π / counts (a prismatic joint: the same number in metres);
  they give no rate.
* Wheel odometry integrates the true body-frame motion plus a random walk: σ [m/√s] on the
  forward and lateral displacement, 2σ [rad/√s] on the heading (σ / 0.5 m, the wheels' half
  track), so its pose drifts as √t and its heading error makes the position drift faster.
* The gyro measures the yaw rate with white noise (angle random walk, [rad/√s]) and a bias that
  walks ([rad/s/√s]).
* A localization source (motion capture, a laser scan matched to a map) gives the pose with
  noise σ_fix [m] (heading 2σ_fix [rad]) every ``1 / localization_rate_hz``.
* Every reading is ``latency_s`` old when the controller gets it.

Default noise levels are an industrial MEMS IMU's: the Xsens MTi-30 datasheet gives a gyro
noise density of 0.01 °/s/√Hz (1.75·10⁻⁴ rad/√s) and an in-run bias stability of 18 °/h
(8.7·10⁻⁵ rad/s), which a bias random walk of 10⁻⁵ rad/s/√s reaches in about a minute. They
matter only with odometry noise (exact odometry is the exact pose).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..robot.model import RobotState
from ..settings import check_settings, setting


@dataclass(frozen=True)
class SensingConfig:
    """The sensors (see the module docstring; all zero but the gyro's = the exact state)."""

    encoder_counts_per_rev: float = setting(
        0.0, "count", "joint encoder counts per revolution (0: exact angles and rates)"
    )
    odometry_noise: float = setting(
        0.0, "nonneg", "σ of the wheel odometry's random walk [m/√s] (0: exact pose)"
    )
    gyro_noise: float = setting(
        1.75e-4, "nonneg", "the gyro's angle random walk [rad/√s] (Xsens MTi-30)"
    )
    gyro_bias_drift: float = setting(1e-5, "nonneg", "random walk of the gyro's bias [rad/s/√s]")
    latency_s: float = setting(0.0, "nonneg", "age of every reading [s]")
    seed: int = setting(0, "count", "seed of the noise")
    localization_noise: float = setting(0.0, "nonneg", "σ of absolute pose fixes [m] (0: no fixes)")
    localization_rate_hz: float = setting(10.0, "positive", "rate of the pose fixes [Hz]")

    def __post_init__(self) -> None:
        check_settings(self)

    @property
    def exact(self) -> bool:
        """Whether the readings are the exact state (then no estimator is needed)."""
        return (self.encoder_counts_per_rev == 0.0 and self.odometry_noise == 0.0
                and self.latency_s == 0.0 and self.localization_noise == 0.0)  # fmt: skip

    def delay_steps(self, dt: float) -> int:
        """The latency in control periods of ``dt`` [s]."""
        return max(0, round(self.latency_s / dt))

    @property
    def resolution(self) -> float:
        """One encoder count [rad] (0: exact)."""
        counts = self.encoder_counts_per_rev
        return 2.0 * math.pi / counts if counts else 0.0


class Readings(NamedTuple):
    """What the sensors report at one instant (``latency_s`` before it is received).

    Attributes:
        q: encoder angles [rad] (quantized; exact without encoders).
        dq: the exact joint rates [rad/s] without encoders, else None (encoders give none).
        odometry: the wheel odometry's pose (x, y, θ) [m, m, rad] (drifting).
        gyro: the yaw rate [rad/s] the gyro reads (noisy, biased).
        fix: an absolute pose fix (x, y, θ), or None when none arrived.
        psi: the steering angles [rad] (exact).
        exact_pose: whether ``odometry`` is the exact pose (no odometry noise).
    """

    q: np.ndarray
    dq: np.ndarray | None
    odometry: np.ndarray
    gyro: float
    fix: np.ndarray | None
    psi: np.ndarray
    exact_pose: bool


class Sensors:
    """The sensors of :class:`SensingConfig` on the plant's true state, once per control step
    of ``dt`` [s]; :meth:`read` returns the readings the controller receives now."""

    def __init__(self, config: SensingConfig, dt: float):
        self.config, self.dt = config, dt
        # the odometry draws from the seed's stream, the gyro and the fixes from their own
        gyro, fixes = np.random.SeedSequence(config.seed).spawn(2)
        self._odometry_noise = _Normals(np.random.default_rng(config.seed), 3)
        self._gyro_noise = _Normals(np.random.default_rng(gyro), 2)
        self._rng = np.random.default_rng(fixes)
        self._res = config.resolution
        self._delay = config.delay_steps(dt)
        self._queue: deque[Readings] = deque()
        self._true_prev: list[float] | None = None
        self._odom: list[float] | None = None
        self._bias = 0.0
        self._fix_every = max(1, round(1.0 / (config.localization_rate_hz * dt)))
        self._steps = 0

    def read(self, truth: RobotState) -> Readings:
        """The readings of ``latency_s`` ago (the oldest ones until that much time passed)."""
        self._queue.append(self._sense(truth))
        while len(self._queue) > self._delay + 1:
            self._queue.popleft()
        return self._queue[0]

    def _sense(self, truth: RobotState) -> Readings:
        if self._res:
            # (numpy's rounding: a diverged state reads NaN, and the run ends on it by name)
            q, dq = np.rint(truth.q / self._res) * self._res, None
        else:
            q, dq = truth.q.copy(), truth.dq.copy()
        exact_pose = self.config.odometry_noise == 0.0
        odometry, gyro = self._odometry(truth.base)
        fix = None
        sigma_fix = self.config.localization_noise
        if sigma_fix > 0.0 and self._steps % self._fix_every == 0 and self._steps > 0:
            fix = truth.base + self._rng.normal(scale=sigma_fix, size=3) * np.array([1, 1, 2.0])
        return Readings(q, dq, odometry, gyro, fix, truth.psi.copy(), exact_pose)

    def _odometry(self, pose: np.ndarray) -> tuple[np.ndarray, float]:
        """The wheel odometry's pose and the gyro's yaw rate, after the true motion since the
        last reading."""
        sigma, dt = self.config.odometry_noise, self.dt
        x, y, th = pose.tolist()
        if self._odom is None or self._true_prev is None:
            self._odom, self._true_prev = [x, y, th], [x, y, th]
            return pose.copy(), 0.0
        x0, y0, th0 = self._true_prev
        turn = (th - th0 + math.pi) % (2.0 * math.pi) - math.pi  # the yaw may wrap
        self._steps += 1
        white, walk = self._gyro_noise.next()
        self._bias += self.config.gyro_bias_drift * math.sqrt(dt) * walk
        gyro = turn / dt + self._bias + self.config.gyro_noise / math.sqrt(dt) * white
        self._true_prev = [x, y, th]
        if sigma == 0.0:
            return pose.copy(), gyro
        # the true motion over the step, in the body frame, plus a random walk
        c, s = math.cos(th0), math.sin(th0)
        dx, dy = x - x0, y - y0
        forward, lateral = c * dx + s * dy, -s * dx + c * dy
        w0, w1, w2 = self._odometry_noise.next()
        scale = sigma * math.sqrt(dt)
        forward, lateral, turn = forward + scale * w0, lateral + scale * w1, turn + 2 * scale * w2
        ox, oy, oth = self._odom
        c, s = math.cos(oth), math.sin(oth)
        self._odom = [ox + (c * forward - s * lateral), oy + (s * forward + c * lateral),
                      oth + turn]  # fmt: skip
        return np.array(self._odom), gyro


class _Normals:
    """Standard normal draws ``width`` at a time from ``rng``, fetched in batches (the same
    numbers, in the same order, as one draw of ``width`` a call)."""

    def __init__(self, rng: np.random.Generator, width: int, batch: int = 1024):
        self._rng, self._width, self._batch = rng, width, batch
        self._rows: list[list[float]] = []
        self._next = 0

    def next(self) -> list[float]:
        if self._next == len(self._rows):
            self._rows = self._rng.standard_normal((self._batch, self._width)).tolist()
            self._next = 0
        self._next += 1
        return self._rows[self._next - 1]
