"""Scenario files (TOML): the validating loader, ``--set`` overrides, and the built-ins.

Every key is declared once with its kind, default and meaning: on its configuration dataclass
when the library has one (:func:`pathfollow.settings.setting`: ``ControllerConfig``, ``Base``,
``PlantConfig``, ``SensingConfig``), else here; :data:`SCHEMA` gathers them. The reference page
``docs/scenarios.md`` documents the same keys (a test keeps the two in step).
Unknown keys and wrong values raise :class:`ScenarioError` naming the key and the value.
"""

from __future__ import annotations

import copy
import difflib
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from ..control.controller import MIN_INTERVAL, WEIGHT_NAMES, Controller, ControllerConfig
from ..control.limits import LimitsConfig
from ..control.obstacles import Obstacle
from ..errors import ConfigError, ScenarioError, shown
from ..estimation import EstimationConfig
from ..path import Path
from ..path.path import MAX_COORDINATE
from ..robot import Base, MobileManipulator, Mount, RobotState, make_robot
from ..robot.model import world_from_base
from ..settings import (
    EXPECTED,
    SCALAR,
    expected,
    from_scenario,
    is_number,
    scenario_keys,
    scenario_values,
)
from ..sim.disturbance import DisturbanceConfig
from ..sim.mujoco_plant import PlantConfig, check_base_mass, check_timestep
from ..sim.sensing import SensingConfig
from ..sim.simulate import MAX_CONTROL_STEPS, check_control_rate

# key -> (kind, default, meaning), kinds as in pathfollow.settings.EXPECTED: the keys that no
# configuration dataclass declares (those follow, from CONFIGS)
SCHEMA: dict[str, dict[str, tuple[str, Any, str]]] = {
    "": {
        "extends": ("string", None, "a built-in scenario (or file) whose keys this one overrides"),
        # (a file that gives none is named after itself: read_raw)
        "name": ("string", "scenario", "the scenario's name, written to summary.json"),
        "description": ("string", "", "one line shown by `pathfollow scenarios`"),
        "duration": ("positive", 30.0, "simulated time [s]"),
        "control_rate": ("positive", 1000.0, "controller rate [Hz]"),
        "log_rate": ("positive", 100.0, "rate of trajectory.csv [Hz]"),
        "continuous_control": ("bool", False, "evaluate the law at every RK4 stage (analysis)"),
        "settle_s": ("nonneg", None, "start of the steady-state window [s] (default: see docs)"),
        "snapshot_interval": ("positive", 2.0, "time between base snapshots in the top view [s]"),
    },
    "robot": {
        "model": ("string", None, "'paper': the paper's 4-DOF voltage arm (default w/o arm, urdf)"),
        "arm": ("string", None, "an example-robot-data robot by name, e.g. 'panda', 'ur5'"),
        "urdf": ("string", None, "a URDF file (relative to the scenario file)"),
        "ee_frame": ("string", None, "the end-effector frame (required with arm or urdf)"),
        "locked_joints": ("names", None, "joints on the chain to hold at neutral, by name"),
        "armature": (
            "nonneg_each",
            None,
            "reflected rotor inertia per joint [kg·m²] (torque arms)",
        ),
        "mount": ("numbers", None, "arm root in the base frame [x, y, z, yaw_deg] [m, m, m, °]"),
        "footprint": ("positives", None, "base length and width for drawing [m]"),
        "output_dim": ("count", 3, "p: 2 (planar position), 3 (position), 4 (+ tool pitch)"),
        "pitch_axis": ("string", "z", "p = 4: the end-effector axis whose pitch is y_4"),
    },
    "path": {
        "waypoints": ("rows", None, "(M, p) waypoints [m]; closed paths repeat the first"),
        "closed": ("bool", False, "periodic path, laps counted"),
        "frame": ("string", "auto", "'auto', 'frenet' or 'rotation-minimizing'"),
    },
    "controller": {},
    "limits": {},
    "plant": {
        "engine": ("string", "model", "'model' (the controller's own, RK4) or 'mujoco'"),
    },
    "sensing": {},
    "estimation": {},
    "disturbance": {},
    "initial": {
        "q_deg": ("numbers", None, "joint angles [°] (default: middle of each preferred interval)"),
        "dq": ("numbers", None, "joint rates [rad/s] (default 0)"),
        "base": ("numbers", None, "base pose [x, y, theta_deg] [m, m, °]"),
        "ee_xy": (
            "numbers",
            None,
            "instead of base: place the base so the end-effector is here [m]",
        ),
        "heading_deg": ("number", 0.0, "base heading with ee_xy [°]"),
        "gamma_b": ("numbers", None, "initial base velocity inputs γ_b (default 0)"),
        "psi_deg": ("numbers", None, "car-like: initial steering angle [°] (default 0)"),
    },
}
ROBOTS = ("paper",)


#: the configuration dataclass whose :func:`~pathfollow.settings.setting` fields are (more of)
#: each table's keys, with their kinds, defaults and meanings
CONFIGS: dict[str, type] = {
    "robot": Base,
    "controller": ControllerConfig,
    "limits": LimitsConfig,
    "plant": PlantConfig,
    "sensing": SensingConfig,
    "estimation": EstimationConfig,
    "disturbance": DisturbanceConfig,
}
for _table, _config in CONFIGS.items():
    for _key, _spec in scenario_keys(_config).items():
        SCHEMA[_table][_key] = (_spec.kind, _spec.default, _spec.meaning)


def builtin_names() -> list[str]:
    folder = resources.files("pathfollow.scenarios")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def read_raw(source: str, _chain: tuple[str, ...] = (), _named_by: str = "") -> dict[str, Any]:
    """The scenario's tables, ``extends`` resolved, not yet validated.

    ``source`` is a built-in name or a file. A relative ``extends`` (like ``urdf``) is taken
    relative to the file that names it; a cycle of ``extends`` is refused.
    """
    key = "extends" if _named_by else "scenario"
    where_from = f" (named by {_named_by})" if _named_by else ""
    if source in builtin_names():
        text = (resources.files("pathfollow.scenarios") / f"{source}.toml").read_text("utf-8")
        where, ident = f"built-in {source!r}", f"builtin:{source}"
    else:
        file = FilePath(source)
        if not file.is_file():
            raise ScenarioError(
                f"{key}: {source!r}{where_from} is neither a built-in "
                f"({', '.join(builtin_names())}) nor a file"
            )
        where, ident = str(file), str(file.resolve())
        text = _read_text(file, key, where_from)
    if ident in _chain:
        raise ScenarioError(
            f"extends: {where} extends itself through {_named_by}; "
            "a scenario cannot extend itself, directly or through others"
        )
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario {where}: not valid TOML ({exc})") from None
    robot = raw.get("robot")
    is_file = source not in builtin_names()
    if is_file and isinstance(robot, dict):
        urdf = robot.get("urdf")
        if isinstance(urdf, str) and not FilePath(urdf).is_absolute():
            robot["urdf"] = str(FilePath(source).parent.resolve() / urdf)
    if is_file and not _named_by and "name" not in raw:  # a file's run is named after it
        raw["name"] = FilePath(source).stem
    parent = raw.pop("extends", None)
    if parent is not None:
        if not isinstance(parent, str):
            raise ScenarioError(
                f"extends: got {shown(parent)} in {where}; expected a scenario name or file"
            )
        if is_file and parent not in builtin_names() and not FilePath(parent).is_absolute():
            parent = str(FilePath(source).parent / parent)
        raw = _merge(read_raw(parent, (*_chain, ident), where), raw)
    return raw


def _read_text(file: FilePath, key: str, where_from: str) -> str:
    """A scenario file's text: UTF-8 (a BOM is allowed), never binary."""
    try:
        data = file.read_bytes()
    except OSError as exc:
        raise ScenarioError(
            f"{key}: cannot read {str(file)!r}{where_from} ({exc.strerror})"
        ) from None
    if b"\0" in data:
        raise ScenarioError(f"{key}: {str(file)!r}{where_from} is not a text file (a TOML "
                            "scenario is expected)")  # fmt: skip
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ScenarioError(
            f"{key}: {str(file)!r}{where_from} is not UTF-8 text (byte 0x{data[exc.start]:02x} "
            f"on line {line}); save it as UTF-8"
        ) from None


def apply_overrides(raw: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """``key=value`` with dotted keys for tables (``controller.rho=-5``); values are TOML.

    A value that is not TOML is taken as a string (``--set robot.arm=panda``), unless it
    looks like a list, a table or a quoted string: then its TOML error is reported.
    """
    raw = copy.deepcopy(raw)
    for item in overrides:
        if "=" not in item:
            raise ScenarioError(f"--set: got {item!r}; expected key=value, e.g. controller.rho=-5")
        key, text = item.split("=", 1)
        key = key.strip()
        parts = key.split(".")
        if not all(parts):
            raise ScenarioError(f"--set: got key {key!r}; expected a key such as controller.rho")
        if parts == ["extends"]:  # (the parents are read before --set applies)
            raise ScenarioError("--set extends: a scenario's parent cannot be set on the "
                                "command line; write a file with extends = ... and the keys "
                                "to change")  # fmt: skip
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError as exc:
            if text.strip()[:1] in ("[", "{", '"', "'"):
                reason = str(exc).replace("(at line 1, ", "(at ").replace("column", "column")
                raise ScenarioError(
                    f"--set {key}: {text!r} is not a TOML value ({reason})"
                ) from None
            value = text
        node = raw
        for depth, part in enumerate(parts[:-1]):
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                name = ".".join(parts[: depth + 1])
                raise ScenarioError(f"--set {key}: {name!r} is not a table")
        table = parts[0] if len(parts) == 2 else ""
        for other in ALTERNATIVES.get(table, {}).get(parts[-1], ()):
            node.pop(other, None)
        node[parts[-1]] = value
    return raw


@dataclass
class Scenario:
    """A validated scenario: every table filled with defaults."""

    values: dict[str, dict[str, Any]]

    @property
    def name(self) -> str:
        return str(self.values[""]["name"])

    def top(self, key: str) -> Any:
        return self.values[""][key]

    def record(self) -> dict[str, Any]:
        """The scenario as a scenario file would give it (keys at their values, defaults
        included, no ``extends``), for a run's scenario.json; :func:`scenario_from_record`
        reads it back."""
        out: dict[str, Any] = {k: v for k, v in self.values[""].items() if v is not None}
        out.pop("extends", None)
        for table, values in self.values.items():
            if table == "obstacles":
                if values:
                    out[table] = values
            elif table:
                out[table] = {k: v for k, v in values.items() if v is not None}
        return copy.deepcopy(out)

    def build_obstacles(self) -> list[Obstacle]:
        """``[[obstacles]]`` (:class:`~pathfollow.control.obstacles.Obstacle`, yaw in rad)."""
        tables: Any = self.values["obstacles"]  # (a list of tables, not a table)
        return [_obstacle(table) for table in tables]

    def build_robot(self) -> MobileManipulator:
        rob = self.values["robot"]
        if rob["model"] is not None:
            if rob["model"] not in ROBOTS:
                raise ScenarioError(
                    f"robot.model: got {rob['model']!r}; valid robots are {', '.join(ROBOTS)}"
                    " (or give robot.arm or robot.urdf)"
                )
            if rob["arm"] is not None or rob["urdf"] is not None:
                raise ScenarioError("robot.model: give model, arm or urdf, not several")
        p = int(rob["output_dim"])
        if p not in (2, 3, 4) or p != rob["output_dim"]:
            raise ScenarioError(f"robot.output_dim: got {rob['output_dim']!r}; valid are 2, 3, 4")
        mount = None
        if rob["mount"] is not None:
            m = _numbers(rob["mount"], "robot.mount", 4)
            mount = Mount(m[0], m[1], m[2], math.radians(m[3]))
        footprint = None
        if rob["footprint"] is not None:
            footprint = _pair(rob["footprint"], "robot.footprint")
        base = scenario_values(Base, rob)
        try:
            return make_robot(
                arm=rob["arm"], urdf=rob["urdf"], ee_frame=rob["ee_frame"],
                base=base.pop("kind"), **base, mount=mount, output_dim=p,
                pitch_axis=rob["pitch_axis"], footprint=footprint,
                locked_joints=tuple(str(j) for j in rob["locked_joints"] or ()),
                armature=rob["armature"],
                effort_limits=self.values["controller"]["input_limits"],
            )  # fmt: skip
        except ConfigError as exc:  # (RobotError is one)
            if exc.key == "arm" and rob["urdf"] is not None:  # the user's arm is a file
                exc.name = "urdf" + exc.name[len("arm") :]
            raise scenario_error(exc, "robot") from None

    def build_path(self) -> Path:
        pth = self.values["path"]
        if pth["waypoints"] is None:
            raise ScenarioError("path.waypoints: missing; give an (M, p) list of waypoints [m]")
        try:
            return Path.from_waypoints(pth["waypoints"], closed=pth["closed"], frame=pth["frame"])
        except ConfigError as exc:  # (PathError is one)
            raise scenario_error(exc, "path") from None

    def build_controller(self, robot: MobileManipulator, path: Path) -> Controller:
        c = self.values["controller"]
        intervals: list | None = None
        if c["joint_intervals_deg"] is not None:
            intervals = [None] * robot.n
            for joint, rng in c["joint_intervals_deg"].items():
                if joint not in robot.arm.joint_names:
                    raise ScenarioError(
                        f"controller.joint_intervals_deg.{joint}: no such joint; joints are "
                        + ", ".join(robot.arm.joint_names)
                    )
                lo, hi = _numbers(rng, f"controller.joint_intervals_deg.{joint}", 2)
                i = robot.arm.joint_names.index(joint)
                unit, scale = robot.arm.position_unit(i), robot.arm.scenario_unit[i]
                if not (hi - lo) * scale >= MIN_INTERVAL:
                    raise ScenarioError(
                        f"controller.joint_intervals_deg.{joint}: got {shown(rng)}; expected "
                        f"[lower, upper] at least {MIN_INTERVAL / scale:.3g}{unit} apart"
                    )
                low, high = robot.arm.lower[i] / scale, robot.arm.upper[i] / scale
                if not low <= 0.5 * (lo + hi) <= high:
                    raise ScenarioError(
                        f"controller.joint_intervals_deg.{joint}: got {shown(rng)}; its middle, "
                        f"the preferred position {0.5 * (lo + hi):g}{unit}, is outside the "
                        f"joint's limits [{low:.4g}, {high:.4g}]{unit}"
                    )
                intervals[i] = np.array([lo, hi]) * scale
        limits = self.build_limits(robot)
        try:
            cfg = from_scenario(
                ControllerConfig, c, joint_intervals=intervals, weights=_weights(c["W"], robot),
                limits=limits,
                transversal_poles=_poles(c["transversal_poles"], "controller.transversal_poles"),
                tangential_poles=_pair(c["tangential_poles"], "controller.tangential_poles"),
            )  # fmt: skip
        except ConfigError as exc:
            raise scenario_error(exc, "controller") from None
        try:
            return Controller(robot, path, cfg, self.build_obstacles())
        except ConfigError as exc:
            raise scenario_error(exc, "controller") from None

    def build_limits(self, robot: MobileManipulator) -> LimitsConfig:
        """The :class:`~pathfollow.control.limits.LimitsConfig` of ``[limits]``: its joint
        tables by name, in the arm's joint order."""
        lim = self.values["limits"]
        names = robot.arm.joint_names
        by_joint: dict[str, list | None] = {}
        unit = robot.arm.scenario_unit
        for key in ("joint_position_deg", "joint_velocity"):
            table = lim[key]
            if table is None:
                by_joint[key] = None
                continue
            rows: list = [None] * robot.n
            for joint, value in table.items():
                if joint not in names:
                    raise ScenarioError(f"limits.{key}.{joint}: no such joint; joints are "
                                        + ", ".join(names))  # fmt: skip
                i = names.index(joint)
                rows[i] = float(value) if key == "joint_velocity" else np.array(value) * unit[i]
            by_joint[key] = rows
        try:
            return from_scenario(LimitsConfig, lim, joint_position=by_joint["joint_position_deg"],
                                 joint_velocity=by_joint["joint_velocity"])  # fmt: skip
        except ConfigError as exc:
            raise scenario_error(exc, "limits") from None

    def initial_state(self, robot: MobileManipulator, controller: Controller) -> RobotState:
        ini = self.values["initial"]
        n = robot.n
        if ini["q_deg"] is None:
            q = 0.5 * (controller.limits.q_min + controller.limits.q_max)
        else:
            q = np.array(_numbers(ini["q_deg"], "initial.q_deg", n)) * robot.arm.scenario_unit
        dq = np.zeros(n) if ini["dq"] is None else np.array(_numbers(ini["dq"], "initial.dq", n))
        if ini["base"] is not None and ini["ee_xy"] is not None:
            raise ScenarioError("initial: give either base or ee_xy, not both")
        if ini["base"] is not None:
            x, y, th = _numbers(ini["base"], "initial.base", 3)
            base = np.array([x, y, math.radians(th)])
        elif ini["ee_xy"] is not None:
            ex, ey = _numbers(ini["ee_xy"], "initial.ee_xy", 2)
            if max(abs(ex), abs(ey)) > MAX_COORDINATE:
                raise ScenarioError(f"initial.ee_xy: got {shown([ex, ey])}; expected a position "
                                    f"within ±{MAX_COORDINATE:g} m, the bound on a path's "
                                    "coordinates")  # fmt: skip
            th = math.radians(float(ini["heading_deg"]))
            hx, hy, _ = world_from_base(np.array([0.0, 0.0, th]), robot.ee_in_base(q))
            base = np.array([ex - hx, ey - hy, th])
        else:
            base = np.zeros(3)
        ds = robot.base.delta_s
        psi = np.zeros(ds)
        if ini["psi_deg"] is not None and ds == 0:
            raise ScenarioError(
                f"initial.psi_deg: got {shown(ini['psi_deg'])}; the {robot.base.kind} base has "
                "no steering (only car-like bases do): remove the key"
            )
        if ini["psi_deg"] is not None:
            psi = np.radians(_numbers(ini["psi_deg"], "initial.psi_deg", ds))
        return RobotState(q, dq, base, psi)

    def build_sensing(self) -> Any:
        """The :class:`~pathfollow.sim.sensing.SensingConfig` of ``[sensing]``."""
        try:
            return from_scenario(SensingConfig, self.values["sensing"])
        except ConfigError as exc:
            raise scenario_error(exc, "sensing") from None

    def build_estimation(self) -> EstimationConfig:
        """The :class:`~pathfollow.estimation.EstimationConfig` of ``[estimation]``, checked
        against the sensing and the control period (a joint filter that has a steady state)."""
        from ..estimation.joints import steady_state_gain

        try:
            config = from_scenario(EstimationConfig, self.values["estimation"])
            sensing = self.build_sensing()
            if config.joints == "kalman" and sensing.resolution > 0.0:
                dt = 1.0 / self.top("control_rate")
                noise = (config.joint_accel_noise, config.joint_disturbance_drift)
                steady_state_gain(dt, sensing.resolution, *noise)
        except ConfigError as exc:
            raise scenario_error(exc, "estimation") from None
        return config

    def build_disturbance(self) -> DisturbanceConfig:
        """The :class:`~pathfollow.sim.disturbance.DisturbanceConfig` of ``[disturbance]``."""
        try:
            return from_scenario(DisturbanceConfig, self.values["disturbance"])
        except ConfigError as exc:
            raise scenario_error(exc, "disturbance") from None

    def build_plant(self, robot: MobileManipulator) -> tuple[Any, Any]:
        """(plant, sensing config) of ``[plant]`` and ``[sensing]``."""
        return _plant_and_sensing(self, robot)

    def initial_gamma_b(self, robot: MobileManipulator) -> np.ndarray:
        g = self.values["initial"]["gamma_b"]
        db = robot.base.delta_b
        return np.zeros(db) if g is None else np.array(_numbers(g, "initial.gamma_b", db))


def _plant_and_sensing(scenario: Scenario, robot: MobileManipulator) -> tuple[Any, Any]:
    """The plant (nominal or MuJoCo, with its model error) and the sensing of a scenario."""
    from ..sim.mujoco_plant import MujocoPlant
    from ..sim.plant import NominalPlant

    pl = scenario.values["plant"]
    engines = ("model", "mujoco")
    if pl["engine"] not in engines:
        raise ScenarioError(f"plant.engine: got {pl['engine']!r}; valid engines are model, mujoco")
    sensing = scenario.build_sensing()
    try:
        if pl["engine"] == "mujoco":
            link_radius = scenario.values["controller"]["link_radius"]
            plant = MujocoPlant(robot, from_scenario(PlantConfig, pl), scenario.build_obstacles(),
                                link_radius)  # fmt: skip
            return plant, sensing
        return NominalPlant(robot, pl["mass_scale"], pl["inertia_scale"]), sensing
    except ConfigError as exc:
        raise scenario_error(exc, "plant") from None


#: library names whose scenario key is not ``<table>.<name>``
SCENARIO_KEYS = {
    "weights": "controller.W",
    "joint_intervals": "controller.joint_intervals_deg",
    "joint_position": "limits.joint_position_deg",
    "position_margin": "limits.position_margin_deg",
    "steering_limit": "robot.steering_limit_deg",
    "path": "path.waypoints",
    "continuous": "continuous_control",
    "hold_base": "disturbance.hold_base",
    "push": "disturbance.push",
    "push_interval": "disturbance.push_interval",
    "enabled": "limits.enabled",
    "obstacles": "obstacles",
    "input_limits": "controller.input_limits",
}


def scenario_error(exc: ConfigError, table: str) -> ScenarioError:
    """A library's :class:`ConfigError` under the scenario key the user wrote: by
    :data:`SCENARIO_KEYS`, else ``<table>.<name>`` (the library names a field as the scenario
    does, inside its table; the top level has no table)."""
    if exc.key.split(".")[0] in SCHEMA and "." in exc.key:  # already a scenario key
        return exc.renamed(exc.key)
    return exc.renamed(SCENARIO_KEYS.get(exc.key, f"{table}.{exc.key}" if table else exc.key))


def scenario_from_record(record: dict[str, Any]) -> Scenario:
    """The scenario that :meth:`Scenario.record` wrote, validated again."""
    return Scenario(validate(copy.deepcopy(record)))


def load_scenario(source: str, overrides: list[str] | None = None) -> Scenario:
    """Read a built-in name or a TOML file, apply ``--set`` overrides, validate every key."""
    raw = apply_overrides(read_raw(source), overrides or [])
    return Scenario(validate(raw))


#: the keys of each ``[[obstacles]]`` table (control/obstacles.py)
OBSTACLE_KEYS = {
    "shape": "'cylinder' (vertical axis), 'box' or 'sphere'",
    "center": "[x, y, z] of its middle [m]",
    "radius": "cylinder and sphere [m]",
    "height": "cylinder [m]",
    "size": "box: [lx, ly, lz] [m]",
    "yaw_deg": "box: its turn about the vertical [°] (default 0)",
    "velocity": "[vx, vy] [m/s] for one that moves (default [0, 0])",
}


def _obstacles(value: Any) -> list[dict[str, Any]]:
    """``[[obstacles]]``: a list of tables, each checked by building its Obstacle."""
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ScenarioError(f"obstacles: got {shown(value)}; expected a list of tables "
                            "[[obstacles]] (shape = ..., center = [x, y, z], ...)")  # fmt: skip
    for i, table in enumerate(value):
        where = f"obstacles[{i + 1}]"
        for key in table:
            if key not in OBSTACLE_KEYS:
                raise ScenarioError(f"{where}.{key}: unknown; valid keys are "
                                    + ", ".join(OBSTACLE_KEYS))  # fmt: skip
        if "shape" not in table or "center" not in table:
            missing = "shape" if "shape" not in table else "center"
            raise ScenarioError(f"{where}.{missing}: missing; {OBSTACLE_KEYS[missing]}")
        try:
            _obstacle(table)
        except ConfigError as exc:
            key = "yaw_deg" if exc.key == "yaw" else exc.key
            raise exc.renamed(f"{where}.{key}") from None
    return copy.deepcopy(value)


def _obstacle(table: dict[str, Any]) -> Obstacle:
    values = {k: v for k, v in table.items() if k != "yaw_deg"}
    if "yaw_deg" in table:
        yaw = table["yaw_deg"]
        if not is_number(yaw):
            raise ConfigError("yaw_deg", yaw, "expected a finite angle [°]")
        values["yaw"] = math.radians(yaw)
    return Obstacle(**values)


def validate(raw: dict[str, Any]) -> dict[str, dict[str, Any]]:
    values: dict[str, Any] = {t: {} for t in SCHEMA}
    values["obstacles"] = _obstacles(raw.pop("obstacles")) if "obstacles" in raw else []
    for key, value in raw.items():
        if key in SCHEMA and key != "":
            if not isinstance(value, dict):
                raise ScenarioError(
                    f"{key}: got {shown(value)}; expected the table [{key}] (keys "
                    + ", ".join(SCHEMA[key])
                    + f"), e.g. --set {key}.{next(iter(SCHEMA[key]))}=..."
                )
            for sub, v in value.items():
                values[key][sub] = _check(key, sub, v)
        elif key in SCHEMA[""]:
            values[""][key] = _check("", key, value)
        else:
            valid = list(SCHEMA[""]) + [f"[{t}]" for t in SCHEMA if t] + ["[[obstacles]]"]
            hint = difflib.get_close_matches(key, [k.strip("[]") for k in valid], n=1)
            extra = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise ScenarioError(
                f"scenario key {key!r}: unknown{extra}; valid keys are {', '.join(valid)}"
            )
    for table, keys in SCHEMA.items():
        for key, (_, default, _) in keys.items():
            values[table].setdefault(key, copy.deepcopy(default))
    _check_together(values)
    return values


def _check_together(values: dict[str, dict[str, Any]]) -> None:
    """What no key can say alone: rates, durations and times that fit each other."""
    top, se = values[""], values["sensing"]
    rate, duration = top["control_rate"], top["duration"]
    try:
        check_control_rate(rate)
    except ConfigError as exc:
        raise scenario_error(exc, "") from None
    period = 1.0 / rate
    if duration < period * (1 - 1e-9):
        raise ScenarioError(f"duration: got {shown(duration)}; expected at least one control "
                            f"period, 1/control_rate = {period:g} s")  # fmt: skip
    steps = duration * rate
    if steps > MAX_CONTROL_STEPS:
        raise ScenarioError(
            f"duration, control_rate: got {duration:g} s at {rate:g} Hz = "
            f"{steps:.3g} control steps; expected at most {MAX_CONTROL_STEPS:.0e} "
            "(about 28 h at 1 kHz): shorten the run or lower control_rate"
        )
    if top["log_rate"] > rate * (1 + 1e-9):
        raise ScenarioError(
            f"log_rate: got {shown(top['log_rate'])}; expected at most "
            f"control_rate = {shown(rate)} [Hz] (one row per control step)"
        )
    if not _whole(rate / top["log_rate"]):
        raise ScenarioError(
            f"log_rate: got {shown(top['log_rate'])}; expected control_rate ({shown(rate)} Hz) "
            "divided by a whole number (a row every k control steps), e.g. "
            f"{rate / max(1, round(rate / top['log_rate'])):g}"
        )
    try:
        check_timestep(values["plant"]["timestep"])
        check_base_mass(values["plant"]["base_mass"])
    except ConfigError as exc:
        raise scenario_error(exc, "plant") from None
    try:
        dist = from_scenario(DisturbanceConfig, values["disturbance"])
    except ConfigError as exc:
        raise scenario_error(exc, "disturbance") from None
    for key in ("hold_base", "push_interval"):
        window = getattr(dist, key)
        if window is not None and window[0] >= duration:
            raise ScenarioError(f"disturbance.{key}: got {shown(list(window))}; it starts after "
                                f"the run ends (duration = {shown(duration)} s)")  # fmt: skip
    settle = top["settle_s"]
    if settle is not None and not settle < duration:
        raise ScenarioError(f"settle_s: got {shown(settle)}; expected a time in [0, duration = "
                            f"{shown(duration)}) [s]")  # fmt: skip
    if se["latency_s"] >= duration:
        raise ScenarioError(f"sensing.latency_s: got {shown(se['latency_s'])}; expected less "
                            f"than duration = {shown(duration)} [s]")  # fmt: skip
    if not _whole(se["latency_s"] * rate):
        raise ScenarioError(
            f"sensing.latency_s: got {shown(se['latency_s'])}; expected a whole number of "
            f"control periods ({period:g} s), e.g. {round(se['latency_s'] * rate) * period:g}"
        )
    if se["localization_noise"] > 0 and not _whole(rate / se["localization_rate_hz"]):
        raise ScenarioError(
            f"sensing.localization_rate_hz: got {shown(se['localization_rate_hz'])}; expected "
            f"control_rate ({shown(rate)} Hz) divided by a whole number"
        )


def _whole(x: float) -> bool:
    return abs(x - round(x)) <= 1e-9 * max(1.0, abs(x))


def _check(table: str, key: str, value: Any) -> Any:
    full = f"{table}.{key}" if table else key
    if key not in SCHEMA[table]:
        valid = list(SCHEMA[table])
        hint = difflib.get_close_matches(key, valid, n=1)
        extra = f" (did you mean {hint[0]!r}?)" if hint else ""
        elsewhere = [t for t in SCHEMA if t != table and key in SCHEMA[t]]
        if elsewhere:  # e.g. sensing.control_rate: the control rate is a top-level key
            where = "a top-level key" if elsewhere[0] == "" else f"a key of [{elsewhere[0]}]"
            extra = f" ({key} is {where})"
        raise ScenarioError(f"{full}: unknown key{extra}; valid keys in [{table}] are "
                            + ", ".join(valid))  # fmt: skip
    _check_kind(SCHEMA[table][key][0], full, value)
    return value


def _check_kind(kind: str, full: str, value: Any) -> None:
    """Raise :class:`ScenarioError` naming ``full`` unless ``value`` is of ``kind``; inside
    lists, the first wrong element is named by its index (``controller.W[2]``)."""

    def fail(name: str = full, got: Any = value, what: str = EXPECTED[kind]) -> None:
        raise ScenarioError(f"{name}: got {shown(got)}; expected {expected(what, got)}")

    scalar = SCALAR
    element = {"numbers": "number", "positives": "positive", "nonnegs": "nonneg"}
    if kind in scalar:
        if not scalar[kind](value):
            fail()
    elif kind == "nonneg_each" and not isinstance(value, list):
        if not scalar["nonneg"](value):
            fail()
    elif kind in element or kind == "nonneg_each":
        kind = "nonnegs" if kind == "nonneg_each" else kind
        if not isinstance(value, list):
            fail()
        for i, v in enumerate(value):
            if not scalar[element[kind]](v):
                fail(f"{full}[{i}]", v, EXPECTED[element[kind]])
    elif kind == "names":
        if not isinstance(value, list):
            fail()
        for i, v in enumerate(value):
            if not isinstance(v, str):
                fail(f"{full}[{i}]", v, "a name (a string)")
    elif kind == "rows":
        _check_rows(full, value, None)
    elif kind == "speed":
        if not is_number(value):
            if not isinstance(value, list) or not value:
                fail()
            _check_rows(full, value, 2)
    elif kind == "weights":
        if isinstance(value, str):
            if value not in WEIGHT_NAMES:
                fail()
        elif isinstance(value, dict):
            for part, v in value.items():
                if part not in ("arm", "base"):
                    raise ScenarioError(f"{full}.{part}: unknown key; valid keys are arm, base")
                if part == "arm" and isinstance(v, str):
                    if v not in WEIGHT_NAMES:
                        fail(f"{full}.arm", v, f"one of {', '.join(WEIGHT_NAMES)}, a positive "
                             "number or a list of them, one a joint")  # fmt: skip
                elif not (is_number(v) and v > 0):
                    _check_kind("positives", f"{full}.{part}", v)
        elif isinstance(value, list) and value and all(isinstance(r, list) for r in value):
            _check_rows(full, value, len(value))
        else:
            _check_kind("positives", full, value)
    elif kind == "intervals":
        if not isinstance(value, dict):
            fail()
        for joint, rng in value.items():
            name = f"{full}.{joint}"
            _check_kind("numbers", name, rng)
            if len(rng) != 2 or not rng[0] < rng[1]:
                fail(name, rng, "[lower, upper] with lower < upper [°]")
    elif kind == "joint_values":
        if not isinstance(value, dict):
            fail()
        for joint, v in value.items():
            if not SCALAR["positive"](v):
                fail(f"{full}.{joint}", v, EXPECTED["positive"])
    else:  # pragma: no cover - a kind SCHEMA uses but this function does not know
        raise AssertionError(kind)


def _check_rows(full: str, value: Any, width: int | None) -> None:
    """A non-empty list of equally long rows of finite numbers (``width`` each if given)."""
    if not isinstance(value, list) or not value:
        raise ScenarioError(f"{full}: got {shown(value)}; expected {EXPECTED['rows']}")
    for i, row in enumerate(value):
        if not isinstance(row, list):
            raise ScenarioError(f"{full}[{i}]: got {shown(row)}; expected a row of numbers")
        for j, v in enumerate(row):
            if not is_number(v):
                raise ScenarioError(f"{full}[{i}][{j}]: got {shown(v)}; expected "
                                    f"{expected('a finite number', v)}")  # fmt: skip
        want = width if width is not None else len(value[0])
        if len(row) != want:
            like = "" if width is not None else " like the first row"
            raise ScenarioError(
                f"{full}[{i}]: got {len(row)} numbers {shown(row)}; expected {want}{like}"
            )


def _numbers(value: Any, name: str, count: int) -> list[float]:
    if (
        not isinstance(value, list | tuple | np.ndarray)
        or len(value) != count
        or not all(is_number(v) for v in value)
    ):
        raise ScenarioError(f"{name}: got {shown(value)}; expected "
                            f"{expected(f'{count} finite numbers', value)}")  # fmt: skip
    return [float(v) for v in value]


def _weights(value: Any, robot: MobileManipulator) -> Any:
    """W as given (numbers, or one of :data:`~pathfollow.control.controller.WEIGHT_NAMES`), or
    from a table: ``arm`` (one number or N, or a name; left out, the default's) and ``base``
    (one number or δb + δs), so that a scenario keeps its weights when its base changes. A
    table whose arm is named or left out stays a table ``{"arm": name or None, "base": [...]}``
    (:attr:`~pathfollow.control.ControllerConfig.weights`): setting the base's weights alone
    keeps the arm's default, the inertia's for a torque arm."""
    if not isinstance(value, dict):
        return value
    unknown = set(value) - {"arm", "base"}
    if unknown:
        raise ScenarioError(f"controller.W.{sorted(unknown)[0]}: unknown; valid keys are arm, base")
    if value.get("arm") is None or isinstance(value["arm"], str):
        count = robot.n_inputs - robot.n
        base = value.get("base", 1.0)
        if is_number(base):
            base = [base] * count
        return {"arm": value.get("arm"), "base": _numbers(base, "controller.W.base", count)}
    parts = []
    for key, count in (("arm", robot.n), ("base", robot.n_inputs - robot.n)):
        if count == 0:
            continue  # a fixed base has no base inputs to weigh
        part = value.get(key, 1.0)
        if is_number(part):
            part = [part] * count
        parts.extend(_numbers(part, f"controller.W.{key}", count))
    return parts


def _pair(value: Any, name: str) -> tuple[float, float]:
    a, b = _numbers(value, name, 2)
    return a, b


def _poles(value: Any, name: str) -> tuple[float, ...]:
    """Two poles (a PD loop) or three (with integral action)."""
    if isinstance(value, list | tuple) and len(value) in (2, 3):
        return tuple(_numbers(value, name, len(value)))
    raise ScenarioError(f"{name}: got {shown(value)}; expected 2 or 3 finite numbers")


#: keys that replace each other: setting one (in a child file or by --set) drops the others
ALTERNATIVES: dict[str, dict[str, tuple[str, ...]]] = {
    "initial": {"base": ("ee_xy", "heading_deg"), "ee_xy": ("base",)},
    "robot": {"model": ("arm", "urdf"), "arm": ("model", "urdf"), "urdf": ("model", "arm")},
}


def _merge(base: dict[str, Any], over: dict[str, Any], table: str = "") -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key in over:
        for other in ALTERNATIVES.get(table, {}).get(key, ()):
            out.pop(other, None)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value, key)
        else:
            out[key] = copy.deepcopy(value)
    return out
