"""An independent physics plant: MuJoCo simulating the robot, wheeled bases on real wheels.

The controller keeps its nominal model; this plant is built from the same arm description but
integrated by MuJoCo, with what the nominal model leaves out:

* the base is a rigid body on four wheels with ground contact and friction (a skid-steered
  Husky: 50 kg, 0.512 m wheelbase, 0.555 m track, 0.165 m wheels), not a kinematic unicycle;
  each tyre is laterally compliant (a damped spring between hub and contact, as a pneumatic
  tyre's sidewall): with rigid wheels a skid-steered base judders at 30-60 Hz when it turns,
  which no tyre does (docs/realistic.md);
* the base runs its own low-level loop, as the Husky does: γ_b = (speed, yaw rate) is a
  command that a PI loop on the measured body velocity turns into wheel-speed targets for
  velocity-servoed wheel motors (torque-limited);
* the arm's motors are MuJoCo actuators: torque = A u_m − D q̇ (the same DC-motor model, with
  the rotor inertia as joint armature) for the paper's arm, or torque for torque arms;
* settable model error: link masses and inertias (``mass_scale``, ``inertia_scale``) and
  the wheels' friction (``friction_scale``).

That is the paper's experiment, a differential-drive base. An omnidirectional
base is a 50 kg body on planar joints (x, y, yaw) whose own velocity servo tracks γ_b, force-
and torque-limited, so the arm's reactions push it (mecanum rollers are not modelled); a fixed
base holds the arm's root still. A car-like base runs on four tyred wheels too: the rear pair
driven by the same speed loop, the front pair steered by position servos to the Ackermann angles
of the steering angle ψ the controller's γ_s integrates to (ψ is the bicycle-equivalent angle
of the two, tan ψ = 2 tan ψ_l tan ψ_r / (tan ψ_l + tan ψ_r)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..robot.model import MobileManipulator, RobotState

WHEEL_RADIUS = 0.165  # [m]
WHEELBASE = 0.512  # front to rear axle [m]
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
BASE_ACTUATORS = {"diff-drive": 4, "car-like": 4, "omni": 3, "fixed": 0}
LARGEST_COMMAND = 1e6  # any input or actuator command at least this large means a diverged run
SETTLE_TIMESTEP = 0.0005  # [s] the largest step of the settling at reset
#: [s] the longest MuJoCo step that resolves the tyres and the wheel servos: on
#: experiment-90-mujoco at 100 Hz, 0.5 / 1 / 2 / 3 ms steps give 2.0 / 2.1 / 7.9 / 31 mm
#: cross-track and 1.0 / 1.1 / 47 / 50 mm/s speed error: past 1 ms the physics is wrong
MAX_TIMESTEP = 0.001


@dataclass(frozen=True)
class PlantConfig:
    """Where the plant differs from the controller's model (1 = no difference).

    Attributes:
        mass_scale: factor on the arm's link masses (and rotational inertias).
        inertia_scale: a further factor on their rotational inertias.
        friction_scale: factor on the wheel-ground friction (MuJoCo plant only).
        timestep: the longest MuJoCo step [s], at most :data:`MAX_TIMESTEP`; each held
            period is split into equal steps no longer than this.
    """

    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    friction_scale: float = 1.0
    timestep: float = 0.0005

    def __post_init__(self) -> None:
        for name in ("mass_scale", "inertia_scale", "friction_scale", "timestep"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(name, value, "expected a positive number", repr(value))
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(name, value, "expected a positive number", repr(value))
        check_timestep(self.timestep)


def check_timestep(timestep: float) -> None:
    """Refuse a MuJoCo step longer than :data:`MAX_TIMESTEP` (a :class:`ConfigError`)."""
    if timestep > MAX_TIMESTEP:
        raise ConfigError(
            "timestep",
            timestep,
            f"expected at most {MAX_TIMESTEP:g} s (a longer MuJoCo step "
            "does not resolve the tyres and the wheel servos: at 2 ms the speed error is 47 mm/s"
            " instead of 1 mm/s)",
            repr(timestep),
        )


class MujocoPlant:
    """The robot in MuJoCo; ``reset`` places it, ``advance`` holds the inputs for dt."""

    def __init__(self, robot: MobileManipulator, config: PlantConfig | None = None):
        import mujoco

        self.kind = robot.base.kind
        self._mj = mujoco
        self.robot = robot
        self.layout = robot.state_layout
        self.config = config or PlantConfig()
        self.n = robot.n
        try:
            self.model = mujoco.MjModel.from_xml_string(mjcf(robot, self.config))
        except ValueError as err:  # MuJoCo's compiler refused the model
            reason = " ".join(str(err).split())
            raise ConfigError(
                "engine", "mujoco", f"MuJoCo cannot build this robot: {reason}"
            ) from None
        self.data = mujoco.MjData(self.model)
        names = robot.arm.joint_names
        self._arm_q = _as_slice(np.array([self.model.joint(j).qposadr[0] for j in names]))
        self._arm_v = _as_slice(np.array([self.model.joint(j).dofadr[0] for j in names]))
        self._integral = [0.0, 0.0]  # the base loop's PI integrals (speed, yaw rate)
        self._nb = BASE_ACTUATORS[self.kind]
        self._psi_ref = 0.0
        if self.kind == "car-like":
            self._steer_q = np.array([self.model.joint(f"steer_{side}").qposadr[0]
                                      for side in ("fl", "fr")])  # fmt: skip
        self._base_id = self.model.body("base").id
        self._tool_id = self.model.site("tool").id
        self._held_dt, self._held_steps = 0.0, 1
        self.failure: str | None = None  # why the run diverged, when MuJoCo says so

    def reset(self, state: RobotState) -> np.ndarray:
        """Place the robot at ``state`` (base on the ground, at rest), return the state."""
        mj, d = self._mj, self.data
        mj.mj_resetData(self.model, d)
        self.failure = None
        # settle at a step that is stable whatever the configured one; advance() sets its own
        self.model.opt.timestep = min(self.config.timestep, SETTLE_TIMESTEP)
        self._held_dt = 0.0
        x, y, th = state.base
        d.qpos[self._arm_q] = state.q
        d.qvel[self._arm_v] = state.dq
        if self.kind == "fixed":
            self.model.body_pos[self._base_id] = (x, y, 0.0)
            self.model.body_quat[self._base_id] = (np.cos(th / 2), 0.0, 0.0, np.sin(th / 2))
        elif self.kind == "omni":
            d.qpos[:3] = (x, y, th)
        if not self.robot.base.spec.wheeled:
            mj.mj_forward(self.model, d)
            return self.state()
        d.qpos[:3] = (x, y, WHEEL_RADIUS + 0.002)
        d.qpos[3:7] = (np.cos(th / 2), 0.0, 0.0, np.sin(th / 2))
        self._integral = [0.0, 0.0]
        if self.kind == "car-like":
            self._psi_ref = float(state.psi[0])
            d.qpos[self._steer_q] = ackermann(self._psi_ref, self.robot.base.wheelbase)
        mj.mj_forward(self.model, d)
        # let the chassis settle on its wheels, arm held by its motors at rest
        for _ in range(int(0.2 / self.model.opt.timestep)):
            d.qpos[self._arm_q] = state.q
            d.qvel[self._arm_v] = 0.0
            d.ctrl[:] = 0.0
            if self.kind == "car-like":
                d.ctrl[2:4] = ackermann(self._psi_ref, self.robot.base.wheelbase)
            mj.mj_step(self.model, d)
        d.qvel[:] = 0.0
        d.qpos[:2] = (x, y)
        return self.state()

    def state(self) -> np.ndarray:
        """X = (q, q̇, x_b, y_b, θ, ψ) (:class:`pathfollow.robot.model.StateLayout`; ψ for a
        car-like base only)."""
        d, lay = self.data, self.layout
        X = np.empty(lay.size)
        X[lay.q] = d.qpos[self._arm_q]
        X[lay.dq] = d.qvel[self._arm_v]
        if self.kind == "omni":
            X[lay.base] = d.qpos[:3]
        elif self.kind == "fixed":
            pos, quat = self.model.body_pos[self._base_id], self.model.body_quat[self._base_id]
            X[lay.base] = (pos[0], pos[1], 2.0 * math.atan2(quat[3], quat[0]))
        else:
            X[lay.base] = (d.qpos[0], d.qpos[1], self._yaw())
            if self.kind == "car-like":
                X[lay.psi] = self._bicycle_angle()
        return X

    def tool_position(self) -> np.ndarray:
        """The engine's own tool site, in the world [m]."""
        return np.array(self.data.site_xpos[self._tool_id])

    def body_velocity(self) -> tuple[float, float]:
        """Forward speed [m/s] and yaw rate [rad/s] of the chassis (wheeled bases)."""
        yaw = self._yaw()
        vx, vy, _, _, _, wz = self.data.qvel[:6].tolist()
        return math.cos(yaw) * vx + math.sin(yaw) * vy, wz

    def _yaw(self) -> float:
        """Heading of a wheeled chassis from its free joint's quaternion [rad], in (−π, π]."""
        w, qx, qy, qz = self.data.qpos[3:7].tolist()
        return math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))

    def advance(self, dt: float, u_m, gamma_b, gamma_s) -> np.ndarray:
        """Hold u_m on the arm's motors and γ_b on the base's low-level loop for dt [s]; a
        state of NaN once the run has diverged (MuJoCo is never handed an absurd command)."""
        mj, m, d = self._mj, self.model, self.data
        steps = self._substeps(dt)
        gamma, steer = np.asarray(gamma_b).tolist(), np.asarray(gamma_s).tolist()
        inputs = (*np.asarray(u_m).tolist(), *gamma, *steer)
        if not all(map(LARGEST_COMMAND.__gt__, map(abs, inputs))):  # NaN or absurd
            return np.full(self.layout.size, np.nan)
        d.ctrl[self._nb : self._nb + self.n] = u_m
        warning = d.warning[mj.mjtWarning.mjWARN_BADQACC]
        step = m.opt.timestep
        for _ in range(steps):
            if not self._drive_base(gamma, steer, step):
                return np.full(self.layout.size, np.nan)
            mj.mj_step(m, d)
            if warning.number:  # MuJoCo would reset the model
                self.failure = (f"MuJoCo's simulation became unstable (bad accelerations) at "
                                f"t = {d.time:.3f} s with a {step:g} s step; a smaller "
                                "plant.timestep may help")  # fmt: skip
                return np.full(self.layout.size, np.nan)
        return self.state()

    def _substeps(self, dt: float) -> int:
        """MuJoCo steps per hold of ``dt`` [s]: as few as keep each step at most
        ``config.timestep``, each of exactly dt / steps, so that simulated time is the
        clock's whatever the two are."""
        if dt != self._held_dt:
            steps = max(1, math.ceil(dt / self.config.timestep - 1e-9))
            self.model.opt.timestep = dt / steps
            self._held_dt, self._held_steps = dt, steps
        return self._held_steps

    def _bicycle_angle(self) -> float:
        """ψ from the measured front wheel angles (the inverse of :func:`ackermann`)."""
        tl, tr = np.tan(self.data.qpos[self._steer_q]).tolist()
        return math.atan(2.0 * tl * tr / (tl + tr)) if tl * tr > 1e-12 else 0.5 * (tl + tr)

    def _drive_base(self, gamma_b: list[float], gamma_s: list[float], step: float) -> bool:
        """The base's own loop, once per MuJoCo step: wheel-speed targets from a PI loop on
        the body velocity (diff-drive; car-like, with the steering angle γ_s integrates to),
        or the servo's world-frame targets (omni). False when a command is absurd (a run
        gone unstable)."""
        d, kp, ki = self.data, LOOP_GAINS[0], LOOP_GAINS[1]
        if self.kind == "car-like":
            limit = self.robot.base.steering_limit
            self._psi_ref = min(max(self._psi_ref + gamma_s[0] * step, -limit), limit)
            speed, _ = self.body_velocity()
            error = gamma_b[0] - speed
            self._integral[0] += error * step
            command = gamma_b[0] + kp * error + ki * self._integral[0]
            if not abs(command) < LARGEST_COMMAND:
                return False
            d.ctrl[:2] = command / WHEEL_RADIUS
            d.ctrl[2:4] = ackermann(self._psi_ref, self.robot.base.wheelbase)
        elif self.kind == "diff-drive":
            speed, yaw_rate = self.body_velocity()
            integral = self._integral
            e0, e1 = gamma_b[0] - speed, gamma_b[1] - yaw_rate
            integral[0] += e0 * step
            integral[1] += e1 * step
            c0 = gamma_b[0] + kp * e0 + ki * integral[0]
            c1 = gamma_b[1] + kp * e1 + ki * integral[1]
            left = (c0 - 0.5 * TRACK * c1) / WHEEL_RADIUS
            right = (c0 + 0.5 * TRACK * c1) / WHEEL_RADIUS
            if not (abs(left) < LARGEST_COMMAND and abs(right) < LARGEST_COMMAND):
                return False
            d.ctrl[:4] = (left, left, right, right)
        elif self.kind == "omni":
            yaw = float(d.qpos[2])
            c, s = math.cos(yaw), math.sin(yaw)
            vx, vy, w = gamma_b
            d.ctrl[:3] = (c * vx - s * vy, s * vx + c * vy, w)
        return True


def _as_slice(index: np.ndarray) -> np.ndarray | slice:
    """Consecutive indices as a slice (a view, no gather), others as they are."""
    if len(index) and np.array_equal(index, np.arange(index[0], index[0] + len(index))):
        return slice(int(index[0]), int(index[0]) + len(index))
    return index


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


def mjcf(robot: MobileManipulator, config: PlantConfig) -> str:
    """The MJCF of the robot: the base (chassis on four wheels, planar body or none) and the
    arm from its Pinocchio model."""
    import pinocchio as pin

    arm = robot.arm
    model = arm.model
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    mount = robot.mount
    fs = config.friction_scale
    kind = robot.base.kind
    root = (mount.x, mount.y, mount.z - (WHEEL_RADIUS if kind == "diff-drive" else 0.0))
    body = [f'<body name="arm_root" pos="{_v(root)}" euler="0 0 {mount.yaw:.6f}">']
    depth = 1
    for i in range(1, model.njoints):
        if model.parents[i] != i - 1:
            raise ConfigError("engine", "mujoco", "the MuJoCo plant needs a serial arm")
        placement = model.jointPlacements[i]
        quat = pin.Quaternion(placement.rotation)
        inertia = model.inertias[i]
        rot = inertia.inertia * config.mass_scale * config.inertia_scale
        S = np.array(data.joints[i].S).ravel()
        prismatic = arm.prismatic[i - 1]
        axis = S[:3] if prismatic else S[3:]
        joint = "slide" if prismatic else "hinge"
        lo, hi = arm.lower[i - 1], arm.upper[i - 1]
        body.append(
            f'<body name="{model.names[i]}_link" pos="{_v(placement.translation)}" '
            f'quat="{quat.w:.9f} {quat.x:.9f} {quat.y:.9f} {quat.z:.9f}">'
            f'<joint name="{model.names[i]}" type="{joint}" axis="{_v(axis)}" '
            f'range="{lo:.6f} {hi:.6f}" limited="true" armature="{model.armature[i - 1]:.6g}"/>'
            f'<inertial pos="{_v(inertia.lever)}" mass="{inertia.mass * config.mass_scale:.6g}" '
            f'fullinertia="{rot[0, 0]:.6g} {rot[1, 1]:.6g} {rot[2, 2]:.6g} {rot[0, 1]:.6g} '
            f'{rot[0, 2]:.6g} {rot[1, 2]:.6g}"/>'
        )
        depth += 1
    tool = model.frames[arm.frame_id].placement.translation
    body.append(f'<site name="tool" pos="{_v(tool)}" size="0.01"/>')
    body.append("</body>" * depth)
    wheels = []
    if kind == "car-like":  # the base's origin is the rear axle's middle (Σ of base.py)
        front = robot.base.wheelbase
        corners = (("fl", front, 0.5), ("rl", 0.0, 0.5), ("fr", front, -0.5), ("rr", 0.0, -0.5))
    else:
        corners = (("fl", 0.5 * WHEELBASE, 0.5), ("rl", -0.5 * WHEELBASE, 0.5),
                   ("fr", 0.5 * WHEELBASE, -0.5), ("rr", -0.5 * WHEELBASE, -0.5))  # fmt: skip
    limit = 0.0
    if kind == "car-like":  # the inner wheel turns further than ψ: its angle at the limit
        limit = ackermann(robot.base.steering_limit, robot.base.wheelbase)[0]
    for name, x, y in corners:
        steer = ""
        if kind == "car-like" and name[0] == "f":
            steer = (f'<joint name="steer_{name}" type="hinge" axis="0 0 1" '
                     f'range="{-limit:.6f} {limit:.6f}" damping="1"/>')  # fmt: skip
        wheels.append(
            f'<body name="wheel_{name}" pos="{x:.4f} {y * TRACK:.4f} 0">{steer}'
            f'<joint name="tyre_{name}" type="slide" axis="0 1 0" '
            f'stiffness="{TYRE_LATERAL_STIFFNESS}" damping="{TYRE_LATERAL_DAMPING}"/>'
            f'<joint name="wheel_{name}" type="hinge" axis="0 1 0" damping="0.05"/>'
            # the tyre touches the ground at one point: a sphere of the wheel's radius
            f'<geom type="sphere" size="{WHEEL_RADIUS}" mass="2.5" '
            f'friction="{WHEEL_FRICTION * fs:.4g} 0.005 0.0001" condim="3"/></body>'
        )
    act = robot.arm.actuator
    arm_actuators = "".join(
        f'<general joint="{jn}" gaintype="fixed" biastype="affine" '
        f'gainprm="{act.gain[k]:.9g}" biasprm="0 0 {-act.damping[k]:.9g}" '
        f'ctrlrange="{-act.limit[k]:.9g} {act.limit[k]:.9g}" ctrllimited="true"/>'
        for k, jn in enumerate(robot.arm.joint_names)
    )
    wheel_actuators = "".join(
        f'<velocity joint="wheel_{name}" kv="{WHEEL_SERVO_GAIN}" forcerange="{-WHEEL_TORQUE_LIMIT} '
        f'{WHEEL_TORQUE_LIMIT}" forcelimited="true"/>'
        for name in ("fl", "rl", "fr", "rr")
    )
    length, width = robot.base.footprint
    if robot.base.spec.wheeled:
        middle = 0.5 * robot.base.wheelbase if kind == "car-like" else 0.0
        base = f"""<body name="base" pos="0 0 {WHEEL_RADIUS}">
      <freejoint/>
      <inertial pos="{middle} 0 0.05" mass="{BASE_MASS}" diaginertia="2.2 4.5 5.5"/>
      <geom type="box" size="{length / 2} {width / 2} {BASE_HEIGHT / 2}" pos="{middle} 0 0.1"
            contype="0" conaffinity="0" mass="0"/>
      {"".join(wheels)}
      {"".join(body)}
    </body>"""
        base_actuators = wheel_actuators
        if kind == "car-like":
            kp, kv = STEERING_SERVO
            base_actuators = "".join(
                f'<velocity joint="wheel_{name}" kv="{WHEEL_SERVO_GAIN}" '
                f'forcerange="{-WHEEL_TORQUE_LIMIT} {WHEEL_TORQUE_LIMIT}" forcelimited="true"/>'
                for name in ("rl", "rr")
            ) + "".join(
                f'<position joint="steer_{name}" kp="{kp}" kv="{kv}" '
                f'forcerange="{-STEERING_TORQUE_LIMIT} {STEERING_TORQUE_LIMIT}" '
                f'forcelimited="true"/>'
                for name in ("fl", "fr")
            )
    elif kind == "omni":
        axes = (("base_x", "slide", "1 0 0"), ("base_y", "slide", "0 1 0"),
                ("base_yaw", "hinge", "0 0 1"))  # fmt: skip
        joints = "".join(f'<joint name="{nm}" type="{tp}" axis="{ax}"/>' for nm, tp, ax in axes)
        base = f"""<body name="base" pos="0 0 0">{joints}
      <inertial pos="0 0 0.2" mass="{BASE_MASS}" diaginertia="2.2 4.5 {OMNI_YAW_INERTIA}"/>
      {"".join(body)}
    </body>"""
        gains = (BASE_MASS, BASE_MASS, OMNI_YAW_INERTIA)
        base_actuators = "".join(
            f'<velocity joint="{nm}" kv="{g * OMNI_SERVO_BANDWIDTH:.6g}" '
            f'forcerange="{-f} {f}" forcelimited="true"/>'
            for (nm, _, _), g, f in zip(axes, gains, OMNI_FORCE_LIMIT, strict=True)
        )
    else:  # fixed: placed at reset
        base = f"""<body name="base" pos="0 0 0">{"".join(body)}</body>"""
        base_actuators = ""
    return f"""<mujoco model="pathfollow">
  <compiler angle="radian" autolimits="true" balanceinertia="true"/>
  <option timestep="{config.timestep}" integrator="implicitfast" gravity="0 0 -9.81"/>
  <default><geom contype="1" conaffinity="1"/></default>
  <worldbody>
    <geom name="floor" type="plane" size="50 50 0.1"
          friction="{WHEEL_FRICTION * fs:.4g} 0.005 0.0001"/>
    {base}
  </worldbody>
  <contact><exclude body1="base" body2="arm_root"/></contact>
  <actuator>{base_actuators}{arm_actuators}</actuator>
</mujoco>"""


def _v(vec) -> str:
    return " ".join(f"{float(x):.9g}" for x in vec)
