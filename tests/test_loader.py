"""The scenario loader, in-process: overrides, extends, defaults, the record round trip, and
the one-line errors that name the key."""

import math

import pytest

from pathfollow.control import ControllerConfig
from pathfollow.errors import ConfigError, ScenarioError
from pathfollow.scenarios import SCHEMA, load_scenario
from pathfollow.scenarios.loader import scenario_from_record
from pathfollow.sim.mujoco_plant import PlantConfig
from pathfollow.sim.sensing import SensingConfig


def test_overrides_reach_the_built_objects_and_defaults_fill_the_rest():
    scenario = load_scenario("example1", ["controller.rho=-5", "duration=2.5",
                                          "controller.speed=0.2"])  # fmt: skip
    assert scenario.top("duration") == 2.5
    robot = scenario.build_robot()
    controller = scenario.build_controller(robot, scenario.build_path())
    assert controller.gains.rho == -5.0 and controller.config.speed == 0.2
    assert controller.config.stop_gain == SCHEMA["controller"]["stop_gain"][1]


def test_a_car_like_base_takes_the_documented_steering_default():
    scenario = load_scenario("example1", ["robot.base=car-like", "controller.W=[1, 1, 1, 1, 1, 1]"])
    robot = scenario.build_robot()
    assert robot.base.kind == "car-like"
    assert robot.base.steering_limit == math.radians(SCHEMA["robot"]["steering_limit_deg"][1])
    assert robot.base.wheelbase == SCHEMA["robot"]["wheelbase"][1]


def test_the_record_round_trips():
    scenario = load_scenario("experiment-90", ["controller.speed=0.07"])
    again = scenario_from_record(scenario.record())
    assert again.record() == scenario.record()
    assert again.values["controller"]["speed"] == 0.07


@pytest.mark.parametrize(
    "overrides,needle",
    [
        (["controller.rho=1"], "controller.rho: got 1"),
        (["controller.nope=1"], "controller.nope"),
        (["robot.base=tank"], "robot.base: got 'tank'"),
        (["duration=-1"], "duration: got -1"),
    ],
    ids=["rho", "unknown-key", "base", "duration"],
)
def test_a_bad_key_is_one_line_naming_it(overrides, needle):
    with pytest.raises(ScenarioError) as info:
        scenario = load_scenario("example1", overrides)
        robot = scenario.build_robot()
        scenario.build_controller(robot, scenario.build_path())
    message = str(info.value)
    assert needle in message and "\n" not in message


@pytest.mark.parametrize(
    "override,message",
    [
        ("description=1e308", "description: got 1e+308; expected a string"),
        ("limits.enabled=1e308", "limits.enabled: got 1e+308; expected true or false"),
        ("path.frame=1e300", "path.frame: got 1e+300; expected a string"),
    ],
    ids=["string", "bool", "choice"],
)
def test_a_huge_number_where_no_number_belongs_is_refused_for_its_kind_not_its_size(
    override, message
):
    """The magnitude bound is named only where a number is expected."""
    with pytest.raises(ScenarioError) as info:
        load_scenario("example1", [override])
    assert str(info.value) == message


def test_a_library_error_has_fields_and_the_loader_gives_it_the_scenario_key():
    from pathfollow import Path
    from pathfollow.control import Controller, ControllerConfig
    from pathfollow.errors import ConfigError
    from pathfollow.robot import paper_robot

    robot = paper_robot()
    path = Path.from_waypoints([[0.0, 0.0, 0.5], [1.0, 0.5, 0.5], [2.0, 0.0, 0.5]])
    with pytest.raises(ConfigError) as info:
        Controller(robot, path, ControllerConfig(weights=[1, 1, 1, 1, 1, -1]))
    error = info.value
    assert (error.name, error.key, error.value) == ("weights[5]", "weights", -1.0)
    assert error.requirement == "every weight must be positive"
    assert str(error) == "weights[5]: got -1.0; every weight must be positive"
    # through a scenario: the key the user wrote (controller.W), not the library's name
    not_definite = [[1, 2, 0, 0, 0, 0], [2, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0],
                    [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1]]  # fmt: skip
    scenario = load_scenario("example1", [f"controller.W={not_definite}"])
    with pytest.raises(ScenarioError, match=r"^controller\.W: got .*positive definite$"):
        scenario.build_controller(scenario.build_robot(), scenario.build_path())
    scenario = load_scenario("example1", ["controller.rho=2"])
    with pytest.raises(ScenarioError, match=r"^controller\.rho: got 2"):
        scenario.build_controller(scenario.build_robot(), scenario.build_path())


def test_path_and_robot_errors_are_config_errors_with_fields():
    from pathfollow import Path
    from pathfollow.errors import ConfigError, PathError, RobotError
    from pathfollow.robot import make_robot

    with pytest.raises(PathError) as info:
        Path.from_waypoints([[0.0, 0.0], [1.0, float("nan")]])
    assert isinstance(info.value, ConfigError)
    assert (info.value.name, info.value.key) == ("waypoints[1][1]", "waypoints")
    with pytest.raises(RobotError) as robot_info:
        make_robot(arm="panda", ee_frame="no_such_frame")
    assert robot_info.value.key == "ee_frame"
    twice = "path.waypoints=[[0, 0, 0.5], [0, 0, 0.5], [1, 0, 0.5]]"  # Path's own check
    with pytest.raises(ScenarioError, match=r"^path\.waypoints\[0\] and waypoints\[1\]: repeated"):
        load_scenario("example1", [twice, "path.closed=false"]).build_path()


def test_a_configuration_field_declares_its_scenario_key_once():
    """The keys of ControllerConfig, Base, PlantConfig and SensingConfig are their fields:
    each is in the schema with the field's kind and meaning, and the defaults of a scenario
    build the dataclass's own defaults, unit conversions included (steering_limit_deg)."""
    import dataclasses

    from pathfollow.scenarios.loader import CONFIGS
    from pathfollow.settings import from_scenario, scenario_keys

    defaults = load_scenario("example1", ["robot.base=car-like"]).values
    for table, cls in CONFIGS.items():
        keys = scenario_keys(cls)
        assert keys, cls
        for key, spec in keys.items():
            kind, _, meaning = SCHEMA[table][key]
            assert (kind, meaning) == (spec.kind, spec.meaning), f"{table}.{key}"
        if cls.__name__ in ("PlantConfig", "SensingConfig"):
            table_defaults = {k: SCHEMA[table][k][1] for k in keys}
            assert from_scenario(cls, table_defaults) == cls()
    base = CONFIGS["robot"]
    built = from_scenario(base, defaults["robot"], kind="car-like")
    for f in dataclasses.fields(base):
        if f.name in ("wheelbase", "steering_limit", "steering_rate_limit"):
            assert getattr(built, f.name) == pytest.approx(f.default, rel=1e-15), f.name


@pytest.mark.parametrize(
    "config,fields,needle",
    [
        (SensingConfig, {"odometry_noise": -0.1}, "odometry_noise: got -0.1; expected a number"),
        (SensingConfig, {"encoder_counts_per_rev": 100.5}, "encoder_counts_per_rev: got 100.5"),
        (PlantConfig, {"friction_scale": math.nan}, "friction_scale: got nan; expected a positive"),
        (ControllerConfig, {"stop_gain": 0.0}, "stop_gain: got 0.0; expected a positive gain"),
        (
            ControllerConfig,
            {"damping_threshold": 1e300},
            "damping_threshold: got 1e+300; expected a positive ε (of magnitude at most 1e+12)",
        ),
        (
            SensingConfig,
            {"odometry_noise": 1e300},
            "odometry_noise: got 1e+300; expected a number >= 0 (of magnitude at most 1e+12)",
        ),
        (PlantConfig, {"mass_scale": 1e-300}, "mass_scale: got 1e-300; expected a factor from"),
        (PlantConfig, {"friction_scale": 1e4}, "friction_scale: got 10000.0; expected a factor"),
    ],
    ids=[
        "sensing-noise",
        "sensing-counts",
        "plant-friction",
        "controller-stop-gain",
        "controller-huge-threshold",
        "sensing-huge-noise",
        "plant-massless",
        "plant-friction-x1e4",
    ],
)
def test_the_configuration_dataclasses_check_their_values_when_built(config, fields, needle):
    with pytest.raises(ConfigError) as info:
        config(**fields)
    assert str(info.value).startswith(needle)


def test_a_prismatic_joint_s_positions_are_metres_in_the_deg_keys():
    """TIAGo's torso lift slides: its entries of initial.q_deg, joint_intervals_deg and
    joint_position_deg are metres (they used to be read as degrees, so 0.2 placed the torso
    at 3.5 mm), the revolute joints' are degrees, and a refusal says which."""
    import math

    scenario = load_scenario("tiago", [
        "initial.q_deg=[0.2, 0, 0, 0, 60, 0, 0, 0]",
        "controller.joint_intervals_deg.torso_lift_joint=[0.1, 0.3]",
        "limits.joint_position_deg.torso_lift_joint=[0.05, 0.3]",
    ])  # fmt: skip
    robot = scenario.build_robot()
    assert robot.arm.prismatic[0] and not robot.arm.prismatic[4]
    controller = scenario.build_controller(robot, scenario.build_path())
    start = scenario.initial_state(robot, controller)
    assert start.q[0] == pytest.approx(0.2) and start.q[4] == pytest.approx(math.radians(60))
    assert (controller.limits.q_min[0], controller.limits.q_max[0]) == pytest.approx((0.1, 0.3))
    hard, margin = controller.hard_limits, math.radians(0.5)  # the margin, read as metres
    assert (hard.q_lower_limit[0], hard.q_upper_limit[0]) == pytest.approx((0.05, 0.3))
    assert (hard.q_lower[0], hard.q_upper[0]) == pytest.approx((0.05 + margin, 0.3 - margin))
    with pytest.raises(ScenarioError, match=r"overlaps the joint's range \[0, 0.35\] \[m\]"):
        bad = load_scenario("tiago", ["limits.joint_position_deg.torso_lift_joint=[0.5, 0.6]"])
        bad.build_controller(bad.build_robot(), bad.build_path())


def test_a_file_that_names_no_scenario_is_named_after_itself(tmp_path):
    """A file without ``name`` is its file's name, not the scenario it extends (its runs
    were all called "example1", or "scenario" without extends); a name it gives, or one
    set on the command line, stays."""
    (tmp_path / "slow loop.toml").write_text('extends = "example1"\nduration = 2.0\n')
    assert load_scenario(str(tmp_path / "slow loop.toml")).name == "slow loop"
    (tmp_path / "own.toml").write_text('extends = "slow loop.toml"\nname = "mine"\n')
    assert load_scenario(str(tmp_path / "own.toml")).name == "mine"
    (tmp_path / "child.toml").write_text('extends = "own.toml"\n')
    assert load_scenario(str(tmp_path / "child.toml")).name == "child"
    assert load_scenario(str(tmp_path / "child.toml"), ["name='set'"]).name == "set"
    assert load_scenario("example1").name == "example1"
