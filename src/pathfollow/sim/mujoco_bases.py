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

import numpy as np

from ..errors import ConfigError
from ..robot.model import MobileManipulator, RobotState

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
STEERING_SERVO = (200.0, 10.0)  # car-like steering position servo [N·m/rad, N·m·s/rad]
STEERING_TORQUE_LIMIT = 50.0  # [N·m]
SETTLE_S = 0.2  # [s] how long a wheeled chassis settles on its tyres at reset
#: a chassis tilted further than this from upright [deg] has tipped over (its tyres give it
#: about 1° in a run; standing still, a 0.555 m track with the centre of mass 0.3 m up tips
#: at about 43°, an estimate)
TIP_OVER_DEG = 30.0
LARGEST_COMMAND = 1e6  # any input or actuator command at least this large means a diverged run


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

    def __init__(self, robot: MobileManipulator, friction_scale: float = 1.0):
        self.robot = robot
        self.friction_scale = friction_scale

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
        # view (0.1-0.2 µs), and the loop reads them a few times a MuJoCo step
        self.qpos, self.qvel, self.ctrl = data.qpos, data.qvel, data.ctrl
        self._base_id = model.body("base").id

    def place(self, state: RobotState) -> None:
        """Put the base at ``state``'s pose, at rest (after ``mj_resetData``)."""

    def settle(self, hold_arm) -> None:
        """Let the base come to rest on the ground; ``hold_arm()`` puts the arm back at its
        reset posture before each step."""

    def pose(self) -> tuple[float, float, float]:
        """(x_b, y_b, θ) [m, m, rad] of the base as the engine has it."""
        raise NotImplementedError

    def steering(self) -> tuple[float, ...]:
        """ψ [rad] as the engine has it (empty for a base that does not steer)."""
        return ()

    def tilt(self) -> float:
        """The base body's angle from upright [rad]: 0 for a base that cannot tilt."""
        return 0.0

    def drive(self, gamma_b: list[float], gamma_s: list[float], step: float) -> bool:
        """The base's own loop, once per MuJoCo step of ``step`` [s]: turn the controller's
        γ_b and γ_s into actuator commands. False when a command is absurd (a diverged run)."""
        return True

    def hold(self) -> None:
        """The base's commands while it is held (settling, or a held-wheels disturbance):
        its servos at zero speed."""
        self.ctrl[: self.actuators] = 0.0

    def resume(self) -> None:
        """The base's loop taking over again after a hold (from rest)."""


class FixedMount(MujocoBase):
    """A fixed base: the arm's root placed at the base pose, nothing to drive."""

    def place(self, state: RobotState) -> None:
        x, y, th = state.base
        self.model.body_pos[self._base_id] = (x, y, 0.0)
        self.model.body_quat[self._base_id] = (math.cos(th / 2), 0.0, 0.0, math.sin(th / 2))

    def pose(self) -> tuple[float, float, float]:
        pos, quat = self.model.body_pos[self._base_id], self.model.body_quat[self._base_id]
        return float(pos[0]), float(pos[1]), 2.0 * math.atan2(quat[3], quat[0])


class OmniServo(MujocoBase):
    """An omnidirectional base: a 50 kg body on planar joints whose velocity servo tracks γ_b,
    force- and torque-limited, so the arm's reactions push it (mecanum rollers not modelled)."""

    actuators = 3
    AXES = (("base_x", "slide", "1 0 0"), ("base_y", "slide", "0 1 0"),
            ("base_yaw", "hinge", "0 0 1"))  # fmt: skip

    def body(self, arm: str) -> str:
        joints = "".join(f'<joint name="{n}" type="{t}" axis="{a}"/>' for n, t, a in self.AXES)
        return f"""<body name="base" pos="0 0 0">{joints}
      <inertial pos="0 0 0.2" mass="{BASE_MASS}" diaginertia="2.2 4.5 {OMNI_YAW_INERTIA}"/>
      {arm}
    </body>"""

    def actuator_xml(self) -> str:
        gains = (BASE_MASS, BASE_MASS, OMNI_YAW_INERTIA)
        return "".join(
            f'<velocity joint="{name}" kv="{g * OMNI_SERVO_BANDWIDTH:.6g}" '
            f'forcerange="{-f} {f}" forcelimited="true"/>'
            for (name, _, _), g, f in zip(self.AXES, gains, OMNI_FORCE_LIMIT, strict=True)
        )

    def place(self, state: RobotState) -> None:
        self.data.qpos[:3] = state.base

    def pose(self) -> tuple[float, float, float]:
        x, y, th = self.qpos[:3].tolist()
        return x, y, th

    def drive(self, gamma_b: list[float], gamma_s: list[float], step: float) -> bool:
        th = self.qpos.item(2)
        c, s = math.cos(th), math.sin(th)
        vx, vy, w = gamma_b
        self.ctrl[:3] = (c * vx - s * vy, s * vx + c * vy, w)  # world-frame targets
        return True


class SkidSteerChassis(MujocoBase):
    """A differential-drive base: a rigid chassis on four wheels (a skid-steered Husky: 50 kg,
    0.512 m wheelbase, 0.555 m track, 0.165 m wheels) with ground contact and friction. Each
    tyre is laterally compliant (a damped spring between hub and contact, as a tyre's
    sidewall): on rigid wheels a skid-steered base judders at 30-60 Hz when it turns. The
    chassis runs its own loop, as the Husky does: a PI loop on the measured body velocity turns
    γ_b = (speed, yaw rate) into targets for velocity-servoed, torque-limited wheel motors."""

    actuators = 4
    height = WHEEL_RADIUS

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
      <inertial pos="{middle} 0 0.05" mass="{BASE_MASS}" diaginertia="2.2 4.5 5.5"/>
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
        self._integral = [0.0, 0.0]  # the loop's PI integrals (speed, yaw rate)
        self._pose = (float(x), float(y), float(th))

    def hold(self) -> None:
        """The base's commands while it settles or is held: wheels at rest."""
        self.data.ctrl[: self.actuators] = 0.0

    def resume(self) -> None:
        self._integral = [0.0, 0.0]  # the loop starts again from rest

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

    def pose(self) -> tuple[float, float, float]:
        x, y, _, w, qx, qy, qz = self.qpos[:7].tolist()
        return x, y, math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))

    def tilt(self) -> float:
        """The chassis' angle from upright [rad], from its free joint's quaternion: the angle
        between its z axis and the world's, cos = 1 − 2 (q_x² + q_y²)."""
        _, qx, qy, _ = self.qpos[3:7].tolist()
        return math.acos(min(1.0, max(-1.0, 1.0 - 2.0 * (qx * qx + qy * qy))))

    def yaw(self) -> float:
        """Heading of the chassis from its free joint's quaternion [rad], in (−π, π]."""
        w, qx, qy, qz = self.qpos[3:7].tolist()
        return math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))

    def body_velocity(self) -> tuple[float, float]:
        """Forward speed [m/s] and yaw rate [rad/s] of the chassis: the free joint's world
        velocity along the heading (the heading's cos and sin straight from the quaternion)."""
        w, qx, qy, qz = self.qpos[3:7].tolist()
        vx, vy, _, _, _, wz = self.qvel[:6].tolist()
        hx, hy = 1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (w * qz + qx * qy)
        return (hx * vx + hy * vy) / math.sqrt(hx * hx + hy * hy), wz

    def speed_loop(self, reference: float, measured: float, axis: int, step: float) -> float:
        """One PI loop of the chassis: the command for ``reference`` [m/s or rad/s]."""
        error = reference - measured
        self._integral[axis] += error * step
        return reference + LOOP_GAINS[0] * error + LOOP_GAINS[1] * self._integral[axis]

    def drive(self, gamma_b: list[float], gamma_s: list[float], step: float) -> bool:
        speed, yaw_rate = self.body_velocity()
        forward = self.speed_loop(gamma_b[0], speed, 0, step)
        turn = self.speed_loop(gamma_b[1], yaw_rate, 1, step)
        left = (forward - 0.5 * TRACK * turn) / WHEEL_RADIUS
        right = (forward + 0.5 * TRACK * turn) / WHEEL_RADIUS
        if not (abs(left) < LARGEST_COMMAND and abs(right) < LARGEST_COMMAND):
            return False
        ctrl = self.ctrl  # (element by element: cheaper than a slice from a tuple)
        ctrl[0] = ctrl[1] = left
        ctrl[2] = ctrl[3] = right
        return True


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

    def bind(self, model, data) -> None:
        super().bind(model, data)
        self._steer_q = np.array([model.joint(f"steer_{s}").qposadr[0] for s in ("fl", "fr")])

    def place(self, state: RobotState) -> None:
        super().place(state)
        self._psi_ref = float(state.psi[0])
        self.data.qpos[self._steer_q] = ackermann(self._psi_ref, self.robot.base.wheelbase)

    def hold(self) -> None:
        super().hold()
        self.data.ctrl[2:4] = ackermann(self._psi_ref, self.robot.base.wheelbase)

    def steering(self) -> tuple[float, ...]:
        """ψ from the measured front wheel angles (the inverse of :func:`ackermann`)."""
        tl, tr = np.tan(self.data.qpos[self._steer_q]).tolist()
        return (math.atan(2.0 * tl * tr / (tl + tr)) if tl * tr > 1e-12 else 0.5 * (tl + tr),)

    def drive(self, gamma_b: list[float], gamma_s: list[float], step: float) -> bool:
        base = self.robot.base
        limit = base.steering_limit
        self._psi_ref = min(max(self._psi_ref + gamma_s[0] * step, -limit), limit)
        speed, _ = self.body_velocity()
        command = self.speed_loop(gamma_b[0], speed, 0, step)
        if not abs(command) < LARGEST_COMMAND:
            return False
        # an electronic differential: in a turn the inner rear wheel rolls slower than the
        # outer one (at one speed the axle scrubs: at ψ = 0.2 the car turned 12 % less than
        # v tan ψ / L, and the end-effector ran 2 % slow)
        spread = 0.5 * TRACK * math.tan(self._psi_ref) / base.wheelbase
        rear_left = (1.0 - spread) * command / WHEEL_RADIUS
        self.data.ctrl[:2] = (rear_left, (1.0 + spread) * command / WHEEL_RADIUS)
        self.data.ctrl[2:4] = ackermann(self._psi_ref, base.wheelbase)
        return True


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
    t, k = np.tan(psi), 0.5 * TRACK / wheelbase
    if abs(k * t) >= 1.0:
        raise ConfigError(
            "steering_limit",
            abs(psi),
            f"with a {wheelbase} m wheelbase it turns the inner "
            f"wheel past 90° on the MuJoCo base ({TRACK} m track); keep tan ψ < {1.0 / k:.3g}",
            f"{np.degrees(abs(psi)):.4g}°",
        )
    return float(np.arctan(t / (1.0 - k * t))), float(np.arctan(t / (1.0 + k * t)))
