"""Each kind of base as MuJoCo has it: one class a kind, owning its MJCF, its actuators, how it
is placed at reset, how its pose is read back, and its own low-level loop.

The controller's side of a kind (Σ(ψ), δb, δs, footprint) is its
:class:`~pathfollow.robot.base.BaseKind`; this module is the engine's side, keyed by the same
name in :data:`MUJOCO_BASES`. A :class:`MujocoBase` is handed the compiled model and its data
by :class:`~pathfollow.sim.mujoco_plant.MujocoPlant`; its actuators come first in ``ctrl``,
before the arm's.

=============  ===================================================  ==========================
kind           body                                                 low-level loop
=============  ===================================================  ==========================
diff-drive     chassis on a free joint, four tyred wheels            PI on speed and yaw rate →
               (a skid-steered Husky)                                wheel-speed servos
car-like       the same chassis, rear pair driven, front pair        PI on speed → rear wheels;
               steered (origin: the rear axle's middle)              Ackermann angles of ψ
omni           a body on planar joints x, y, yaw                     velocity servo on γ_b
fixed          the arm's root, placed at reset                       none
=============  ===================================================  ==========================
"""

from __future__ import annotations

import math
from typing import ClassVar

import numba as nb
import numpy as np
from numba.experimental import structref

from ..compiled import StructType
from ..errors import ConfigError
from ..robot.model import MobileManipulator, RobotState
from .mujoco_native import call_mj_step

WHEEL_RADIUS = 0.165  # [m]
WHEELBASE = 0.512  # front to rear axle of the skid-steered chassis [m]
TRACK = 0.555  # left to right wheel [m]
BASE_MASS = 50.0  # [kg]
BASE_HEIGHT = 0.25  # chassis box height [m]
WHEEL_TORQUE_LIMIT = 100.0  # [N·m]
WHEEL_FRICTION = 0.7  # wheel-ground friction coefficient (before friction_scale)
WHEEL_SERVO_GAIN = 200.0  # wheel velocity servo [N·m per rad/s]
TYRE_LATERAL_STIFFNESS = 2.0e4  # [N/m]
TYRE_LATERAL_DAMPING = 500.0  # [N·s/m]; with a 2.5 kg wheel, 14 Hz, damping ratio 1.1
LOOP_GAINS = (3.0, 20.0)  # P and I gains of the base's own speed and yaw-rate loop
OMNI_SERVO_BANDWIDTH = 20.0  # omni base velocity servo: kv = mass (inertia) × this [1/s]
OMNI_FORCE_LIMIT = (400.0, 400.0, 150.0)  # [N, N, N·m]
OMNI_YAW_INERTIA = 5.5  # [kg·m²]
#: the chassis' principal inertias at BASE_MASS [kg·m²] (roll, pitch, yaw)
CHASSIS_INERTIA = (2.2, 4.5, OMNI_YAW_INERTIA)
STEERING_SERVO = (200.0, 10.0)  # car-like steering position servo [N·m/rad, N·m·s/rad]
STEERING_TORQUE_LIMIT = 50.0  # [N·m]
SETTLE_S = 0.2  # [s] how long a wheeled chassis settles on its tyres at reset
#: a chassis tilted further than this from upright [deg] has tipped over (its tyres give it
#: about 1° in a run; standing still, a 0.555 m track with the centre of mass 0.3 m up tips
#: at about 43°, an estimate)
TIP_OVER_DEG = 30.0
LARGEST_COMMAND = 1e6  # any input or actuator command at least this large means a diverged run

# the compiled loops (the end of this module):
FIXED, OMNI, SKID_STEER, ACKERMANN = 0, 1, 2, 3  # the kinds' codes (MujocoBase.loop_kind)
#: where the loop's state sits in ``Engine.loop``: the PI integrals of speed and yaw rate
#: [m, rad], then a car's steering reference ψ [rad]
SPEED_INTEGRAL, YAW_RATE_INTEGRAL, STEERING_REFERENCE = 0, 1, 2
#: what :func:`run_period` (or the Python loop) reports
RAN, ABSURD, UNSTABLE, TIPPED = 0, 1, 2, 3
_NONE = np.zeros(0)  # no inputs (a held base reads none)


class MujocoBase:
    """The engine's side of one base kind (subclass it to add one; register it in
    :data:`MUJOCO_BASES`).

    Attributes:
        actuators: how many of ``ctrl``'s first entries are the base's.
        height: the base body's origin above the ground at rest [m]; the arm's root sits at
            the mount's height above the ground, so at ``mount.z − height`` in that body.
    """

    actuators: ClassVar[int] = 0
    height: ClassVar[float] = 0.0
    loop_kind: ClassVar[int] = 0  # its branch of the compiled loop (FIXED, OMNI, ...)

    def __init__(self, robot: MobileManipulator, friction_scale: float = 1.0,
                 mass: float = BASE_MASS):  # fmt: skip
        self.robot = robot
        self.friction_scale = friction_scale
        #: the chassis' mass [kg] (``plant.base_mass``); its inertia is the Husky's scaled by
        #: mass / BASE_MASS (the same shape), and an omni base's servo gains with it
        self.mass = mass
        self.inertia_scale = mass / BASE_MASS

    def _inertia(self) -> str:
        """The chassis' principal inertias [kg·m²] for MJCF: the Husky's, scaled by mass."""
        return " ".join(f"{v * self.inertia_scale:.9g}" for v in CHASSIS_INERTIA)

    def body(self, arm: str) -> str:
        """The MJCF ``<body name="base">`` holding the arm's bodies ``arm``."""
        return f'<body name="base" pos="0 0 0">{arm}</body>'

    def actuator_xml(self) -> str:
        """The base's MJCF actuators (``actuators`` of them)."""
        return ""

    def bind(self, model, data) -> None:
        """Look up what the loop needs in the compiled model."""
        self.model, self.data = model, data
        # the engine's state and controls as numpy views, once: each `data.qpos` makes a new
        # view (0.1-0.2 µs)
        self.qpos, self.qvel, self.ctrl = data.qpos, data.qvel, data.ctrl
        self._base_id = model.body("base").id
        #: the compiled loop's state, the kind's constants, its steering joints' qpos indices
        #: (:class:`Engine`)
        self.loop, self.params, self.steer = np.zeros(3), np.zeros(3), np.zeros(2, np.int64)

    def make_record(self, addresses: np.ndarray, bad_accelerations: np.ndarray,
                    arm_q: np.ndarray, arm_v: np.ndarray, first_arm: int, tip_over: float,
                    X: np.ndarray, layout) -> Engine:  # fmt: skip
        """The base's :class:`Engine` record, which the plant's compiled calls take; it fills
        X (laid out as ``layout``, a :class:`~pathfollow.robot.model.StateLayout`)."""
        self.record = new_engine(
            self.loop_kind, addresses, self.qpos, self.qvel, self.ctrl, bad_accelerations,
            self.loop, self.params, self.steer,
            arm_q, arm_v, first_arm, tip_over, X[layout.q], X[layout.dq], X[layout.base],
            X[layout.psi],
        )  # fmt: skip
        return self.record

    def place(self, state: RobotState) -> None:
        """Put the base at ``state``'s pose, at rest (after ``mj_resetData``)."""

    def settle(self, hold_arm) -> None:
        """Let the base come to rest on the ground; ``hold_arm()`` puts the arm back at its
        reset posture before each step."""

    def hold(self) -> None:
        """The base's commands while it is held (settling, or a held-wheels disturbance):
        its servos at zero speed (:func:`drive`, held)."""
        drive(self.record, True, _NONE, _NONE, 0.0)

    def resume(self) -> None:
        """The base's loop taking over again after a hold (from rest)."""
        self.loop[SPEED_INTEGRAL] = self.loop[YAW_RATE_INTEGRAL] = 0.0


class FixedMount(MujocoBase):
    """A fixed base: the arm's root placed at the base pose, nothing to drive."""

    loop_kind = FIXED

    def place(self, state: RobotState) -> None:
        x, y, th = state.base
        self.model.body_pos[self._base_id] = (x, y, 0.0)
        quat = (math.cos(th / 2), 0.0, 0.0, math.sin(th / 2))
        self.model.body_quat[self._base_id] = quat
        # its pose as the model has it, which the compiled loop reports
        self.params[:] = (x, y, 2.0 * math.atan2(quat[3], quat[0]))


class OmniServo(MujocoBase):
    """An omnidirectional base: a 50 kg body on planar joints whose velocity servo tracks γ_b,
    force- and torque-limited, so the arm's reactions push it (mecanum rollers not modelled)."""

    actuators = 3
    loop_kind = OMNI
    AXES = (("base_x", "slide", "1 0 0"), ("base_y", "slide", "0 1 0"),
            ("base_yaw", "hinge", "0 0 1"))  # fmt: skip

    def body(self, arm: str) -> str:
        joints = "".join(f'<joint name="{n}" type="{t}" axis="{a}"/>' for n, t, a in self.AXES)
        return f"""<body name="base" pos="0 0 0">{joints}
      <inertial pos="0 0 0.2" mass="{self.mass:.9g}" diaginertia="{self._inertia()}"/>
      {arm}
    </body>"""

    def actuator_xml(self) -> str:
        gains = (self.mass, self.mass, OMNI_YAW_INERTIA * self.inertia_scale)
        return "".join(
            f'<velocity joint="{name}" kv="{g * OMNI_SERVO_BANDWIDTH:.6g}" '
            f'forcerange="{-f} {f}" forcelimited="true"/>'
            for (name, _, _), g, f in zip(self.AXES, gains, OMNI_FORCE_LIMIT, strict=True)
        )

    def place(self, state: RobotState) -> None:
        self.data.qpos[:3] = state.base


class SkidSteerChassis(MujocoBase):
    """A differential-drive base: a rigid chassis on four wheels (a skid-steered Husky: 50 kg,
    0.512 m wheelbase, 0.555 m track, 0.165 m wheels) with ground contact and friction. Each
    tyre is laterally compliant (a damped spring between hub and contact, as a tyre's
    sidewall): on rigid wheels a skid-steered base judders at 30-60 Hz when it turns. The
    chassis runs its own loop, as the Husky does: a PI loop on the measured body velocity turns
    γ_b = (speed, yaw rate) into targets for velocity-servoed, torque-limited wheel motors."""

    actuators = 4
    height = WHEEL_RADIUS
    loop_kind = SKID_STEER

    def corners(self) -> tuple[tuple[str, float, float], ...]:
        """(name, x [m], side: +½ left, −½ right) of each wheel in the base frame."""
        half = 0.5 * WHEELBASE
        return (("fl", half, 0.5), ("rl", -half, 0.5), ("fr", half, -0.5), ("rr", -half, -0.5))

    def middle(self) -> float:
        """x of the chassis' middle in the base frame [m]."""
        return 0.0

    def steer_joint(self, wheel: str) -> str:
        """The MJCF steering joint of ``wheel``, if it steers."""
        return ""

    def body(self, arm: str) -> str:
        friction = WHEEL_FRICTION * self.friction_scale
        wheels = "".join(
            f'<body name="wheel_{name}" pos="{x:.4f} {side * TRACK:.4f} 0">'
            f"{self.steer_joint(name)}"
            f'<joint name="tyre_{name}" type="slide" axis="0 1 0" '
            f'stiffness="{TYRE_LATERAL_STIFFNESS}" damping="{TYRE_LATERAL_DAMPING}"/>'
            f'<joint name="wheel_{name}" type="hinge" axis="0 1 0" damping="0.05"/>'
            # the tyre touches the ground at one point: a sphere of the wheel's radius
            f'<geom type="sphere" size="{WHEEL_RADIUS}" mass="2.5" '
            f'friction="{friction:.4g} 0.005 0.0001" condim="3"/></body>'
            for name, x, side in self.corners()
        )
        length, width = self.robot.base.footprint
        middle = self.middle()
        return f"""<body name="base" pos="0 0 {WHEEL_RADIUS}">
      <freejoint/>
      <inertial pos="{middle} 0 0.05" mass="{self.mass:.9g}" diaginertia="{self._inertia()}"/>
      <geom type="box" size="{length / 2} {width / 2} {BASE_HEIGHT / 2}" pos="{middle} 0 0.1"
            contype="0" conaffinity="0" mass="0"/>
      {wheels}
      {arm}
    </body>"""

    def wheel_servos(self, wheels: tuple[str, ...]) -> str:
        return "".join(
            f'<velocity joint="wheel_{name}" kv="{WHEEL_SERVO_GAIN}" '
            f'forcerange="{-WHEEL_TORQUE_LIMIT} {WHEEL_TORQUE_LIMIT}" forcelimited="true"/>'
            for name in wheels
        )

    def actuator_xml(self) -> str:
        return self.wheel_servos(("fl", "rl", "fr", "rr"))

    def place(self, state: RobotState) -> None:
        x, y, th = state.base
        self.data.qpos[:3] = (x, y, WHEEL_RADIUS + 0.002)
        self.data.qpos[3:7] = (math.cos(th / 2), 0.0, 0.0, math.sin(th / 2))
        self.resume()  # the loop's PI integrals from zero
        self._pose = (float(x), float(y), float(th))

    def settle(self, hold_arm) -> None:
        import mujoco

        model, data = self.model, self.data
        for _ in range(int(SETTLE_S / model.opt.timestep)):
            hold_arm()
            self.hold()
            mujoco.mj_step(model, data)
        # settled on its tyres, the chassis has crept by µm and turned by tens of µrad: put it
        # back at the pose asked for, keeping the tilt its tyres give it
        x, y, th = self._pose
        turn = th - self.yaw()
        data.qvel[:] = 0.0
        data.qpos[:2] = (x, y)
        about_z = np.array([math.cos(turn / 2), 0.0, 0.0, math.sin(turn / 2)])
        mujoco.mju_mulQuat(data.qpos[3:7], about_z, data.qpos[3:7].copy())

    def yaw(self) -> float:
        """Heading of the chassis from its free joint's quaternion [rad], in (−π, π]."""
        w, qx, qy, qz = self.qpos[3:7].tolist()
        return math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))

    def body_velocity(self) -> tuple[float, float]:
        """Forward speed [m/s] and yaw rate [rad/s] of the chassis
        (:func:`chassis_velocity`)."""
        return chassis_velocity(self.qpos, self.qvel)


class AckermannChassis(SkidSteerChassis):
    """A car-like base on four tyred wheels: the rear pair driven by the same speed loop, the
    front pair steered by position servos to the Ackermann angles of the steering angle ψ that
    γ_s integrates to (ψ is the bicycle-equivalent angle of the two,
    tan ψ = 2 tan ψ_l tan ψ_r / (tan ψ_l + tan ψ_r)). The base's origin is the rear axle's
    middle, as in Σ(ψ) of base.py."""

    def corners(self) -> tuple[tuple[str, float, float], ...]:
        front = self.robot.base.wheelbase
        return (("fl", front, 0.5), ("rl", 0.0, 0.5), ("fr", front, -0.5), ("rr", 0.0, -0.5))

    def middle(self) -> float:
        return 0.5 * self.robot.base.wheelbase

    def steer_joint(self, wheel: str) -> str:
        if wheel[0] != "f":
            return ""
        # the inner wheel turns further than ψ: its angle at the limit
        limit = ackermann(self.robot.base.steering_limit, self.robot.base.wheelbase)[0]
        return (f'<joint name="steer_{wheel}" type="hinge" axis="0 0 1" '
                f'range="{-limit:.6f} {limit:.6f}" damping="1"/>')  # fmt: skip

    def actuator_xml(self) -> str:
        kp, kv = STEERING_SERVO
        return self.wheel_servos(("rl", "rr")) + "".join(
            f'<position joint="steer_{name}" kp="{kp}" kv="{kv}" '
            f'forcerange="{-STEERING_TORQUE_LIMIT} {STEERING_TORQUE_LIMIT}" forcelimited="true"/>'
            for name in ("fl", "fr")
        )

    loop_kind = ACKERMANN

    def bind(self, model, data) -> None:
        super().bind(model, data)
        self.steer[:] = [model.joint(f"steer_{s}").qposadr[0] for s in ("fl", "fr")]
        self.params[:2] = (self.robot.base.wheelbase, self.robot.base.steering_limit)

    def place(self, state: RobotState) -> None:
        super().place(state)
        psi = self.loop[STEERING_REFERENCE] = float(state.psi[0])
        self.data.qpos[self.steer] = ackermann(psi, self.robot.base.wheelbase)


#: the engine's class of each base kind, by the name of its :class:`BaseKind`
MUJOCO_BASES: dict[str, type[MujocoBase]] = {
    "diff-drive": SkidSteerChassis,
    "car-like": AckermannChassis,
    "omni": OmniServo,
    "fixed": FixedMount,
}


def ackermann(psi: float, wheelbase: float) -> tuple[float, float]:
    """(left, right) front wheel angles [rad] that turn about one point on the rear axle's
    line, for the bicycle-equivalent steering angle ψ [rad]."""
    t, k = math.tan(psi), 0.5 * TRACK / wheelbase
    if abs(k * t) >= 1.0:
        raise ConfigError(
            "steering_limit",
            abs(psi),
            f"with a {wheelbase} m wheelbase it turns the inner "
            f"wheel past 90° on the MuJoCo base ({TRACK} m track); keep tan ψ < {1.0 / k:.3g}",
            f"{np.degrees(abs(psi)):.4g}°",
        )
    return ackermann_angles(psi, wheelbase)


# ---- each kind's loop, compiled ------------------------------------------------------------
# A MuJoCo step's worth of a base's loop costs a few µs from Python, two or more times a
# control period; compiled, the period's steps and loops run in one call (:func:`run_period`).
# numba cannot dispatch on a class, so each kind's loop is a branch on the kind's code below
# (its class's ``loop_kind``); what each keeps is in its :class:`Engine` record.


@structref.register
class EngineType(StructType):
    pass


class Engine(structref.StructRefProxy):
    """What a base's compiled loop reads and writes, one pointer for the compiled calls: the
    kind's code; ``mj_step``'s, the model's and the data's ``addresses``
    (:func:`~pathfollow.sim.mujoco_native.step_addresses`, zeros where not found); views of MuJoCo's
    ``qpos``, ``qvel``, ``ctrl`` and its count of bad-acceleration warnings (``warnings``, of
    one element: MuJoCo resets its data when it warns); the loop's state
    (``loop``), the kind's constants (``params``: a car's wheelbase [m] and steering limit
    [rad]; a fixed mount's pose x, y [m], θ [rad]) and its steering joints' qpos indices
    (``steer``); the arm's qpos and qvel indices and its first actuator; the tilt past which
    the base has tipped over [rad]; and views of the state X's q, q̇, base pose and ψ that
    :func:`read_state` fills."""


_ENGINE_FIELDS = ["kind", "addresses", "qpos", "qvel", "ctrl", "warnings", "loop", "params",
                  "steer", "arm_q", "arm_v", "first_arm", "tip_over", "x_q", "x_dq", "x_base",
                  "x_psi"]  # fmt: skip
structref.define_proxy(Engine, EngineType, _ENGINE_FIELDS)


@nb.njit(cache=True, error_model="numpy")
def new_engine(kind, addresses, qpos, qvel, ctrl, warnings, loop, params, steer, arm_q, arm_v,
               first_arm, tip_over, x_q, x_dq, x_base, x_psi):  # fmt: skip
    return Engine(kind, addresses, qpos, qvel, ctrl, warnings, loop, params, steer, arm_q, arm_v,
                  first_arm, tip_over, x_q, x_dq, x_base, x_psi)  # fmt: skip


@nb.njit(cache=True, error_model="numpy")
def chassis_velocity(qpos, qvel):
    """Forward speed [m/s] and yaw rate [rad/s] of a chassis on a free joint: its world
    velocity along the heading (the heading's cos and sin straight from the quaternion)."""
    w, qx, qy, qz = qpos[3], qpos[4], qpos[5], qpos[6]
    hx, hy = 1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (w * qz + qx * qy)
    return (hx * qvel[0] + hy * qvel[1]) / math.sqrt(hx * hx + hy * hy), qvel[5]


@nb.njit(cache=True, error_model="numpy")
def _speed_loop(reference, measured, loop, axis, step):
    """One PI loop of the chassis: the command for ``reference`` [m/s or rad/s]."""
    error = reference - measured
    loop[axis] += error * step
    return reference + LOOP_GAINS[0] * error + LOOP_GAINS[1] * loop[axis]


@nb.njit(cache=True, error_model="numpy")
def ackermann_angles(psi, wheelbase):
    """(left, right) front wheel angles [rad] for ψ [rad], as :func:`ackermann` gives them
    without its check (the loop's ψ is within the steering limit, checked where it is set)."""
    t, k = math.tan(psi), 0.5 * TRACK / wheelbase
    return math.atan(t / (1.0 - k * t)), math.atan(t / (1.0 + k * t))


@nb.njit(cache=True, error_model="numpy")
def drive(e, held, gamma_b, gamma_s, step):
    """The base's own loop for one MuJoCo step of ``step`` [s]: γ_b, γ_s into its actuator
    commands, or, ``held``, its servos at zero speed (a car's steering at its angle). False
    when a command is absurd (a diverged run)."""
    ctrl, loop = e.ctrl, e.loop
    if e.kind == OMNI:  # a velocity servo on the world-frame targets
        if held:
            ctrl[0] = ctrl[1] = ctrl[2] = 0.0
            return True
        th = e.qpos[2]
        c, s = math.cos(th), math.sin(th)
        ctrl[0] = c * gamma_b[0] - s * gamma_b[1]
        ctrl[1] = s * gamma_b[0] + c * gamma_b[1]
        ctrl[2] = gamma_b[2]
        return True
    if e.kind == SKID_STEER:  # PI on speed and yaw rate → the wheel servos' targets
        if held:
            ctrl[0] = ctrl[1] = ctrl[2] = ctrl[3] = 0.0
            return True
        speed, yaw_rate = chassis_velocity(e.qpos, e.qvel)
        forward = _speed_loop(gamma_b[0], speed, loop, SPEED_INTEGRAL, step)
        turn = _speed_loop(gamma_b[1], yaw_rate, loop, YAW_RATE_INTEGRAL, step)
        left = (forward - 0.5 * TRACK * turn) / WHEEL_RADIUS
        right = (forward + 0.5 * TRACK * turn) / WHEEL_RADIUS
        if not (abs(left) < LARGEST_COMMAND and abs(right) < LARGEST_COMMAND):
            return False
        ctrl[0] = ctrl[1] = left
        ctrl[2] = ctrl[3] = right
        return True
    if e.kind == ACKERMANN:  # PI on speed → the rear wheels; the front ones to ψ's angles
        wheelbase, limit = e.params[0], e.params[1]
        if held:
            ctrl[0] = ctrl[1] = 0.0
            ctrl[2], ctrl[3] = ackermann_angles(loop[STEERING_REFERENCE], wheelbase)
            return True
        psi = min(max(loop[STEERING_REFERENCE] + gamma_s[0] * step, -limit), limit)
        loop[STEERING_REFERENCE] = psi
        speed = chassis_velocity(e.qpos, e.qvel)[0]
        command = _speed_loop(gamma_b[0], speed, loop, SPEED_INTEGRAL, step)
        if not abs(command) < LARGEST_COMMAND:
            return False
        # an electronic differential: in a turn the inner rear wheel rolls slower than the
        # outer one (at one speed the axle scrubs: at ψ = 0.2 the car turned 12 % less than
        # v tan ψ / L, and the end-effector ran 2 % slow)
        spread = 0.5 * TRACK * math.tan(psi) / wheelbase
        ctrl[0] = (1.0 - spread) * command / WHEEL_RADIUS
        ctrl[1] = (1.0 + spread) * command / WHEEL_RADIUS
        ctrl[2], ctrl[3] = ackermann_angles(psi, wheelbase)
    return True


@nb.njit(cache=True, error_model="numpy")
def command(e, u_m, gamma_b, gamma_s):
    """The arm's motors to u_m; False (and nothing set) when any input is NaN or absurd."""
    for inputs in (u_m, gamma_b, gamma_s):
        for v in inputs:
            if not abs(v) < LARGEST_COMMAND:
                return False
    for j in range(u_m.shape[0]):
        e.ctrl[e.first_arm + j] = u_m[j]
    return True


@nb.njit(cache=True, error_model="numpy")
def read_state(e):
    """X's q, q̇, base pose (x_b, y_b, θ) and ψ from the engine, into ``e``'s views of X;
    RAN, or TIPPED when a chassis has tilted past ``e.tip_over``."""
    qpos, kind = e.qpos, e.kind
    for j in range(e.arm_q.shape[0]):
        e.x_q[j] = qpos[e.arm_q[j]]
        e.x_dq[j] = e.qvel[e.arm_v[j]]
    pose = e.x_base
    if kind == FIXED:
        pose[0], pose[1], pose[2] = e.params[0], e.params[1], e.params[2]
    elif kind == OMNI:
        pose[0], pose[1], pose[2] = qpos[0], qpos[1], qpos[2]
    else:  # a chassis on a free joint: its yaw from the quaternion
        w, qx, qy, qz = qpos[3], qpos[4], qpos[5], qpos[6]
        pose[0], pose[1] = qpos[0], qpos[1]
        pose[2] = math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        if kind == ACKERMANN:  # ψ from the front wheels' angles (the inverse of ackermann)
            tl, tr = math.tan(qpos[e.steer[0]]), math.tan(qpos[e.steer[1]])
            product, total = tl * tr, tl + tr
            e.x_psi[0] = math.atan(2.0 * product / total) if product > 1e-12 else 0.5 * total
        # the chassis' angle from upright: between its z axis and the world's,
        # cos = 1 − 2 (q_x² + q_y²)
        if math.acos(min(1.0, max(-1.0, 1.0 - 2.0 * (qx * qx + qy * qy)))) > e.tip_over:
            return TIPPED
    return RAN


@nb.njit(cache=True, error_model="numpy")
def run_period(e, steps, step, held, u_m, gamma_b, gamma_s):
    """One control period on MuJoCo: the arm's motors to u_m, then ``steps`` MuJoCo steps of
    ``step`` [s], each after the base's loop (:func:`drive`), then X (:func:`read_state`).
    RAN, ABSURD (an input or a command: nothing stepped after it), UNSTABLE (MuJoCo's
    bad-acceleration warning: it has reset its data) or TIPPED."""
    if not command(e, u_m, gamma_b, gamma_s):
        return ABSURD
    for _ in range(steps):
        if not drive(e, held, gamma_b, gamma_s, step):
            return ABSURD
        call_mj_step(e.addresses)
        if e.warnings[0] != 0:
            return UNSTABLE
    return read_state(e)
