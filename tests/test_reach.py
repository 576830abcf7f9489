"""The search of the postures inside the joint limits for the tool's nearest approach to a
path (control/reach.py), on which a path out of reach is refused at the start."""

import numpy as np
import pytest

from pathfollow import Path
from pathfollow.control import Controller, ControllerConfig
from pathfollow.control.reach import nearest_reach, squared_distance, tool_in_base
from pathfollow.robot import Mount, make_robot

ARMS = {
    "panda": "panda_hand_tcp",
    "ur5": "tool0",
    "tiago_no_hand": "arm_tool_link",
    "kinova": "j2s6s200_end_effector",  # continuous joints: no position limit
}
SQUARE = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0]]


def _robot_and_limits(arm: str, base: str):
    mount = Mount() if base == "fixed" else Mount(x=0.2, z=0.4, yaw=0.3)
    robot = make_robot(arm=arm, ee_frame=ARMS[arm], base=base, mount=mount)
    controller = Controller(robot, Path.from_waypoints(SQUARE, closed=True), ControllerConfig())
    middle = 0.5 * (controller.limits.q_min + controller.limits.q_max)
    return robot, controller.hard_limits, middle


def _circle(center: np.ndarray, through: bool = True) -> Path:
    """A horizontal circle of radius 3 cm; with ``through``, ``center`` is on it, not in it."""
    t = np.linspace(0.0, 2.0 * np.pi, 9)
    shift = 0.03 if through else 0.0
    pts = np.c_[center[0] + shift - 0.03 * np.cos(t), center[1] + 0.03 * np.sin(t),
                np.full(t.shape, center[2])]  # fmt: skip
    pts[-1] = pts[0]
    return Path.from_waypoints(pts, closed=True)


@pytest.mark.parametrize("arm", ["panda", "tiago_no_hand"])
def test_the_tools_jacobian_is_the_derivative_of_its_position(arm):
    robot, _, middle = _robot_and_limits(arm, "diff-drive")  # a mount turned by 0.3 rad
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = middle + rng.uniform(-0.5, 0.5, middle.shape)
        position, jacobian = tool_in_base(robot, q)
        np.testing.assert_allclose(position, robot.ee_in_base(q), atol=1e-12)
        steps = np.eye(len(q)) * 1e-6
        numeric = np.array([(robot.ee_in_base(q + e) - robot.ee_in_base(q - e)) / 2e-6
                            for e in steps]).T  # fmt: skip
        np.testing.assert_allclose(jacobian, numeric, atol=1e-7)


def test_the_fixed_searchs_gradient_is_the_derivative_of_its_distance():
    robot, _, middle = _robot_and_limits("panda", "fixed")
    path = _circle(np.array([0.5, 0.1, 0.4]))
    base = np.array([0.3, -0.2, 0.7])  # a base turned and moved
    step = 1e-6
    for lam in (0.05, 0.11):
        x = np.r_[middle + 0.2, lam]
        value, gradient = squared_distance(robot, path, base, x)
        numeric = [(squared_distance(robot, path, base, x + e)[0]
                    - squared_distance(robot, path, base, x - e)[0]) / (2 * step)
                   for e in np.eye(len(x)) * step]  # fmt: skip
        assert value > 0.01
        np.testing.assert_allclose(gradient, numeric, atol=1e-7)


@pytest.mark.parametrize("base", ["fixed", "diff-drive"])
@pytest.mark.parametrize("arm", list(ARMS))
def test_a_path_through_a_posture_inside_the_limits_is_never_refused(arm, base):
    """The search is local: what it must never do is refuse a path the arm reaches. Each path
    passes through the tool at a random posture inside the margined limits; the search starts
    from the middle of the preferred intervals, far from it."""
    robot, hard, middle = _robot_and_limits(arm, base)
    lower = np.where(np.isfinite(hard.q_lower), hard.q_lower, -np.pi)
    upper = np.where(np.isfinite(hard.q_upper), hard.q_upper, np.pi)
    rng = np.random.default_rng(11)
    for _ in range(4):
        q = rng.uniform(lower, upper)
        path = _circle(robot.ee_in_base(q))
        found = nearest_reach(robot, path, np.zeros(3), middle, hard.q_lower, hard.q_upper)
        assert found.distance == 0.0, (q, found)


def test_a_path_below_the_heights_the_limits_allow_is_found_out_of_reach_by_the_gap():
    # TIAGo's tool goes no lower than 0.044 m over its base (its torso at its lower bound),
    # 0.444 m on this 0.4 m mount: a circle 0.3 m under the floor is 0.744 m below that,
    # whatever the base does
    robot, hard, middle = _robot_and_limits("tiago_no_hand", "diff-drive")
    found = nearest_reach(robot, _circle(np.array([1.0, 0.0, -0.3]), through=False),
                          np.zeros(3), middle, hard.q_lower, hard.q_upper)  # fmt: skip
    assert found.distance == pytest.approx(0.3 + found.lowest, abs=1e-6)
    assert 0.4 < found.lowest < 0.5 < found.highest
    # the posture found puts the tool there, inside the limits
    assert robot.ee_in_base(found.q)[2] == pytest.approx(found.lowest, abs=1e-9)
    assert np.all(found.q >= hard.q_lower - 1e-12) and np.all(found.q <= hard.q_upper + 1e-12)


def test_a_fixed_arm_is_found_as_near_as_its_limits_let_it_come():
    # a circle 0.5 m under the fixed Panda's base: within its chain's length of its first
    # joint, but no posture inside its limits comes within 0.1 m of it
    robot, hard, middle = _robot_and_limits("panda", "fixed")
    path = _circle(np.array([0.0, 0.0, -0.5]), through=False)
    found = nearest_reach(robot, path, np.zeros(3), middle, hard.q_lower, hard.q_upper)
    assert 0.1 < found.distance < 0.15
    tool = robot.ee_in_base(found.q)
    assert np.linalg.norm(tool - found.point) == pytest.approx(found.distance, abs=1e-9)
    assert np.linalg.norm(found.point - np.asarray(path.point(found.lam))[:3]) < 1e-12
