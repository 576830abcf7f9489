"""An independent physics plant: MuJoCo simulating the robot, wheeled bases on real wheels.

The controller keeps its nominal model; this plant is built from the same arm description but
integrated by MuJoCo, with what the nominal model leaves out:

* the base is what :mod:`pathfollow.sim.mujoco_bases` makes of its kind: a rigid chassis on
  four tyred wheels with ground contact and friction and its own low-level speed loop
  (diff-drive, car-like), a body on planar joints behind a force-limited velocity servo
  (omni), or the arm's root held still (fixed);
* the arm's motors are MuJoCo actuators: torque = A u_m − D q̇ (the same DC-motor model, with
  the rotor inertia as joint armature) for the paper's arm, or torque for torque arms;
* settable model error: link masses and inertias (``mass_scale``, ``inertia_scale``) and
  the wheels' friction (``friction_scale``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..control.obstacles import Obstacle
from ..errors import ConfigError
from ..robot.model import MobileManipulator, RobotState
from ..settings import check_settings, setting
from .interface import HeldInputs, check_period, check_scale, checked_state
from .mujoco_bases import (
    ABSURD,
    BASE_MASS,
    MUJOCO_BASES,
    RAN,
    TIP_OVER_DEG,
    TIPPED,
    UNSTABLE,
    WHEEL_FRICTION,
    MujocoBase,
    command,
    drive,
    read_state,
    run_period,
)
from .mujoco_native import step_addresses

SETTLE_TIMESTEP = 0.0005  # [s] the largest step of the settling at reset
#: [s] the longest MuJoCo step that resolves the tyres and the wheel servos: on
#: experiment-90-mujoco at 100 Hz, 0.5 / 1 / 2 / 3 ms steps give 2.0 / 2.1 / 7.9 / 31 mm
#: cross-track and 1.0 / 1.1 / 47 / 50 mm/s speed error: past 1 ms the physics is wrong
MAX_TIMESTEP = 0.001
#: the shortest MuJoCo step [s]: shorter resolves nothing more, and a run of 30 s would take
#: 3e7 steps per microsecond below it (1e-9 s: hours for a second)
MIN_TIMESTEP = 1e-6
#: [kg·m²] the least principal inertia the MuJoCo plant gives an arm's link
#: (:func:`_positive_inertia`): MuJoCo refuses a moving body whose inertia is not positive
#: definite, and a URDF may give a link none (iCub's ``r_wrist_pitch``, a 0.1 kg point
#: mass). Far below any real link's (the zoo's least is TIAGo's 4e-6), so the plant's
#: dynamics are the model's but for such a link, and every other link is as the model has it
MIN_LINK_INERTIA = 1e-9
#: [kg] the least mass the MuJoCo plant gives an arm's link: MuJoCo refuses a moving body
#: without mass too, and a URDF's spherical joint split into revolute ones has massless
#: links between them (example-robot-data's ``human``; the controller's model gives their
#: joints an armature, robot/factory.py's gimbal armature, which MuJoCo has as well)
MIN_LINK_MASS = 1e-9
#: [kg] the lightest and heaviest chassis ``plant.base_mass`` takes: below 1 kg the tyres'
#: springs (tuned to 2.5 kg wheels) outweigh it; above 10 t nothing the arm does moves it
MIN_BASE_MASS, MAX_BASE_MASS = 1.0, 1e4


@dataclass(frozen=True)
class PlantConfig:
    """Where the plant differs from the controller's model (1 = no difference).

    Attributes:
        mass_scale: factor on the arm's link masses (and rotational inertias).
        inertia_scale: a further factor on their rotational inertias.
        friction_scale: factor on the wheel-ground friction (MuJoCo plant only).
        base_mass: the MuJoCo chassis' mass [kg] (its inertia scales with it), in
            [:data:`MIN_BASE_MASS`, :data:`MAX_BASE_MASS`].
        timestep: the longest MuJoCo step [s], at most :data:`MAX_TIMESTEP`; each held
            period is split into equal steps no longer than this.
    """

    mass_scale: float = setting(1.0, "positive", "factor on the arm's link masses (model error)")
    inertia_scale: float = setting(1.0, "positive", "further factor on their rotational inertias")
    friction_scale: float = setting(1.0, "positive", "factor on wheel-ground friction (mujoco)")
    timestep: float = setting(
        0.0005, "positive", f"the longest MuJoCo step [s], at most {MAX_TIMESTEP:g}"
    )
    base_mass: float = setting(
        BASE_MASS, "positive", "the MuJoCo chassis' mass [kg] (a Husky's by default)"
    )

    def __post_init__(self) -> None:
        check_settings(self)
        for name in ("mass_scale", "inertia_scale", "friction_scale"):
            check_scale(name, getattr(self, name))
        check_timestep(self.timestep)
        check_base_mass(self.base_mass)


def check_base_mass(mass: float) -> None:
    """Refuse a chassis mass outside [:data:`MIN_BASE_MASS`, :data:`MAX_BASE_MASS`] kg (a
    :class:`ConfigError`)."""
    if not MIN_BASE_MASS <= mass <= MAX_BASE_MASS:
        raise ConfigError("base_mass", mass, f"expected a mass in [{MIN_BASE_MASS:g}, "
                          f"{MAX_BASE_MASS:g}] kg")  # fmt: skip


def check_timestep(timestep: float) -> None:
    """Refuse a MuJoCo step longer than :data:`MAX_TIMESTEP` or shorter than
    :data:`MIN_TIMESTEP` (a :class:`ConfigError`)."""
    if not timestep >= MIN_TIMESTEP:
        raise ConfigError("timestep", timestep, f"expected at least {MIN_TIMESTEP:g} s (and at "
                          f"most {MAX_TIMESTEP:g} s)", repr(timestep))  # fmt: skip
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
    """The robot in MuJoCo; ``reset`` places it, ``advance`` holds the inputs for dt.

    Attributes:
        base: the engine's side of the base kind (:mod:`pathfollow.sim.mujoco_bases`).
    """

    engine = "mujoco"  # (the scenario's plant.engine)

    def __init__(self, robot: MobileManipulator, config: PlantConfig | None = None,
                 obstacles: Sequence[Obstacle] = (), link_radius: float = 0.05):  # fmt: skip
        import mujoco

        self._mj = mujoco
        self.robot = robot
        self.layout = robot.state_layout
        self.config = config or PlantConfig()
        self.n = robot.n
        self.base: MujocoBase = MUJOCO_BASES[robot.base.kind](
            robot, self.config.friction_scale, self.config.base_mass
        )
        try:
            self.model = mujoco.MjModel.from_xml_string(
                mjcf(robot, self.config, self.base, obstacles, link_radius)
            )
        except ValueError as err:  # MuJoCo's compiler refused the model
            reason = " ".join(str(err).split())
            raise ConfigError(
                "engine", "mujoco", f"MuJoCo cannot build this robot: {reason}"
            ) from None
        #: the moving obstacles' mocap slots and their (start, velocity) [m, m/s]
        self._moving = [
            (int(self.model.body_mocapid[self.model.body(f"obstacle_{j + 1}").id]),
             np.array(o.center, float), np.array([*o.velocity, 0.0]))
            for j, o in enumerate(obstacles) if any(o.velocity)
        ]  # fmt: skip
        self.data = mujoco.MjData(self.model)
        self.base.bind(self.model, self.data)
        names = robot.arm.joint_names
        arm_q = np.array([self.model.joint(j).qposadr[0] for j in names], dtype=np.int64)
        arm_v = np.array([self.model.joint(j).dofadr[0] for j in names], dtype=np.int64)
        self._arm_q, self._arm_v = _as_slice(arm_q), _as_slice(arm_v)  # (for reset)
        self._arm_ctrl = slice(self.base.actuators, self.base.actuators + self.n)
        self._tool_id = self.model.site("tool").id
        bad = int(mujoco.mjtWarning.mjWARN_BADQACC)
        self._bad_accelerations = self.data.warning.number[bad : bad + 1]  # (a view)
        #: mj_step's address and the model's and data's (None: MuJoCo stepped from Python)
        self._addresses = step_addresses(self.model, self.data)
        self._X = np.zeros(self.layout.size)  # the state the compiled calls fill
        self._inputs = HeldInputs(robot.n, robot.base.delta_b, robot.base.delta_s)
        self._record = self.base.make_record(
            np.zeros(3, np.int64) if self._addresses is None else self._addresses,
            self._bad_accelerations, arm_q, arm_v, self.base.actuators,
            math.radians(TIP_OVER_DEG), self._X, self.layout,
        )  # fmt: skip
        self._held_dt, self._held_steps = math.nan, 1  # (NaN: none held yet)
        self.failure: str | None = None  # why the run diverged, when MuJoCo says so
        self.notes: list[str] = []
        model = robot.arm.model
        #: the arm's links' mass in the plant [kg] (the model's, times ``mass_scale``)
        self.arm_mass = self.config.mass_scale * float(
            sum(model.inertias[i].mass for i in range(1, model.njoints))
        )
        if robot.base.kind != "fixed" and self.arm_mass > self.config.base_mass:
            self.notes.append(
                f"the arm ({self.arm_mass:.3g} kg) is heavier than the MuJoCo chassis that "
                f"carries it ({self.config.base_mass:.3g} kg, plant.base_mass; a Husky's by "
                "default): the chassis rocks on its tyres under it and may tip over, which the "
                "arm's joints feel; give your base's mass"
            )
        self._braked = False
        self._force: np.ndarray | None = None
        self._tool_body = int(self.model.site_bodyid[self._tool_id])

    def brake(self, held: bool) -> None:
        """Hold the wheels (their servos, or an omni base's, hold zero speed; a car's steering
        holds its angle) or release them to the base's loop (:mod:`pathfollow.sim.disturbance`)."""
        if self._braked and not held:
            self.base.resume()
        self._braked = bool(held)

    def push(self, force: np.ndarray | None) -> None:
        """A force [N] (3,) on the end-effector in the world frame from now on, or none:
        ``mj_applyFT`` at the tool site, into ``qfrc_applied``."""
        self._force = None if force is None else np.array(force, dtype=float)
        self.data.qfrc_applied[:] = 0.0

    def reset(self, state: RobotState) -> np.ndarray:
        """Place the robot at ``state`` (base on the ground, at rest), return the state. A
        start outside a joint's range is refused (a ConfigError): MuJoCo's joint stops would
        throw the joint back in (a Panda started 4° and 14° outside two joints' ranges passed a
        velocity limit by 1.9 rad/s, and by 72 rad/s with one 234° outside; the paper's arm
        started 1e4° outside made MuJoCo's step unstable at once), as is a field of the wrong
        size or not finite."""
        state = checked_state(self.layout, state)
        self._check_inside(np.asarray(state.q, dtype=float))
        mj, d = self._mj, self.data
        mj.mj_resetData(self.model, d)
        self.failure = None
        # settle at a step that is stable whatever the configured one; advance() sets its own
        self.model.opt.timestep = min(self.config.timestep, SETTLE_TIMESTEP)
        self._held_dt = math.nan
        d.qpos[self._arm_q] = state.q
        d.qvel[self._arm_v] = state.dq
        self.base.place(state)
        mj.mj_forward(self.model, d)

        def hold_arm() -> None:  # the arm held by its motors at rest while the base settles
            d.qpos[self._arm_q] = state.q
            d.qvel[self._arm_v] = 0.0
            d.ctrl[self._arm_ctrl] = 0.0

        self.base.settle(hold_arm)
        d.time = 0.0  # the run's clock from here (moving obstacles are placed by it)
        mj.mj_forward(self.model, d)  # the tool site where the settled state puts it
        return self.state()

    def _check_inside(self, q: np.ndarray) -> None:
        arm = self.robot.arm
        outside = arm.start_outside(q)
        if outside:
            raise ConfigError("initial.q_deg", arm.shown_positions(q), f"{outside}, which the "
                              "MuJoCo plant's joint stops hold; start inside it (the model "
                              "plant brings a start from outside back)")  # fmt: skip

    def state(self) -> np.ndarray:
        """X = (q, q̇, x_b, y_b, θ, ψ) (:class:`pathfollow.robot.model.StateLayout`; ψ for a
        car-like base only), as the engine has it; a new array."""
        read_state(self._record)
        return self._X.copy()

    def tool_position(self) -> np.ndarray:
        """The engine's own tool site, in the world [m]."""
        return np.array(self.data.site_xpos[self._tool_id])

    def tool_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The engine's own tool site: position [m] and rotation matrix, in the world."""
        rotation = np.array(self.data.site_xmat[self._tool_id]).reshape(3, 3)
        return self.tool_position(), rotation

    def advance(self, dt: float, u_m, gamma_b, gamma_s) -> np.ndarray:
        """Hold u_m on the arm's motors and γ_b, γ_s on the base's own loop for dt [s]; a
        state of NaN once the run has diverged (MuJoCo is never handed an absurd command).
        The period's MuJoCo steps and the base's loop run compiled
        (:func:`~pathfollow.sim.mujoco_bases.run_period`); with a push, or where MuJoCo's
        library is not found, MuJoCo is stepped from Python."""
        d = self.data
        steps = self._substeps(dt)
        u_m, gamma_b, gamma_s = self._inputs.checked(u_m, gamma_b, gamma_s)
        step = self._held_dt / steps  # (what _substeps set the model's timestep to)
        for slot, start, velocity in self._moving:  # where each moving obstacle is now
            d.mocap_pos[slot] = start + velocity * d.time
        if self._addresses is not None and self._force is None:
            status = run_period(self._record, steps, step, self._braked, u_m, gamma_b, gamma_s)
        else:
            status = self._period_from_python(steps, step, u_m, gamma_b, gamma_s)
        if status == RAN:
            return self._X.copy()
        if status == UNSTABLE:  # MuJoCo has reset the model
            self.failure = (f"MuJoCo's simulation became unstable (bad accelerations) at "
                            f"t = {d.time:.3f} s with a {step:g} s step; a smaller "
                            "plant.timestep may help")  # fmt: skip
        elif status == TIPPED:  # on its side: the run means nothing more
            masses = f"arm {self.arm_mass:.3g} kg, chassis {self.config.base_mass:.3g}"
            self.failure = (
                f"the base tipped over at t = {d.time:.3f} s (its chassis tilted past "
                f"{TIP_OVER_DEG:g}°): the arm's load or motion is more than the chassis keeps "
                f"upright ({masses} kg: plant.base_mass)"
            )
        return np.full(self.layout.size, np.nan)

    def _period_from_python(self, steps: int, step: float, u_m, gamma_b, gamma_s) -> int:
        """:func:`~pathfollow.sim.mujoco_bases.run_period` with MuJoCo stepped from Python,
        and the push applied before each step."""
        mj, m, d, record = self._mj, self.model, self.data, self._record
        if not command(record, u_m, gamma_b, gamma_s):
            return ABSURD
        force, warning = self._force, self._bad_accelerations
        for _ in range(steps):
            if not drive(record, self._braked, gamma_b, gamma_s, step):
                return ABSURD
            if force is not None:
                d.qfrc_applied[:] = 0.0
                mj.mj_applyFT(m, d, force, np.zeros(3), d.site_xpos[self._tool_id],
                              self._tool_body, d.qfrc_applied)  # fmt: skip
            mj.mj_step(m, d)
            if warning[0]:
                return UNSTABLE
        return read_state(record)

    def _substeps(self, dt: float) -> int:
        """MuJoCo steps per hold of ``dt`` [s]: as few as keep each step at most
        ``config.timestep``, each of exactly dt / steps, so that simulated time is the
        clock's whatever the two are."""
        if dt != self._held_dt:
            check_period(dt)
            steps = max(1, math.ceil(dt / self.config.timestep - 1e-9))
            self.model.opt.timestep = dt / steps
            self._held_dt, self._held_steps = dt, steps
        return self._held_steps


def _as_slice(index: np.ndarray) -> np.ndarray | slice:
    """Consecutive indices as a slice (a view, no gather), others as they are."""
    if len(index) and np.array_equal(index, np.arange(index[0], index[0] + len(index))):
        return slice(int(index[0]), int(index[0]) + len(index))
    return index


def _positive_inertia(rotational: np.ndarray) -> np.ndarray:
    """A link's rotational inertia (3, 3) [kg·m²] with its principal values raised to
    :data:`MIN_LINK_INERTIA` where they are below it (MuJoCo refuses one that is not positive
    definite); a link whose least is above it unchanged, to the bit."""
    values, axes = np.linalg.eigh(rotational)
    if values[0] >= MIN_LINK_INERTIA:
        return rotational
    return (axes * np.maximum(values, MIN_LINK_INERTIA)) @ axes.T


def mjcf(robot: MobileManipulator, config: PlantConfig, base: MujocoBase,
         obstacles: Sequence[Obstacle] = (), link_radius: float = 0.05) -> str:  # fmt: skip
    """The MJCF of the robot: ``base``'s body holding the arm's, from its Pinocchio model; the
    base's actuators, then the arm's. With ``obstacles``, each is a body of the scene (a moving
    one a mocap body) that the base and the arm's links collide with: each link carries a
    capsule of ``link_radius`` from its joint to the next (its mass is the model's inertial)."""
    import pinocchio as pin

    arm = robot.arm
    model = arm.model
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    mount = robot.mount
    root = (mount.x, mount.y, mount.z - base.height)  # the mount's height is above the ground
    body = [f'<body name="arm_root" pos="{_v(root)}" euler="0 0 {mount.yaw:.6f}">']
    depth = 1
    for i in range(1, model.njoints):
        if model.parents[i] != i - 1:
            raise ConfigError("engine", "mujoco", "the MuJoCo plant needs a serial arm")
        placement = model.jointPlacements[i]
        quat = pin.Quaternion(placement.rotation)
        inertia = model.inertias[i]
        rot = _positive_inertia(inertia.inertia * config.mass_scale * config.inertia_scale)
        S = np.array(data.joints[i].S).ravel()
        prismatic = arm.prismatic[i - 1]
        axis = S[:3] if prismatic else S[3:]
        joint = "slide" if prismatic else "hinge"
        lo, hi = arm.lower[i - 1], arm.upper[i - 1]
        limits = 'limited="false"'  # a continuous joint has none
        if np.isfinite(lo) and np.isfinite(hi):
            limits = f'range="{lo:.6f} {hi:.6f}" limited="true"'
        body.append(
            f'<body name="{model.names[i]}_link" pos="{_v(placement.translation)}" '
            f'quat="{quat.w:.9f} {quat.x:.9f} {quat.y:.9f} {quat.z:.9f}">'
            f'<joint name="{model.names[i]}" type="{joint}" axis="{_v(axis)}" '
            f'{limits} armature="{model.armature[i - 1]:.6g}"/>'
            f'<inertial pos="{_v(inertia.lever)}" '
            f'mass="{max(inertia.mass * config.mass_scale, MIN_LINK_MASS):.6g}" '
            f'fullinertia="{rot[0, 0]:.6g} {rot[1, 1]:.6g} {rot[2, 2]:.6g} {rot[0, 1]:.6g} '
            f'{rot[0, 2]:.6g} {rot[1, 2]:.6g}"/>'
        )
        if obstacles:  # the link's capsule, to its child joint (or the tool)
            end = (model.jointPlacements[i + 1].translation if i + 1 < model.njoints
                   else model.frames[arm.frame_id].placement.translation)  # fmt: skip
            if np.linalg.norm(end) > 1e-6:
                body.append(f'<geom type="capsule" fromto="0 0 0 {_v(end)}" '
                            f'size="{link_radius:.6g}" contype="2" conaffinity="0" '
                            'rgba="0.3 0.5 0.8 0.4"/>')  # fmt: skip
        depth += 1
    tool = model.frames[arm.frame_id].placement  # in the last joint's body
    if model.frames[arm.frame_id].parentJoint != model.njoints - 1:
        raise ConfigError("engine", "mujoco", "the MuJoCo plant needs the end-effector frame "
                          "on the arm's last joint")  # fmt: skip
    turn = pin.Quaternion(tool.rotation)
    quat = f"{turn.w:.9f} {turn.x:.9f} {turn.y:.9f} {turn.z:.9f}"
    body.append(f'<site name="tool" pos="{_v(tool.translation)}" quat="{quat}" size="0.01"/>')
    body.append("</body>" * depth)
    act = robot.arm.actuator
    arm_actuators = "".join(
        f'<general joint="{jn}" gaintype="fixed" biastype="affine" '
        f'gainprm="{act.gain[k]:.9g}" biasprm="0 0 {-act.damping[k]:.9g}" '
        f'ctrlrange="{-act.limit[k]:.9g} {act.limit[k]:.9g}" ctrllimited="true"/>'
        for k, jn in enumerate(robot.arm.joint_names)
    )
    friction = WHEEL_FRICTION * config.friction_scale
    return f"""<mujoco model="pathfollow">
  <compiler angle="radian" autolimits="true" balanceinertia="true"/>
  <option timestep="{config.timestep}" integrator="implicitfast" gravity="0 0 -9.81"/>
  <default><geom contype="1" conaffinity="1"/></default>
  <worldbody>
    <geom name="floor" type="plane" size="50 50 0.1"
          friction="{friction:.4g} 0.005 0.0001"/>
    {base.body("".join(body))}
    {"".join(_obstacle_xml(j, o) for j, o in enumerate(obstacles))}
  </worldbody>
  <contact><exclude body1="base" body2="arm_root"/></contact>
  <actuator>{base.actuator_xml()}{arm_actuators}</actuator>
</mujoco>"""


def _obstacle_xml(j: int, obstacle: Obstacle) -> str:
    """An obstacle as a geom of the scene (a moving one in a mocap body): the base (contact
    type 1) and the arm's capsules (type 2) collide with it."""
    c = obstacle.center
    hx, hy, hz = obstacle.half_extents
    size = {"cylinder": f"{hx:.6g} {hz:.6g}", "sphere": f"{hx:.6g}",
            "box": f"{hx:.6g} {hy:.6g} {hz:.6g}"}[obstacle.shape]  # fmt: skip
    geom = (f'<geom name="obstacle_{j + 1}" type="{obstacle.shape}" size="{size}" '
            f'euler="0 0 {obstacle.yaw:.6f}" contype="1" conaffinity="3" '
            'rgba="0.4 0.4 0.4 1"')  # fmt: skip
    if any(obstacle.velocity):
        return f'<body name="obstacle_{j + 1}" mocap="true" pos="{_v(c)}">{geom}/></body>'
    return f'{geom} pos="{_v(c)}"/>'


def _v(vec) -> str:
    return " ".join(f"{float(x):.9g}" for x in vec)
