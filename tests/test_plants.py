"""Every plant against the Plant protocol and the one state layout, on every base kind."""

import numpy as np
import pytest

from pathfollow.robot import KINDS, RobotState
from pathfollow.robot.model import world_from_base
from pathfollow.sim.interface import ContinuousPlant, Plant
from pathfollow.sim.mujoco_plant import MujocoPlant
from pathfollow.sim.plant import NominalPlant
from robots import random_state, robot_on

PAIRS = [(kind, engine) for engine in ("model", "mujoco") for kind in KINDS]
# the same with p = 4 (the tool's pitch is an output: the plant's tool orientation matters)
PITCH = [("omni", "model"), ("omni", "mujoco"), ("car-like", "mujoco")]


def _plant(robot, engine):
    return NominalPlant(robot) if engine == "model" else MujocoPlant(robot)


@pytest.mark.parametrize("kind,engine", PAIRS, ids=[f"{k}-{e}" for k, e in PAIRS])
def test_reset_state_round_trip_layout_and_the_plant_s_own_tool(kind, engine):
    robot = robot_on(kind)
    plant = _plant(robot, engine)
    assert isinstance(plant, Plant)
    assert isinstance(plant, ContinuousPlant) == (engine == "model")
    rng = np.random.default_rng(7)
    state, _ = random_state(robot, rng)
    state.dq[:] = 0.0  # MuJoCo places the robot at rest
    if kind == "fixed":
        state.base[:] = (0.3, -0.2, 0.4)
    X = plant.reset(state)
    lay = plant.layout
    assert lay == robot.state_layout and X.shape == (lay.size,)
    np.testing.assert_array_equal(plant.state(), X)
    back = lay.unpack(X)
    # exact on the model; MuJoCo settles the chassis on its tyres for 0.2 s first (the arm
    # held at q): a few µrad and µm of that remain
    tol = 1e-12 if engine == "model" else 1e-5
    np.testing.assert_allclose(back.q, state.q, atol=tol)
    np.testing.assert_allclose(back.base[:2], state.base[:2], atol=tol)
    turn = (back.base[2] - state.base[2] + np.pi) % (2 * np.pi) - np.pi
    assert abs(turn) < tol
    np.testing.assert_allclose(back.psi, state.psi, atol=tol)
    assert lay.pack(back).tolist() == X.tolist()
    assert lay.columns()[lay.theta] == "base_theta" and len(lay.columns()) == lay.size
    # the plant's own tool against the model's output at the plant's state
    expected = world_from_base(back.base, robot.ee_in_base(back.q))
    np.testing.assert_allclose(plant.tool_position(), expected, atol=1e-3)
    np.testing.assert_allclose(robot.output(back), expected, atol=1e-12)
    if engine == "mujoco":  # the reported state is the engine's own: joints and base body
        data, body = plant.data, plant.model.body("base").id
        np.testing.assert_array_equal(back.q, data.qpos[plant._arm_q])
        np.testing.assert_allclose(back.base[:2], data.xpos[body][:2], atol=1e-12)
        heading = np.arctan2(data.xmat[body][3], data.xmat[body][0])
        assert abs((back.base[2] - heading + np.pi) % (2 * np.pi) - np.pi) < 1e-6
    position, rotation = plant.tool_pose()
    assert position.tolist() == plant.tool_position().tolist()
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-9)
    np.testing.assert_allclose(robot.output_of_tool(position, rotation), robot.output(back),
                               atol=1e-12 if engine == "model" else 1e-3)  # fmt: skip


@pytest.mark.parametrize("kind,engine", PITCH, ids=[f"{k}-{e}-p4" for k, e in PITCH])
def test_the_plant_s_own_tool_orientation_gives_the_model_s_pitch(kind, engine):
    robot = robot_on(kind, p=4)
    plant = _plant(robot, engine)
    state, _ = random_state(robot, np.random.default_rng(3))
    state.dq[:] = 0.0
    back = plant.layout.unpack(plant.reset(state))
    y = robot.output_of_tool(*plant.tool_pose())
    assert y.shape == (4,)
    np.testing.assert_allclose(y, robot.output(back), atol=1e-12 if engine == "model" else 1e-3)


@pytest.mark.parametrize("continuous", [False, True], ids=["held", "continuous"])
def test_on_the_model_the_logged_true_output_is_the_controller_s(continuous):
    """The nominal plant's tool is the model's: y_true is the logged y (exact sensing), so
    the true figures and the controller's view are one."""
    from pathfollow.run import run_scenario
    from pathfollow.scenarios import load_scenario

    scenario = load_scenario(
        "example1", ["duration=1.0", f"continuous_control={str(continuous).lower()}"]
    )
    result = run_scenario(scenario)
    assert result.truth_is_logged and result.engine == "model"
    robot, base = result.robot, np.c_[result["base_x"], result["base_y"], result["base_theta"]]
    fk = [robot.output(RobotState(q, dq, b)) for q, dq, b in zip(
        result.block("q"), result.block("dq"), base, strict=True)]  # fmt: skip
    np.testing.assert_allclose(result.block("y_true"), fk, atol=1e-12)  # Pinocchio's FK
    np.testing.assert_allclose(result.block("y"), fk, atol=1e-12)
    assert result.describe("y_true_1") == ("the true output y, from the plant's own tool pose", "m")


ARMS = [("panda-omni", kind) for kind in KINDS] + [("ur5-car", "car-like"), ("tiago", "diff-drive")]


@pytest.mark.parametrize("scenario,kind", ARMS, ids=[f"{s}-{k}" for s, k in ARMS])
def test_the_engine_s_tool_is_the_model_s_at_reset_for_real_arms(scenario, kind):
    """Torque arms from example-robot-data on every base kind: MuJoCo's tool site against the
    model's output at the engine's own state, to 1 mm (the chassis sits 0.4 mm into its tyres)."""
    from pathfollow.scenarios import load_scenario

    loaded = load_scenario(scenario, [f"robot.base='{kind}'", "controller.W={arm = 1.0}"])
    robot = loaded.build_robot()
    controller = loaded.build_controller(robot, loaded.build_path())
    state = loaded.initial_state(robot, controller)
    plant = MujocoPlant(robot)
    back = plant.layout.unpack(plant.reset(state))
    np.testing.assert_allclose(back.q, state.q, atol=1e-5)
    y = robot.output_of_tool(*plant.tool_pose())
    np.testing.assert_allclose(y, robot.output(back), atol=1e-3)


@pytest.mark.parametrize("kind", KINDS)
def test_a_long_hold_is_integrated_in_steps_of_at_most_a_millisecond(kind):
    from pathfollow.sim.plant import MAX_STEP

    robot = robot_on(kind)
    state, _ = random_state(robot, np.random.default_rng(3))
    u_m = np.linspace(-1.0, 1.0, robot.n)
    gamma_b = np.full(robot.base.delta_b, 0.3)
    gamma_s = np.full(robot.base.delta_s, 0.2)

    def held(period, pieces):
        plant = NominalPlant(robot)
        plant.reset(state)
        for _ in range(pieces):
            X = plant.advance(period / pieces, u_m, gamma_b, gamma_s)
        return X.copy()

    for period, steps in ((0.01, 10), (0.05, 50), (0.0025, 3)):
        # one advance of the period is its ⌈period / MAX_STEP⌉ RK4 steps, to the bit
        np.testing.assert_array_equal(held(period, 1), held(period, steps))
        fine = held(period, 50 * steps)
        plant = NominalPlant(robot)
        plant.reset(state)  # one RK4 step of the whole period, as the plant did before
        single = plant.rk4(plant.state(), period, u_m, gamma_b, gamma_s)
        split, whole = np.abs(held(period, 1) - fine).max(), np.abs(single - fine).max()
        # RK4 is of fourth order: k steps over the period err about k⁻⁴ times one step's
        assert split < max(2.0 * whole / steps**4, 1e-12), (period, split, whole)
    # up to MAX_STEP, one RK4 step a period (1 kHz runs as before)
    once = NominalPlant(robot)
    once.reset(state)
    np.testing.assert_array_equal(once.advance(MAX_STEP, u_m, gamma_b, gamma_s),
                                  once.rk4(once.layout.pack(state), MAX_STEP, u_m, gamma_b,
                                           gamma_s))  # fmt: skip
