"""The search of the postures inside the joint limits for the tool's nearest approach to a
path (control/reach.py), on which a path out of reach is refused at the start."""

import numpy as np
import pytest

from pathfollow import Path
from pathfollow.control import Controller, ControllerConfig
from pathfollow.control.reach import (
    HEIGHT_MARGIN,
    height_stops,
    nearest_reach,
    squared_distance,
    tool_in_base,
)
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


def _tilted_loop(center: np.ndarray, radius: float, rise: float) -> Path:
    """A loop of ``radius`` about ``center`` whose height swings ±``rise`` round it."""
    t = np.linspace(0.0, 2.0 * np.pi, 17)
    pts = np.c_[center[0] + radius * np.cos(t), center[1] + radius * np.sin(t),
                center[2] + rise * np.sin(t)]  # fmt: skip
    pts[-1] = pts[0]
    return Path.from_waypoints(pts, closed=True)


@pytest.mark.parametrize("arm", ["ur5", "tiago_no_hand"])
def test_a_loop_that_rises_past_the_tools_highest_stops_where_it_crosses_that_height(arm):
    """A loop whose top is above every height the tool reaches (the base moves in the plane):
    one stop ahead (where, moving forward, it climbs past the highest less the margin) and
    one behind (where it does so moving backward), each at that height; a loop well inside
    the heights has none."""
    robot, hard, middle = _robot_and_limits(arm, "omni")
    search = nearest_reach(robot, _circle(np.array([1.0, 0.0, 9.0]), through=False),
                           np.zeros(3), middle, hard.q_lower, hard.q_upper)  # fmt: skip
    highest = search.highest  # (the whole search: that circle is out of reach)
    tool = robot.ee_in_base(middle)
    path = _tilted_loop(np.array([2.0, 0.0, highest - 0.2]), 1.0, 0.3)
    stops = height_stops(robot, path, middle, hard.q_lower, hard.q_upper)
    assert stops is not None and len(stops.exits) == 1 and len(stops.entries) == 1
    assert "above" in stops.edges and "below" not in stops.edges
    for eta in (*stops.exits, *stops.entries):
        lam = path.project(_point_at(path, eta))
        z = float(path.point(lam)[2])
        assert z == pytest.approx(highest - HEIGHT_MARGIN, abs=2e-3)
    # forward from its start (in reach), the loop climbs out first and comes back later
    assert 0.0 < stops.exits[0] < stops.entries[0] < path.length
    inside = _tilted_loop(np.array([2.0, 0.0, tool[2]]), 1.0, 0.05)
    assert height_stops(robot, inside, middle, hard.q_lower, hard.q_upper) is None


def test_a_loop_that_leaves_the_heights_twice_a_lap_has_two_stops_each_way():
    """A loop whose height rises past the tool's highest twice round it: two exits, two
    entries, in order round the loop, each at that height less the margin; the run's notes
    name the exits and, for a run backward, the entries; the reference stops at the first
    exit running forward, and at the last entry (a lap behind) running backward."""
    from pathfollow.control.loops import stop_gap

    robot, hard, middle = _robot_and_limits("ur5", "omni")
    search = nearest_reach(robot, _circle(np.array([1.0, 0.0, 9.0]), through=False),
                           np.zeros(3), middle, hard.q_lower, hard.q_upper)  # fmt: skip
    highest = search.highest
    t = np.linspace(0.0, 2.0 * np.pi, 25)
    pts = np.c_[2.0 + np.cos(t), np.sin(t), highest - 0.2 + 0.3 * np.maximum(0, np.sin(2 * t))]
    pts[-1] = pts[0]
    path = Path.from_waypoints(pts, closed=True)
    stops = height_stops(robot, path, middle, hard.q_lower, hard.q_upper)
    assert stops is not None and len(stops.exits) == 2 and len(stops.entries) == 2
    exits, entries = np.sort(stops.exits), np.sort(stops.entries)
    assert 0.0 < exits[0] < entries[0] < exits[1] < entries[1] < path.length
    for eta in (*exits, *entries):
        z = float(path.point(path.project(_point_at(path, eta)))[2])
        assert z == pytest.approx(highest - HEIGHT_MARGIN, abs=2e-3)
    assert stop_gap(0.0, stops.exits, path.length, 1.0) == pytest.approx(exits[0])
    assert stop_gap(0.0, stops.entries, path.length, -1.0) == pytest.approx(
        path.length - entries[1]
    )
    controller = Controller(robot, path, ControllerConfig())
    note = next(n for n in controller.notes if "leaves the heights" in n)
    shown = ", ".join(f"{v:.3g}" for v in exits), ", ".join(f"{v:.3g}" for v in entries)
    assert f"at η1 = {shown[0]} m (run backward, at {shown[1]} m)" in note, note


def _point_at(path: Path, eta: float) -> np.ndarray:
    """The path's point at arc length η [m] (λ is arc length to within the spline's fit)."""
    lam = np.linspace(*path.lam_range, 20001)
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path.point(lam), axis=0), axis=1))]
    return np.asarray(path.point(np.interp(eta, arc, lam)))


def test_the_reference_brakes_onto_the_nearest_stop_in_the_direction_it_runs():
    """tangential_reference: a stop ahead is braked onto as an open path's end is (k_stop
    times the gap, when that is less than the speed asked), one a little behind too (it was
    overshot), one farther behind is not; backward, the entries; on a closed path the stops
    come round every lap."""
    from pathfollow.control.loops import CRUISE, STOP_SLACK, Reference, tangential_reference
    from pathfollow.control.records import structref_of

    k = 0.5

    def reference(speed, exits, entries, period):
        made = Reference(np.array([0.0]), np.array([speed]), CRUISE, 0.0, 0.0, 0,
                         np.array(exits, float), np.array(entries, float), period)  # fmt: skip
        return structref_of(made)

    ahead = reference(0.1, [5.0], [1.0], 0.0)
    assert tangential_reference(0.0, 2.0, 0.1, ahead, k) == (0.1, 0.0)  # 3 m off: cruise
    assert tangential_reference(0.0, 4.9, 0.1, ahead, k) == pytest.approx((0.05, -0.05))
    ref, _ = tangential_reference(0.0, 5.0 + 0.5 * STOP_SLACK, 0.0, ahead, k)
    assert ref < 0.0  # overshot a little: brought back
    assert tangential_reference(0.0, 5.0 + 2 * STOP_SLACK, 0.1, ahead, k) == (0.1, 0.0)
    back = reference(-0.1, [5.0], [1.0], 0.0)
    assert tangential_reference(0.0, 1.1, -0.1, back, k) == pytest.approx((-0.05, 0.05))
    assert tangential_reference(0.0, 4.0, -0.1, back, k) == (-0.1, 0.0)  # 3 m off
    lap = reference(0.1, [1.0], [], 10.0)  # a 10 m loop, three laps on
    assert tangential_reference(0.0, 30.9, 0.1, lap, k) == pytest.approx((0.05, -0.05))
    assert tangential_reference(0.0, 25.0, 0.1, lap, k) == (0.1, 0.0)
