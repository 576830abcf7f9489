"""Disturbances (the wheels held, a push) and trajectory tracking beside path following: the
paper's opening argument, measured (docs/controller.md, "Path following against trajectory
tracking")."""

import numpy as np
import pytest

from pathfollow.errors import ConfigError
from pathfollow.robot import RobotState
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario
from pathfollow.sim.disturbance import DisturbanceConfig


def _run(name: str, *sets: str):
    return run_scenario(load_scenario(name, list(sets)))


def _distance(result) -> np.ndarray:
    return np.linalg.norm(result.block("xi1"), axis=1)


def test_on_time_the_tracker_and_the_follower_agree():
    """Undisturbed, tracking the timed point and following the path are the same motion: both
    settle on the path, and the tracker's point is where the follower's end-effector is."""
    follower = _run("experiment-90", "duration=30")
    tracker = _run("experiment-90", "duration=30", 'controller.reference="trajectory"')
    for result in (follower, tracker):
        s = result.summary()
        assert s["cross_track_max_ss"] < 1e-5 and s["speed_error_rms_ss"] < 1e-5
        assert s["path_deviation_max"] is None  # no disturbance, no figure
    late = follower.t > 10.0
    assert np.abs(follower.block("y") - tracker.block("y"))[late].max() < 2e-4
    assert abs(tracker["s_ref"][-1] - tracker["eta1"][-1]) < 1e-3
    assert np.all(follower["s_ref"] == 0.0)  # the follower has no clock on the path


def test_held_wheels_the_follower_waits_on_the_path_the_tracker_cuts_the_corner():
    """The base held for 3 s mid-path (20-23 s): the follower's end-effector stays within 2 mm
    of the path throughout, waits there where its limits stop the arm, and goes on from where
    it is; the tracker falls behind its clock and cuts the bend to catch up, several times
    farther from the path."""
    follower = _run("experiment-90-held")
    tracker = _run("experiment-90-held-trajectory")
    s_f, s_t = follower.summary(), tracker.summary()
    held = (follower.t >= 20.0) & (follower.t < 23.0)
    for result in (follower, tracker):
        assert result.summary()["termination"] == "completed"
        for column in ("base_x", "base_y", "base_theta"):  # the base stood still
            assert np.ptp(result[column][held]) == 0.0
        assert np.all(result.block("gamma")[held] == 0.0)  # and the controller knew it
        assert np.all(result.block("u")[held][:, result.robot.n :] == 0.0)
    assert s_f["path_deviation_max"] <= 2e-3
    assert s_t["path_deviation_max"] >= 5.0 * s_f["path_deviation_max"]
    # the follower lost the time the hold took; the tracker caught up with its clock
    assert abs(tracker["eta1"][-1] - tracker["s_ref"][-1]) < 1e-3
    assert s_f["eta1_final"] < s_t["eta1_final"] - 0.02
    # where a limit stopped the arm during the hold, the follower waited on the path
    waiting = held & (follower["speed_limited"] > 0.5)
    assert waiting.sum() >= 10 and _distance(follower)[waiting].max() < 1e-3
    assert np.abs(follower["eta2"][waiting]).min() < 1e-3
    assert "a limit slowed the output along the path" in " ".join(s_f["diagnosis"])
    # after the recovery both are back on the path
    assert _distance(follower)[-1] < 1e-5 and _distance(tracker)[-1] < 1e-5


def test_an_unreported_hold_leaves_the_controller_commanding_a_base_that_does_not_move():
    result = _run("experiment-90-held", "disturbance.hold_reported=false", "duration=25")
    held = (result.t > 20.0) & (result.t < 23.0)
    assert np.ptp(result["base_x"][held]) == 0.0 and np.ptp(result["base_theta"][held]) == 0.0
    assert np.abs(result.block("gamma")[held]).min() > 0.01  # it still drives the base
    assert result.summary()["path_deviation_max"] > 1e-4  # and its end-effector drifts


def test_a_push_is_the_joint_torques_of_the_force_and_the_path_is_regained():
    """The nominal plant's push does the force's virtual work: τ·δq = f·δy for any joint
    displacement δq, the base rotated and its arm mounted as the robot's description says."""
    import pinocchio as pin

    from pathfollow.robot.model import world_from_base
    from pathfollow.sim.plant import NominalPlant

    robot = load_scenario("experiment-90").build_robot()
    plant = NominalPlant(robot)
    rng = np.random.default_rng(3)
    force = np.array([3.0, -2.0, 5.0])
    for _ in range(5):
        q = rng.uniform(robot.arm.lower * 0.6, robot.arm.upper * 0.6)
        base = np.array([0.4, -0.3, rng.uniform(-3.0, 3.0)])
        X = plant.reset(RobotState(q, np.zeros(robot.n), base))
        u0, g0, s0 = np.zeros(robot.n), np.zeros(robot.base.delta_b), np.zeros(0)
        free = plant.derivative(X, u0, g0, s0)
        plant.push(force)
        pushed = plant.derivative(X, u0, g0, s0)
        plant.push(None)
        M = pin.crba(robot.arm.model, robot.arm.model.createData(), q)
        tau = M @ (pushed - free)[robot.n : 2 * robot.n]
        for _ in range(3):
            dq = rng.normal(size=robot.n)
            h = 1e-6
            ahead = world_from_base(base, robot.ee_in_base(q + h * dq))
            behind = world_from_base(base, robot.ee_in_base(q - h * dq))
            work = force @ (ahead - behind) / (2 * h)
            assert tau @ dq == pytest.approx(work, rel=1e-6, abs=1e-9)
    # closed loop: 5 N down for half a second pushes the tool down, and the path is regained
    pushed = _run("experiment-90", "duration=20", "disturbance.push=[0, 0, -5]",
                  "disturbance.push_interval=[10, 10.5]")  # fmt: skip
    calm = _run("experiment-90", "duration=20")
    during = (pushed.t > 10.0) & (pushed.t <= 10.5)
    dz = pushed.block("y")[during][:, 2] - calm.block("y")[during][:, 2]
    assert dz.min() < -1e-3 and dz.max() <= 1e-9
    assert pushed.summary()["path_deviation_max"] > 1e-3
    assert _distance(pushed)[-1] < 1e-4


def test_on_mujoco_the_held_wheels_hold_and_the_push_moves_the_tool():
    common = ("duration=6", "sensing.encoder_counts_per_rev=0", "sensing.odometry_noise=0",
              "sensing.latency_s=0")  # fmt: skip
    held = _run("experiment-90-mujoco", *common, "disturbance.hold_base=[3, 5]",
                "disturbance.hold_reported=false")  # fmt: skip
    window = (held.t > 3.2) & (held.t < 5.0)  # (the chassis stops within 0.2 s)
    moved = np.hypot(np.ptp(held["base_x"][window]), np.ptp(held["base_y"][window]))
    assert moved < 1e-3  # millimetres of tyre give, not the 0.18 m the commands ask for
    assert np.abs(held.block("gamma")[window][:, 0]).min() > 0.05
    free = _run("experiment-90-mujoco", *common)
    assert np.hypot(np.ptp(free["base_x"][window]), np.ptp(free["base_y"][window])) > 0.1
    pushed = _run("experiment-90-mujoco", *common, "disturbance.push=[0, 0, -10]",
                  "disturbance.push_interval=[3, 3.5]")  # fmt: skip
    during = (pushed.t > 3.1) & (pushed.t <= 3.5)
    dz = pushed.true_output()[during][:, 2] - free.true_output()[during][:, 2]
    assert dz.min() < -1e-3


def test_the_controller_drives_the_arm_alone_while_the_base_is_held():
    scenario = load_scenario("experiment-90")
    robot = scenario.build_robot()
    controller = scenario.build_controller(robot, scenario.build_path())
    state = scenario.initial_state(robot, controller)
    controller.reset([0.1, 0.05])
    moving = controller.step(state, 1e-3)
    assert np.abs(moving.u_b).max() > 0.0
    controller.base_held = True
    assert controller.base_held and np.all(controller.state.gamma_b == 0.0)
    held = controller.step(state, 1e-3)
    assert np.all(held.u_b == 0.0) and np.all(held.gamma_b == 0.0)
    assert np.abs(held.u_m).max() > 0.0  # the arm still works
    with pytest.raises(ConfigError, match="base_held"):
        controller.base_held = "yes"  # type: ignore[assignment]


def test_disturbance_config_checks_its_fields():
    assert DisturbanceConfig(hold_base=[1, 2]).start == 1.0
    assert DisturbanceConfig(push=[0, 0, 1], push_interval=[0.5, 1]).start == 0.5
    assert not DisturbanceConfig().active
    with pytest.raises(ValueError, match="push_interval"):
        DisturbanceConfig(push_interval=[1, 2])
    with pytest.raises(ValueError, match="hold_base"):
        DisturbanceConfig(hold_base=[2, 2])


def test_a_run_that_a_push_breaks_says_it_was_the_push():
    # a meganewton on the tool: the state is not finite within milliseconds
    result = run_scenario(load_scenario("panda-omni", [
        "duration=3.0", "disturbance.push=[0.0, 0.0, 1e6]", "disturbance.push_interval=[1.0, 1.1]",
    ]))  # fmt: skip
    summary = result.summary()
    assert summary["termination"] != "completed"
    line = next(d for d in summary["diagnosis"] if "push" in d)
    assert line == ("it stopped during the push of 1e+06 N on the end-effector over [1, 1.1] s "
                    "(disturbance.push), which the controller is not told of")  # fmt: skip
    assert summary["diagnosis"].index(line) == 1  # right after how it stopped
