"""The robot's state from its sensors' readings, for the controller: joints by a Kalman filter
through the arm's model (:mod:`.joints`), the base pose by an EKF on odometry, gyro and fixes
(:mod:`.pose`), and the latency compensated by predicting forward with the commands already
sent.

Readings arrive ``d = latency / dt`` periods late. The filters run at the readings' time; the
estimate the controller gets is that state carried forward over the last d periods: the joints
with the model's accelerations under the commands sent then (each computed once, when its
command was sent, at the estimate of that time, plus the filter's disturbance estimate), the
base with the base velocity commands through Σ(ψ) (eq. 3) and the steering rates. So one
Pinocchio ``aba`` a period, whatever the latency.

Use it in a loop of your own, with your robot's readings as a
:class:`~pathfollow.sim.sensing.Readings` (encoder angles, the odometry's pose, the gyro's
rate, a fix when one arrived, ψ) and ``sensing`` describing those sensors::

    estimator = Estimator(robot, sensing, EstimationConfig(), dt)
    while running:
        estimate = estimator.update(readings, *controller.sent)  # what was sent last period
        command = controller.step(estimate, dt, estimator.disturbance)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numba as nb
import numpy as np
from numba.experimental import structref

from ..compiled import StructType, bind
from ..errors import ConfigError
from ..robot.base import sigma_matrix
from ..robot.model import MobileManipulator, RobotState
from ..settings import check_settings, setting
from ..sim.sensing import Readings, SensingConfig
from .joints import correct_joints, predict_joints, steady_state_gain
from .pose import bias_gain, correct_pose, heading_weight, predict_pose

JOINT_FILTERS = ("kalman", "difference")
POSE_FILTERS = ("ekf", "odometry")


@dataclass(frozen=True)
class EstimationConfig:
    """How readings become the controller's state (see the module docstring).

    ``joints = "difference"`` and ``base = "odometry"`` with ``latency_compensation = false``
    are the simple alternatives: the encoders' backward difference low-passed at
    ``velocity_filter_hz``, the odometry's pose pulled toward each fix over
    ``localization_blend_s``, the readings as old as they are.
    """

    joints: str = setting("kalman", "string", "'kalman' (through the arm's model) or 'difference'")
    joint_accel_noise: float = setting(
        0.02, "positive", "kalman: σ of the model's joint acceleration error [rad/s²]"
    )
    joint_disturbance_drift: float = setting(
        0.05, "positive", "kalman: walk of the unmodelled joint acceleration [rad/s²/√s]"
    )
    velocity_filter_hz: float = setting(
        30.0, "positive", "difference: low-pass on the differentiated encoders [Hz]"
    )
    base: str = setting("ekf", "string", "'ekf' (odometry, gyro, fixes) or 'odometry'")
    localization_blend_s: float = setting(
        1.0, "positive", "odometry: time constant of the pull toward the fixes [s]"
    )
    latency_compensation: bool = setting(
        True, "bool", "predict over the latency with the commands sent"
    )
    count_interval: float = setting(
        1.0, "nonneg", "kalman: the share of a count within which a prediction needs no "
        "correction (0: every difference corrects)",
    )  # fmt: skip
    disturbance_feedforward: bool = setting(
        True, "bool", "kalman: hand the unmodelled joint acceleration to the controller"
    )

    def __post_init__(self) -> None:
        check_settings(self)
        if self.joints not in JOINT_FILTERS:
            raise ConfigError("joints", self.joints, f"expected one of {', '.join(JOINT_FILTERS)}")
        if self.base not in POSE_FILTERS:
            raise ConfigError("base", self.base, f"expected one of {', '.join(POSE_FILTERS)}")


class _Drive(NamedTuple):
    gain: np.ndarray  # A (n,)
    damping: np.ndarray  # D (n,)
    tau: np.ndarray  # A u_m − D q̇ (n,)


class _Joints(NamedTuple):
    fq: np.ndarray  # the filter's q at the readings' time
    fv: np.ndarray  # … its q̇
    fd: np.ndarray  # … its disturbance acceleration
    q: np.ndarray  # the estimate now
    v: np.ndarray
    accel: np.ndarray  # (d + 1, n) the model's accelerations of the last d + 1 periods


class _Pose(NamedTuple):
    pose: np.ndarray  # the filter's pose at the readings' time
    P: np.ndarray  # its covariance
    bias: np.ndarray  # (1,) the gyro's bias
    odometry: np.ndarray  # the last odometry reading
    work: np.ndarray  # (2, 3, 3)
    now: np.ndarray  # the estimate now
    psi_now: np.ndarray
    gamma: np.ndarray  # (d + 1, δb) the base velocity commands of the last d + 1 periods
    steer: np.ndarray  # (d + 1, δs) the steering rates
    sigma: np.ndarray  # Σ(ψ) buffer
    dsigma: np.ndarray


class _Params(NamedTuple):
    """The estimator's constants, for the compiled step."""

    joints: int  # EXACT, KALMAN or DIFFERENCE
    pose: int  # EKF or BLEND
    gain: np.ndarray  # K (3,) of the joint filter
    half_count: float  # [rad]
    alpha: float  # the difference's low-pass factor
    weight: float  # the gyro's share of the heading increment
    bias_k: float  # the gyro bias filter's gain
    q_xy: float  # process noise of x, y a period [m²]
    q_turn: float  # … of θ [rad²]
    r_xy: float  # a fix's noise [m²]
    r_turn: float  # [rad²]
    blend: float  # the odometry's pull toward a fix
    delay: int  # d, the latency in periods (0 without compensation)
    dt: float
    base_kind: int
    wheelbase: float


class Estimator:
    """The state estimate from :class:`~pathfollow.sim.sensing.Readings`, once a control
    period of ``dt`` [s] (see the module docstring). :meth:`update` returns a
    :class:`RobotState` whose arrays the next update overwrites."""

    def __init__(self, robot: MobileManipulator, sensing: SensingConfig,
                 config: EstimationConfig | None = None, dt: float = 1e-3):  # fmt: skip
        import pinocchio as pin

        config = config or EstimationConfig()
        self.robot, self.sensing, self.config, self.dt = robot, sensing, config, dt
        n, base = robot.n, robot.base
        self.delay = sensing.delay_steps(dt) if config.latency_compensation else 0
        ring = self.delay + 1
        counts = sensing.resolution > 0.0  # else the readings are the exact angles and rates
        self._kalman = config.joints == "kalman" and counts
        joints = KALMAN if self._kalman else DIFFERENCE if counts else EXACT
        gain = np.zeros(3)
        if self._kalman:
            gain = steady_state_gain(dt, sensing.resolution, config.joint_accel_noise,
                                     config.joint_disturbance_drift)  # fmt: skip
        # the arm's model, with data of its own (the controller's is the controller's)
        self._aba, self._model = pin.aba, robot.arm.model
        self._data = self._model.createData()
        self._world = pin.Convention.WORLD
        act = robot.arm.actuator
        self._drive = _Drive(np.ascontiguousarray(act.gain, float),
                             np.ascontiguousarray(act.damping, float), np.zeros(n))  # fmt: skip
        self._joints = _Joints(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
                               np.zeros((ring, n)))  # fmt: skip
        self._pose = _Pose(np.zeros(3), np.zeros((3, 3)), np.zeros(1), np.zeros(3),
                           np.zeros((2, 3, 3)), np.zeros(3), np.zeros(base.delta_s),
                           np.zeros((ring, base.delta_b)), np.zeros((ring, base.delta_s)),
                           np.zeros((3, base.delta_b)),
                           np.zeros((base.delta_s, 3, base.delta_b)))  # fmt: skip
        so, sg, sf = sensing.odometry_noise, sensing.gyro_noise, sensing.localization_noise
        ekf = config.base == "ekf"
        weight = heading_weight(so, sg) if ekf else 0.0  # (the odometry's turn alone)
        fix_every = max(1, round(1.0 / (sensing.localization_rate_hz * dt)))
        self._params = _Params(
            joints=joints, pose=EKF if ekf else BLEND, gain=gain,
            half_count=0.5 * sensing.resolution * config.count_interval,
            alpha=1.0 - math.exp(-2.0 * math.pi * config.velocity_filter_hz * dt),
            weight=weight,
            bias_k=bias_gain(dt, so, sg, sensing.gyro_bias_drift) if ekf else 0.0,
            q_xy=so * so * dt, q_turn=weight * sg * sg * dt,  # the fused turn's variance
            r_xy=sf * sf, r_turn=4.0 * sf * sf,
            blend=1.0 - math.exp(-fix_every * dt / config.localization_blend_s),
            delay=int(self.delay), dt=float(dt), base_kind=int(base.code),
            wheelbase=float(base.wheelbase),
        )  # fmt: skip
        self._bundle = _new_bundle(self._joints, self._pose, self._params, self._drive)
        self._model_needed = self._kalman or self.delay > 0
        self._period: Any = None  # one period of update(), bound at the first (_bind)
        self._no_fix, self._no_rate = np.zeros(3), np.zeros(n)
        self.estimate = RobotState(self._joints.q, self._joints.v, self._pose.now,
                                   self._pose.psi_now)  # fmt: skip
        self._k = 0

    @property
    def disturbance(self) -> np.ndarray | None:
        """The joint filter's estimate of the acceleration the model misses [rad/s²] (a view
        the next update overwrites), for :meth:`Controller.step`; None unless the Kalman
        filter runs with ``disturbance_feedforward``."""
        return self._joints.fd if self._kalman and self.config.disturbance_feedforward else None

    def reset(self) -> None:
        """Forget everything: the next update starts from its readings."""
        self._k = 0

    def update(self, readings: Readings, u_m: np.ndarray, gamma_b: np.ndarray,
               gamma_s: np.ndarray) -> RobotState:  # fmt: skip
        """The estimate now, from the readings just received (of ``latency`` ago) and the
        commands sent over the last period (u_m, γ_b, γ_s)."""
        if self._k == 0:
            self._start(readings)
            return self.estimate
        if self._period is None:  # bound to the argument types once
            self._period = self._bind(readings, u_m, gamma_b, gamma_s)
        self._period(readings, u_m, gamma_b, gamma_s, self._k)
        self._k += 1
        return self.estimate

    def _bind(self, readings: Readings, u_m: np.ndarray, gamma_b: np.ndarray,
              gamma_s: np.ndarray) -> Any:  # fmt: skip
        """One period of :meth:`update` with everything it reads bound once (its kernels to
        these arguments' types, Pinocchio's buffers as views): a step pays for its
        arguments only (the benchmark's estimator update, 5.0 µs before, most of it glue)."""
        bundle, no_fix, no_rate = self._bundle, self._no_fix, self._no_rate
        aba, model, data, world = self._aba, self._model, self._data, self._world
        q, v, tau, ddq = self._joints.q, self._joints.v, self._drive.tau, data.ddq  # (views)
        r = readings
        args = (bundle, ddq, r.q, no_rate if r.dq is None else r.dq, r.dq is not None,
                r.odometry, float(r.gyro), no_fix if r.fix is None else r.fix, r.fix is not None,
                r.exact_pose, r.psi, gamma_b, gamma_s, self._k)  # fmt: skip
        loose = (2, 3, 5, 7, 10, 11, 12)  # the readings' and the commands' arrays
        torque = bind(drive_torque, bundle, u_m, loose=(1,))
        step = bind(estimate_step, *args, loose=loose)
        model_needed = self._model_needed

        def period(r: Readings, u_m: np.ndarray, gamma_b: np.ndarray, gamma_s: np.ndarray,
                   k: int) -> None:  # fmt: skip
            if model_needed:  # the model's acceleration over the last period, at its start
                torque(bundle, u_m)
                aba(model, data, q, v, tau, world)
            dq, fix = r.dq, r.fix
            step(bundle, ddq, r.q, no_rate if dq is None else dq, dq is not None, r.odometry,
                 float(r.gyro), no_fix if fix is None else fix, fix is not None, r.exact_pose,
                 r.psi, gamma_b, gamma_s, k)  # fmt: skip

        return period

    def _start(self, r: Readings) -> None:
        j, p = self._joints, self._pose
        j.fq[:] = r.q
        j.fv[:] = 0.0 if r.dq is None else r.dq
        j.fd[:] = 0.0
        j.q[:], j.v[:] = j.fq, j.fv
        j.accel[:] = 0.0
        p.pose[:] = r.odometry
        p.odometry[:] = r.odometry
        p.P[:] = 0.0
        p.bias[:] = 0.0
        p.gamma[:] = 0.0
        p.steer[:] = 0.0
        p.now[:], p.psi_now[:] = r.odometry, r.psi
        self._k = 1


EXACT, KALMAN, DIFFERENCE = 0, 1, 2
EKF, BLEND = 1, 2


@nb.njit(cache=True, error_model="numpy")
def estimate_step(bundle, ddq, z, dz, has_dz, odometry, gyro, fix, has_fix, exact_pose, psi,
                  gamma_b, gamma_s, k):  # fmt: skip
    """One period: record the commands sent and the model's acceleration under them
    (``ddq``), run the filters at the readings' time, carry the result over the latency."""
    j, p, par = bundle.joints, bundle.pose, bundle.params
    d, dt = par.delay, par.dt
    ring = d + 1
    last = (k - 1) % ring
    n = z.shape[0]
    for i in range(n):
        j.accel[last, i] = ddq[i]
    for i in range(gamma_b.shape[0]):
        p.gamma[last, i] = gamma_b[i]
    for i in range(gamma_s.shape[0]):
        p.steer[last, i] = gamma_s[i]
    if par.joints == KALMAN:
        predict_joints(j.fq, j.fv, j.fd, j.accel[k % ring], dt)
        correct_joints(j.fq, j.fv, j.fd, z, par.gain, par.half_count)
    elif par.joints == DIFFERENCE:
        for i in range(n):
            j.fv[i] += par.alpha * ((z[i] - j.fq[i]) / dt - j.fv[i])
            j.fq[i] = z[i]
    else:
        for i in range(n):
            j.fq[i] = z[i]
            if has_dz:
                j.fv[i] = dz[i]
    if exact_pose:
        for i in range(3):
            p.pose[i] = odometry[i]
    else:
        predict_pose(p.pose, p.P, p.bias, p.odometry, odometry, gyro, par.weight, par.bias_k,
                     par.q_xy, par.q_turn, dt)  # fmt: skip
        if has_fix and par.pose == EKF:
            correct_pose(p.pose, p.P, fix, par.r_xy, par.r_turn, p.work)
        elif has_fix:  # pulled toward the fix
            for i in range(3):
                gap = fix[i] - p.pose[i]
                if i == 2:
                    gap = (gap + math.pi) % (2.0 * math.pi) - math.pi
                p.pose[i] += par.blend * gap
    for i in range(3):
        p.odometry[i] = odometry[i]
    chain_joints(j.q, j.v, j.fq, j.fv, j.fd, j.accel, k, d, dt)
    chain_pose(p.now, p.psi_now, p.pose, psi, p.gamma, p.steer, k, d, dt, par.base_kind,
               par.wheelbase, p.sigma, p.dsigma)  # fmt: skip


@structref.register
class _BundleType(StructType):
    pass


class _Bundle(structref.StructRefProxy):
    """The estimator's records, passed to the compiled step as one pointer."""


structref.define_proxy(_Bundle, _BundleType, ["joints", "pose", "params", "drive"])


@nb.njit(cache=True, error_model="numpy")
def _new_bundle(joints, pose, params, drive):
    return _Bundle(joints, pose, params, drive)


@nb.njit(cache=True, error_model="numpy")
def drive_torque(bundle, u_m):
    """τ = A u_m − D q̇ at the estimate: the arm's torque under the held command."""
    drive, dq = bundle.drive, bundle.joints.v
    for i in range(u_m.shape[0]):
        drive.tau[i] = drive.gain[i] * u_m[i] - drive.damping[i] * dq[i]


@nb.njit(cache=True, error_model="numpy")
def chain_joints(q, v, fq, fv, fd, accel, k, d, dt):
    """(q, q̇) now: the filter's state carried over the last d periods with the model's
    accelerations then (plus the disturbance estimate)."""
    ring = d + 1
    for i in range(q.shape[0]):
        q[i], v[i] = fq[i], fv[i]
    for step in range(d):
        row = (k - d + step) % ring
        for i in range(q.shape[0]):
            a = accel[row, i] + fd[i]
            q[i] += dt * v[i] + 0.5 * dt * dt * a
            v[i] += dt * a


@nb.njit(cache=True, error_model="numpy")
def chain_pose(pose_now, psi_now, pose, psi, gamma, steer, k, d, dt, base_kind, wheelbase, S,
               dS):  # fmt: skip
    """The base pose and ψ now: the filter's carried over the last d periods with the base
    velocity commands through Σ(ψ) (eq. 3) and the steering rates."""
    ring = d + 1
    for i in range(3):
        pose_now[i] = pose[i]
    for i in range(psi.shape[0]):
        psi_now[i] = psi[i]
    for step in range(d):
        row = (k - d + step) % ring
        sigma_matrix(base_kind, wheelbase, psi_now, S, dS)
        b0, b1, b2 = 0.0, 0.0, 0.0
        for m in range(gamma.shape[1]):
            b0 += S[0, m] * gamma[row, m]
            b1 += S[1, m] * gamma[row, m]
            b2 += S[2, m] * gamma[row, m]
        mid = pose_now[2] + 0.5 * dt * b2
        c, s = math.cos(mid), math.sin(mid)
        pose_now[0] += dt * (c * b0 - s * b1)
        pose_now[1] += dt * (s * b0 + c * b1)
        pose_now[2] += dt * b2
        for i in range(psi_now.shape[0]):
            psi_now[i] += dt * steer[row, i]
