"""The realistic side: the MuJoCo plant, sensing, model error, the robust term, reports."""

import json

import numpy as np
import pytest

from pathfollow.control.robust import lyapunov_redesign, robust_parameters
from pathfollow.errors import ScenarioError
from pathfollow.robot import RobotState
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario
from pathfollow.sim.sensing import SensingConfig, Sensors
from test_cli import cli


def test_mujoco_plant_is_built_from_the_same_description():
    import mujoco

    from pathfollow.sim.mujoco_plant import WHEEL_RADIUS, MujocoPlant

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
        body.append(plant.body_velocity())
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
    from pathfollow.sim.mujoco_plant import TRACK, ackermann

    wheelbase = 0.8
    for psi in np.radians([-30.0, -5.0, 0.5, 20.0, 34.0]):
        left, right = ackermann(psi, wheelbase)
        radius = wheelbase / np.tan(psi)  # of the rear axle's middle
        assert wheelbase / np.tan(left) == pytest.approx(radius - 0.5 * TRACK)
        assert wheelbase / np.tan(right) == pytest.approx(radius + 0.5 * TRACK)
        tl, tr = np.tan(left), np.tan(right)
        assert np.arctan(2 * tl * tr / (tl + tr)) == pytest.approx(psi)
    with pytest.raises(ScenarioError, match="inner wheel past 90°"):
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


def test_encoders_quantize_and_rates_are_filtered_differences():
    sensors = Sensors(SensingConfig(encoder_counts_per_rev=1000.0), dt=1e-3)
    res = 2 * np.pi / 1000
    rates = []
    for k in range(1000):
        q = np.array([0.5 * k * 1e-3])  # 0.5 rad/s
        m = sensors.measure(RobotState(q, np.array([0.5]), np.zeros(3)))
        assert abs(m.q[0] / res - round(m.q[0] / res)) < 1e-9
        assert abs(m.q[0] - q[0]) <= 0.5 * res + 1e-12
        rates.append(m.dq[0])
    # counts arrive every 12.6 ms: the filtered rate ripples, but is right on average
    assert np.mean(rates[500:]) == pytest.approx(0.5, rel=0.05)


def test_odometry_drifts_like_a_random_walk_and_latency_delays():
    drift = []
    for seed in range(20):
        sensors = Sensors(SensingConfig(odometry_noise=0.01, seed=seed), dt=1e-3)
        for _ in range(1000):
            m = sensors.measure(RobotState(np.zeros(1), np.zeros(1), np.zeros(3)))
        drift.append(m.base[:2])
    spread = np.std(np.array(drift), axis=0)
    np.testing.assert_allclose(spread, 0.01 * np.sqrt(1.0), rtol=0.5)  # σ √t after 1 s
    sensors = Sensors(SensingConfig(latency_s=0.01), dt=1e-3)
    seen = [sensors.measure(RobotState(np.array([k]), np.zeros(1), np.zeros(3))).q[0]
            for k in range(30)]  # fmt: skip
    assert seen[-1] == 29 - 10


def test_pose_fixes_bound_the_odometry_drift():
    """Odometry alone drifts as σ√t; fixes at 10 Hz pulled in over 1 s keep the estimate near."""
    finals = {0.0: [], 0.005: []}
    for fix_sigma, found in finals.items():
        for seed in range(10):
            config = SensingConfig(odometry_noise=0.01, localization_noise=fix_sigma, seed=seed)
            sensors = Sensors(config, dt=1e-2)
            for k in range(10000):  # 100 s, driving a circle of 1 m
                pose = np.array([np.cos(0.1 * k * 1e-2), np.sin(0.1 * k * 1e-2), 0.0])
                pose[2] = 0.1 * k * 1e-2 + np.pi / 2
                m = sensors.measure(RobotState(np.zeros(1), np.zeros(1), pose))
            found.append(np.linalg.norm(m.base[:2] - pose[:2]))
    assert np.sqrt(np.mean(np.square(finals[0.0]))) > 0.05  # σ√t = 0.1 m, and the heading
    assert np.sqrt(np.mean(np.square(finals[0.005]))) < 0.02


def test_the_approach_speed_changes_nothing_near_the_path_and_caps_the_closing_speed_far():
    from pathfollow.control.loops import transversal_loop

    k0, k1, k2 = 40.0, 38.0, 11.0
    rng = np.random.default_rng(1)
    for _ in range(100):
        xi_int, xi, xi_dot = rng.normal(scale=1e-3, size=(3, 2))
        linear, capped = np.empty(2), np.empty(2)
        assert not transversal_loop(xi_int, xi, xi_dot, k0, k1, k2, 0.0, linear)
        assert not transversal_loop(xi_int, xi, xi_dot, k0, k1, k2, 0.1, capped)
        np.testing.assert_allclose(capped, linear, rtol=1e-12)
    # far out: the law drives ξ̇ toward the capped reference, pointing at the path; ∫ξ holds
    # while the output closes in, and builds while it does not
    v, far, toward = np.empty(2), np.array([0.3, 0.4]), np.array([-0.03, -0.04])
    assert transversal_loop(np.zeros(2), far, toward, k0, k1, k2, 0.1, v)
    np.testing.assert_allclose(v, -k2 * (toward + 0.1 * np.array([0.6, 0.8])))
    assert not transversal_loop(np.zeros(2), far, np.zeros(2), k0, k1, k2, 0.1, v)
    np.testing.assert_allclose(v, -k2 * 0.1 * np.array([0.6, 0.8]))


def test_from_far_off_the_path_the_output_closes_in_at_the_approach_speed():
    overrides = ["duration=10.0", "controller.approach_speed=0.05"]
    result = run_scenario(load_scenario("example1", overrides))
    closing = np.linalg.norm(result.block("xi2"), axis=1)
    t = result.t
    assert np.abs(np.linalg.norm(result.block("xi1"), axis=1)[0] - 0.25) < 0.01
    assert closing[(t > 0.5) & (t < 3.0)].max() < 0.05 * 1.05
    assert closing[(t > 0.5) & (t < 3.0)].min() > 0.05 * 0.95  # at that speed, not slower
    assert np.linalg.norm(result.block("xi1"), axis=1)[t > 8.0].max() < 1e-4


def test_robust_term_shrinks_the_error_a_bounded_mismatch_leaves():
    """ξ̈ = v + δ with |δ| <= ϱ: the Lyapunov redesign cuts the steady error of the PD loop."""
    k1, k2, delta, dt = 20.0, 9.0, 0.8, 1e-3
    finals, layer = [], 1e-3
    for bound in (0.0, 1.0):
        par = robust_parameters(bound, layer, k1, k2)
        x = np.zeros((2, 1))
        for _ in range(20000):
            v = -k1 * x[0] - k2 * x[1]
            if bound:
                lyapunov_redesign(np.zeros(1), x[0], x[1], par, v)
            x = x + dt * np.array([x[1], v + delta])
        finals.append(abs(x[0, 0]))
    assert finals[0] == pytest.approx(delta / k1, rel=1e-3)
    # with the term, the state ends inside the boundary layer ϱ‖w‖ <= ε_b (Khalil §14.2)
    _, _, _, p12, _ = robust_parameters(1.0, layer, k1, k2)
    assert 1.0 * 2.0 * p12 * finals[1] <= layer
    assert finals[1] < 0.5 * finals[0]


def test_with_integral_action_a_constant_mismatch_leaves_no_error_and_the_term_keeps_it():
    k0, k1, k2 = 40.0, 38.0, 11.0  # poles -2, -4, -5
    delta, dt = 0.8, 1e-3
    for bound in (0.0, 0.3):
        par = robust_parameters(bound, 0.01, k1, k2, k0)
        x = np.zeros(3)  # ∫ξ, ξ, ξ̇
        for _ in range(20000):
            v = np.array([-k0 * x[0] - k1 * x[1] - k2 * x[2]])
            if bound:
                lyapunov_redesign(x[:1], x[1:2], x[2:], par, v)
            x = x + dt * np.array([x[1], x[2], v[0] + delta])
        assert abs(x[1]) < 1e-6, (bound, x)


@pytest.mark.parametrize(
    "name,overrides,cause",
    [
        # the car-like Panda reaches its workspace edge on a tight loop
        ("panda-omni", ["robot.base='car-like'", "duration=20.0"], "stopped early"),
        # without the approach speed, from 0.25 m the real base's transient saturates the arm
        # and the physics blows up
        (
            "experiment-160-mujoco",
            ["controller.approach_speed=0.0", "duration=5.0"],
            "arm inputs beyond their limits",
        ),
    ],
    ids=["nominal", "mujoco"],
)
def test_a_run_that_fails_says_when_and_why_and_keeps_its_log(tmp_path, name, overrides, cause):
    out = tmp_path / "run"
    sets = [arg for key in overrides for arg in ("--set", key)]
    code, stdout, err = cli("simulate", name, "--out", str(out), "--quiet", *sets)
    assert code == 3, err  # stopped early: its own exit code, its folder written
    summary = json.loads((out / "summary.json").read_text())
    assert summary["termination"].startswith("state not finite at t = ")
    assert any("stopped early" in line for line in summary["diagnosis"])
    assert any(line.startswith(cause) for line in summary["diagnosis"])
    assert "stopped early" in stdout
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert len(rows) > 100  # everything logged until then
    assert (out / "top_view.png").exists()


def test_animation_of_a_run(tmp_path):
    from PIL import Image

    out = tmp_path / "run"
    code, _, err = cli("simulate", "experiment-90", "--out", str(out), "--quiet", "--animate",
                       "--set", "duration=5.0")  # fmt: skip
    assert code == 0, err
    with Image.open(out / "animation.gif") as gif:
        assert gif.n_frames == 6  # one a second, both ends
