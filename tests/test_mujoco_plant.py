"""The MuJoCo plant: built from the same description, its base loop, its refusals, its tyres."""

import numpy as np
import pytest

from pathfollow.errors import ConfigError
from pathfollow.robot import RobotState
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario


def test_mujoco_plant_is_built_from_the_same_description():
    import mujoco

    from pathfollow.sim.mujoco_bases import WHEEL_RADIUS
    from pathfollow.sim.mujoco_plant import MujocoPlant

    scenario = load_scenario("experiment-90-mujoco")
    robot = scenario.build_robot()
    plant = MujocoPlant(robot)
    rng = np.random.default_rng(0)
    for _ in range(10):
        q = rng.uniform(robot.arm.lower * 0.5, robot.arm.upper * 0.5)
        state = RobotState(q, np.zeros(4), np.array([*rng.normal(size=2), rng.uniform(-3, 3)]))
        X = plant.reset(state)
        plant.data.qpos[plant._arm_q] = q
        mujoco.mj_forward(plant.model, plant.data)
        tool = plant.data.site_xpos[plant.model.site("tool").id]
        settled = RobotState(X[:4], X[4:8], X[8:11])
        sag = WHEEL_RADIUS - plant.data.qpos[2]  # the tyres' contacts give a little
        assert 0.0 <= sag < 1e-3
        # what remains is the chassis tilting on its tyres (tens of µm at the tool)
        lifted = tool + np.array([0.0, 0.0, sag])
        np.testing.assert_allclose(lifted, robot.output(settled), atol=5e-5)


def test_a_link_without_rotational_inertia_is_built_and_runs():
    """iCub's r_wrist_pitch link is a point mass (zero inertia): MuJoCo refused the model
    ("inertia must have positive eigenvalues"); the plant raises that link's principal inertias
    to MIN_LINK_INERTIA, and leaves every other link as the model has it."""
    import mujoco

    from pathfollow.robot import make_robot
    from pathfollow.sim.mujoco_plant import MIN_LINK_INERTIA, MujocoPlant

    robot = make_robot(arm="icub_reduced", ee_frame="r_gripper", base="fixed")
    inertias = [robot.arm.model.inertias[i] for i in range(1, robot.arm.model.njoints)]
    least = [float(np.linalg.eigvalsh(body.inertia).min()) for body in inertias]
    assert min(least) == 0.0  # the model's own point mass
    plant = MujocoPlant(robot)
    bodies = [mujoco.mj_id2name(plant.model, mujoco.mjtObj.mjOBJ_BODY, b)
              for b in range(plant.model.nbody)]  # fmt: skip
    for i, body in enumerate(inertias):
        engine = plant.model.body_inertia[bodies.index(f"{robot.arm.joint_names[i]}_link")]
        if least[i] == 0.0:
            np.testing.assert_allclose(engine, MIN_LINK_INERTIA)
        else:  # every other link as the model has it
            np.testing.assert_allclose(np.sort(engine), np.linalg.eigvalsh(body.inertia),
                                       rtol=1e-5)  # fmt: skip
    q = 0.5 * (robot.arm.lower + robot.arm.upper)
    X = plant.reset(RobotState(q, np.zeros(robot.n), np.zeros(3)))
    for _ in range(100):  # held at rest by the inputs that hold it against gravity
        X = plant.advance(1e-3, robot.arm.gravity_torque(q), np.zeros(0), np.zeros(0))
    assert np.all(np.isfinite(X))


def test_mujoco_base_turns_without_judder_and_tracks_its_command():
    """Skid-steering on rigid wheels judders at 30-60 Hz; the compliant tyres must not, and the
    base's own loop must deliver the commanded speed and yaw rate."""
    from pathfollow.sim.mujoco_plant import MujocoPlant

    scenario = load_scenario("experiment-160-mujoco")
    robot = scenario.build_robot()
    plant = MujocoPlant(robot)
    q0 = np.radians([160.0, 45.0, -80.0, 0.0])
    plant.reset(RobotState(q0, np.zeros(4), np.zeros(3)))
    dt, command = 1e-3, np.array([0.165, 0.083])  # as the 160° run on its outer loop
    rates, body = [], []
    for _ in range(6000):
        X = plant.state()
        hold = np.clip(50.0 * (q0 - X[:4]) - 5.0 * X[4:8], -24.0, 24.0)
        X = plant.advance(dt, hold, command, np.zeros(0))
        rates.append(X[4:8])
        body.append(plant.base.body_velocity())
    rates, body = np.array(rates[2000:]), np.array(body[2000:])
    assert np.sqrt(np.mean(np.diff(rates, axis=0) ** 2)) / dt < 0.5  # joint accel [rad/s²]
    np.testing.assert_allclose(body.mean(axis=0), command, rtol=0.02)


def test_mujoco_plant_refuses_an_absurd_command_instead_of_stepping():
    import mujoco

    from pathfollow.sim.mujoco_plant import MujocoPlant

    robot = load_scenario("experiment-90-mujoco").build_robot()
    plant = MujocoPlant(robot)
    plant.reset(RobotState(np.radians([90.0, 45.0, -80.0, 0.0]), np.zeros(4), np.zeros(3)))
    X = plant.advance(1e-3, np.zeros(4), np.array([np.nan, 0.0]), np.zeros(0))
    assert np.all(np.isnan(X))  # the simulation loop then stops: "state not finite"
    assert plant.data.warning[mujoco.mjtWarning.mjWARN_BADCTRL].number == 0


@pytest.mark.parametrize(
    "name,overrides,settled_s,bound",
    [
        ("panda-fixed", ["duration=10.0"], 5.0, 2e-4),
        (
            "panda-omni",
            ["duration=20.0", "controller.transversal_poles=[-2.0, -4.0, -5.0]"],
            15.0,
            5e-4,
        ),
        (
            "ur5-car",
            ["duration=30.0", "controller.transversal_poles=[-2.0, -4.0, -5.0]"],
            15.0,
            5e-4,
        ),
    ],
    ids=["fixed", "omni", "car-like"],
)
def test_a_torque_arm_on_mujoco_follows_the_path(name, overrides, settled_s, bound):
    """A torque arm whose dynamics MuJoCo integrates (the controller's are Pinocchio's): the
    Panda fixed and on an omni base, the UR5 on a car-like base on steered, tyred wheels."""
    result = run_scenario(load_scenario(name, ["plant.engine='mujoco'", *overrides]))
    assert result.termination == "completed", result.summary()["diagnosis"]
    late = result.t >= settled_s
    assert result.true_cross_track()[late].max() < bound
    assert np.sqrt(np.mean(result.true_speed_error()[late] ** 2)) < 1e-3
    assert result.summary()["joint_limit_violation_max"] == 0.0


def test_ackermann_wheels_turn_about_one_point_and_give_back_the_steering_angle():
    from pathfollow.sim.mujoco_bases import TRACK, ackermann

    wheelbase = 0.8
    for psi in np.radians([-30.0, -5.0, 0.5, 20.0, 34.0]):
        left, right = ackermann(psi, wheelbase)
        radius = wheelbase / np.tan(psi)  # of the rear axle's middle
        assert wheelbase / np.tan(left) == pytest.approx(radius - 0.5 * TRACK)
        assert wheelbase / np.tan(right) == pytest.approx(radius + 0.5 * TRACK)
        tl, tr = np.tan(left), np.tan(right)
        assert np.arctan(2 * tl * tr / (tl + tr)) == pytest.approx(psi)
    with pytest.raises(ConfigError, match=r"^steering_limit: got 80°; .*inner wheel past 90°"):
        ackermann(np.radians(80.0), 0.3)


def test_experiment_on_mujoco_with_sensing_follows_the_path():
    result = run_scenario(load_scenario("experiment-90-mujoco", ["duration=20.0"]))
    s = result.summary()
    assert s["termination"] == "completed", s["diagnosis"]
    assert s["cross_track_max_ss"] < 0.015  # the paper's steady-state figure
    assert s["joint_limit_violation_max"] == 0.0
    assert s["speed_error_rms_ss"] < 0.005
    # what the controller saw was not the truth: the odometry drifted from the true pose; the
    # true error is bounded by the measured one plus how far off the estimate was
    assert 0.0 < s["estimate_error_max_ss"] < 0.015
    assert s["cross_track_max_ss_measured"] < 0.005
    assert s["cross_track_max_ss"] <= (s["cross_track_max_ss_measured"]
                                       + s["estimate_error_max_ss"] + 1e-4)  # fmt: skip
    # PF3 on the real base: the waist settles at its preferred 90°, the base bounded
    ss = result.t >= s["settle_s"]
    assert np.abs(np.degrees(result["q_1"][ss]) - 90.0).max() < 5.0
    assert np.hypot(result["base_x"], result["base_y"]).max() < 2.5


def test_yaw_crossing_pi_on_mujoco_is_a_small_turn_not_a_lap():
    """MuJoCo's yaw is wrapped to (−π, π]: the base's total yaw variation and the odometry must
    count the turn across ±π as the few milliradians it is."""
    overrides = ["duration=5.0", "initial.heading_deg=179.0", "initial.ee_xy=[-1.5, 0.0]",
                 "controller.approach_speed=0.0"]  # fmt: skip
    result = run_scenario(load_scenario("experiment-90-mujoco", overrides))
    heading = result["base_theta"]
    assert heading.max() > 3.0 and heading.min() < -3.0  # it did cross
    commanded = np.sum(np.abs(result["gamma_2"][:-1]) * np.diff(result.t))
    assert result.base_yaw_total_variation < 1.5 * commanded + 0.05
    assert result.summary()["estimate_error_max_ss"] < 0.005  # and the estimate stays close


def test_the_true_figures_are_the_engine_s_tool_not_the_model_s():
    """An engine whose arm sits 10 mm higher than the controller's model says: the controller
    sees nothing wrong, the true figures (from MuJoCo's tool site) show the 10 mm."""
    from pathfollow.robot import MobileManipulator, Mount
    from pathfollow.sim import simulate
    from pathfollow.sim.mujoco_plant import MujocoPlant

    scenario = load_scenario("experiment-90-mujoco", ["sensing.encoder_counts_per_rev=0",
                                                      "sensing.odometry_noise=0"])  # fmt: skip
    robot = scenario.build_robot()
    controller = scenario.build_controller(robot, scenario.build_path())
    initial = scenario.initial_state(robot, controller)
    m = robot.mount
    higher = MobileManipulator(robot.arm, robot.base, Mount(m.x, m.y, m.z + 0.01, m.yaw), robot.p)
    result = simulate(controller, initial, duration=6.0, plant=MujocoPlant(higher))
    assert result.termination == "completed" and not result.truth_is_logged
    late = result.t >= 4.0
    measured = np.linalg.norm(result.block("xi1"), axis=1)[late]
    assert measured.max() < 2e-3
    true = result.true_cross_track()[late]
    assert 0.008 < true.min() and true.max() < 0.012
    np.testing.assert_allclose(result.estimate_error()[late], 0.01, atol=1e-3)
    # the engine's own tool is what is logged as the true output
    np.testing.assert_allclose(result.block("y_true")[:, 2] - result.block("y")[:, 2], 0.01,
                               atol=1e-3)  # fmt: skip


def test_a_car_like_base_turns_as_its_steering_angle_says():
    """Rear wheels at one speed scrub in a turn (the car turned 12 % less than v tan ψ / L);
    with the differential, speed and yaw rate are the bicycle model's."""
    from pathfollow.robot import Base, MobileManipulator, Mount, paper_robot
    from pathfollow.sim.mujoco_plant import MujocoPlant

    arm = paper_robot().arm
    robot = MobileManipulator(arm, Base("car-like", wheelbase=0.7), Mount(0.3, 0.0, 0.4, 0.0), 3)
    plant = MujocoPlant(robot)
    lay = plant.layout
    q0 = np.radians([90.0, 45.0, -80.0, 0.0])
    for psi in (-0.25, 0.15):
        plant.reset(RobotState(q0, np.zeros(4), np.zeros(3), np.array([psi])))
        yaw = []
        for _ in range(5000):
            X = plant.state()
            hold = np.clip(50.0 * (q0 - X[lay.q]) - 5.0 * X[lay.dq], -24.0, 24.0)
            plant.advance(1e-3, hold, np.array([0.12]), np.zeros(1))
            yaw.append(plant.state()[lay.theta])
        rate = np.diff(np.unwrap(yaw))[2000:].mean() / 1e-3
        assert rate == pytest.approx(0.12 * np.tan(psi) / 0.7, rel=0.01)
        assert plant.base.body_velocity()[0] == pytest.approx(0.12, rel=0.01)


def test_a_chassis_that_tips_over_ends_the_run_and_says_so():
    """A hard sideways shove on the tool (300 N for 0.6 s) lays the 50 kg chassis on its
    side: the run stops there, on the run's own clock, with the reason; an upright run (the
    same, no shove) goes on. Without the check the controller drove on beside a robot on its
    side (a PR2 arm on the skid-steer base: 162 m of cross-track, "completed")."""
    shove = ["duration=3", "disturbance.push=[0, 300, 0]", "disturbance.push_interval=[1, 1.6]"]
    result = run_scenario(load_scenario("experiment-90-mujoco", shove))
    assert result.termination.startswith("state not finite")
    assert "the base tipped over at t = " in result.termination
    when = float(result.termination.split("tipped over at t = ")[1].split(" s")[0])
    assert 1.0 < when < 1.6 + 0.5  # during the shove or just after it, as the run counts time
    assert abs(when - result.t[-1]) < 0.05  # the log ends where the plant said it did
    assert "(arm 8.3 kg, chassis 50 kg: plant.base_mass)" in result.termination
    upright = run_scenario(load_scenario("experiment-90-mujoco", ["duration=3"]))
    assert upright.termination == "completed"
    # a chassis three times as heavy (its inertia with it) keeps upright under the same shove
    heavy = run_scenario(load_scenario("experiment-90-mujoco", [*shove, "plant.base_mass=150"]))
    assert heavy.termination == "completed"


def test_an_arm_heavier_than_its_chassis_is_said_in_the_diagnosis():
    """PR2's chain (123 kg: its torso link carries the locked head and left arm) on the 50 kg
    default chassis: the plant says so, and the run's diagnosis; not on a chassis heavier than
    the arm, nor for a fixed base (no chassis)."""
    from pathfollow.robot import make_robot
    from pathfollow.sim.mujoco_plant import MujocoPlant, PlantConfig

    pr2 = make_robot(arm="pr2", ee_frame="r_gripper_tool_frame", base="diff-drive")
    (note,) = MujocoPlant(pr2).notes
    assert note.startswith("the arm (123 kg) is heavier than the MuJoCo chassis that carries it "
                           "(50 kg, plant.base_mass")  # fmt: skip
    assert MujocoPlant(pr2, PlantConfig(base_mass=150.0)).notes == []
    fixed = make_robot(arm="pr2", ee_frame="r_gripper_tool_frame", base="fixed")
    assert MujocoPlant(fixed).notes == []
    # the paper's 8.3 kg arm on a 5 kg chassis: the summary's diagnosis has it
    light = run_scenario(load_scenario("experiment-90-mujoco", ["duration=0.05",
                                                                "plant.base_mass=5"]))  # fmt: skip
    said = [d for d in light.summary()["diagnosis"] if "heavier than the MuJoCo chassis" in d]
    assert said and said[0].startswith("the arm (8.3 kg)")
    usual = run_scenario(load_scenario("experiment-90-mujoco", ["duration=0.05"]))
    assert not [d for d in usual.summary()["diagnosis"] if "heavier than" in d]


def test_the_chassis_mass_is_what_the_engine_has():
    """plant.base_mass: the chassis body's mass, its inertia the default's scaled with it, an
    omni base's servo gains too; the default builds the model it always did."""
    from pathfollow.sim.mujoco_bases import BASE_MASS, CHASSIS_INERTIA
    from pathfollow.sim.mujoco_plant import MujocoPlant, PlantConfig

    for name in ("experiment-90-mujoco", "panda-omni", "ur5-car"):
        robot = load_scenario(name).build_robot()
        default = MujocoPlant(robot)
        heavy = MujocoPlant(robot, PlantConfig(base_mass=120.0))
        base = default.model.body("base").id
        assert default.model.body_mass[base] == BASE_MASS
        assert heavy.model.body_mass[base] == 120.0
        np.testing.assert_allclose(np.sort(heavy.model.body_inertia[base]),
                                   np.sort(CHASSIS_INERTIA) * 120.0 / BASE_MASS)  # fmt: skip
        if robot.base.kind == "omni":
            np.testing.assert_allclose(
                heavy.model.actuator_gainprm[:3, 0],
                default.model.actuator_gainprm[:3, 0] * 120.0 / BASE_MASS,
            )


@pytest.mark.parametrize("name", ["panda-fixed", "panda-omni", "experiment-90-mujoco", "ur5-car"],
                         ids=["fixed", "omni", "diff-drive", "car-like"])  # fmt: skip
def test_a_period_stepped_compiled_is_the_period_stepped_from_python(name):
    """A control period's MuJoCo steps and base loop run compiled (mj_step called through its
    address); the same period stepped from Python, as with a push, gives the same state to
    the bit, on every base kind, driven, held and released."""
    from pathfollow.sim.mujoco_plant import MujocoPlant

    scenario = load_scenario(name, ["plant.engine='mujoco'"])
    robot = scenario.build_robot()
    path = scenario.build_path()
    start = scenario.initial_state(robot, scenario.build_controller(robot, path))
    compiled, from_python = MujocoPlant(robot), MujocoPlant(robot)
    assert compiled._addresses is not None  # (this machine's libmujoco is found)
    from_python._addresses = None
    runs = []
    for plant in (compiled, from_python):
        X = plant.reset(start)
        rows = [X]
        for k in range(400):
            plant.brake(150 <= k < 250)
            hold = np.clip(20.0 * (start.q - X[: robot.n]) - 2.0 * X[robot.n : 2 * robot.n],
                           -5.0, 5.0)  # fmt: skip
            gamma_b = np.full(robot.base.delta_b, 0.1) * np.cos(0.01 * k)
            gamma_s = np.full(robot.base.delta_s, 0.2 * np.sin(0.02 * k))
            X = plant.advance(1e-3, hold, gamma_b, gamma_s)
            rows.append(X)
        runs.append(np.array(rows))
    assert np.isfinite(runs[0]).all()
    assert np.abs(runs[0][-1] - runs[0][0]).max() > 1e-3  # it moved
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "from-python"])
def test_mujoco_s_bad_accelerations_end_the_period_and_say_so(compiled):
    """MuJoCo warns of bad accelerations and resets its data: the period ends there, the state
    is NaN and the plant says why, whichever way it steps."""
    from pathfollow.sim.mujoco_plant import MujocoPlant

    robot = load_scenario("experiment-90-mujoco").build_robot()
    plant = MujocoPlant(robot)
    if not compiled:
        plant._addresses = None
    plant.reset(RobotState(np.radians([90.0, 45.0, -80.0, 0.0]), np.zeros(4), np.zeros(3)))
    assert np.isfinite(plant.advance(1e-3, np.zeros(4), np.zeros(2), np.zeros(0))).all()
    plant.data.qfrc_applied[4] = 1e30  # a torque no arm survives: q̈ past MuJoCo's 1e10
    X = plant.advance(1e-3, np.zeros(4), np.zeros(2), np.zeros(0))
    assert np.isnan(X).all()
    assert plant.failure is not None and "MuJoCo's simulation became unstable" in plant.failure
