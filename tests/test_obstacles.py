"""Obstacles: the distances and their derivatives against brute force and finite differences,
the barriers in closed loop (the base routes round a pillar while the end-effector stays on its
path; where no way round exists it stops on the path), the refusals, MuJoCo's scene."""

import math

import numpy as np
import pytest

from pathfollow.control import Controller
from pathfollow.control.obstacles import (
    BOX,
    CYLINDER,
    SPHERE,
    Obstacle,
    chain_points,
    footprint_distance,
    obstacle_terms,
    point_distance,
    segment_distance,
)
from pathfollow.robot import RobotState
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario
from pathfollow.sim import simulate

SHAPES = ((CYLINDER, np.array([0.2, 0.1, 0.15])), (BOX, np.array([0.3, 0.15, 0.2])),
          (SPHERE, np.array([0.25, 0.25, 0.25])))  # fmt: skip


def _surface_samples(kind, c, half, yaw, count=4000, seed=0):
    """Points on the obstacle's surface (to measure distances by brute force)."""
    rng = np.random.default_rng(seed)
    if kind == SPHERE:
        v = rng.normal(size=(count, 3))
        return c + half[0] * v / np.linalg.norm(v, axis=1, keepdims=True)
    if kind == CYLINDER:
        a = rng.uniform(0, 2 * np.pi, count)
        z = rng.uniform(-half[2], half[2], count)
        side = np.column_stack((half[0] * np.cos(a), half[0] * np.sin(a), z))
        r = half[0] * np.sqrt(rng.uniform(0, 1, count))
        cap = np.column_stack((r * np.cos(a), r * np.sin(a), np.sign(z) * half[2]))
        return c + np.vstack((side, cap))
    local = rng.uniform(-1, 1, size=(count, 3)) * half
    face = rng.integers(0, 3, count)
    local[np.arange(count), face] = np.sign(local[np.arange(count), face]) * half[face]
    cy, sy = math.cos(yaw), math.sin(yaw)
    R = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return c + local @ R.T


@pytest.mark.parametrize("kind, half", SHAPES)
def test_distances_and_their_gradients(kind, half):
    """Outside: the distance is the nearest surface point's (brute force over samples) and its
    gradient the finite difference of it; a segment's is the least over its points."""
    c, yaw = np.array([0.3, -0.2, 0.5]), 0.4
    rng = np.random.default_rng(1)
    surface = _surface_samples(kind, c, half, yaw)
    grad = np.zeros(3)
    for _ in range(30):
        p = c + rng.normal(size=3) * 0.6
        d = point_distance(kind, c, half, yaw, *p, False, grad)
        brute = np.linalg.norm(surface - p, axis=1).min()
        if d > 0.02:
            assert brute - 0.015 <= d <= brute + 1e-9
        g = grad.copy()
        h = 1e-6
        fd = [(point_distance(kind, c, half, yaw, *(p + h * e), False, grad)
               - point_distance(kind, c, half, yaw, *(p - h * e), False, grad)) / (2 * h)
              for e in np.eye(3)]  # fmt: skip
        np.testing.assert_allclose(g, fd, atol=1e-5)
        a, b = p, c + rng.normal(size=3) * 0.6
        ds, at = segment_distance(kind, c, half, yaw, a, b, False, grad)
        samples = [point_distance(kind, c, half, yaw, *(a + s * (b - a)), False, grad)
                   for s in np.linspace(0, 1, 2001)]  # fmt: skip
        # a value of the function, so no less than its least; the least of 2001 samples
        # (1-Lipschitz) is within a sample's spacing of that
        spacing = np.linalg.norm(b - a) / 2000
        assert min(samples) - spacing <= ds <= min(samples) + 1e-9
        assert 0.0 <= at <= 1.0


@pytest.mark.parametrize("kind, half", SHAPES)
def test_the_footprint_s_distance_is_its_rectangle_s(kind, half):
    """The base's footprint against an obstacle's footprint, in the plane: brute force over the
    rectangle's boundary and the obstacle's outline."""
    c, yaw = np.array([0.0, 0.0, 0.3]), 0.7
    rng = np.random.default_rng(2)
    grad, witness = np.zeros(3), np.zeros(3)
    length, width = 0.9, 0.6
    outline = _surface_samples(kind, c, half, yaw, 6000)[:, :2]
    for _ in range(20):
        base = np.array([*rng.uniform(-1.5, 1.5, 2), rng.uniform(-3, 3)])
        d = footprint_distance(kind, c, half, yaw, base, length, width, grad, witness)
        s = np.linspace(-0.5, 0.5, 400)
        edges = np.vstack([np.column_stack((s * length, np.full_like(s, sign * width / 2)))
                           for sign in (-1, 1)] +
                          [np.column_stack((np.full_like(s, sign * length / 2), s * width))
                           for sign in (-1, 1)])  # fmt: skip
        ct, st = math.cos(base[2]), math.sin(base[2])
        world = edges @ np.array([[ct, st], [-st, ct]]) + base[:2]
        brute = np.min(np.linalg.norm(world[:, None, :] - outline[None, :, :], axis=2))
        if d > 0.02:
            assert brute - 0.02 <= d <= brute + 3e-3
            # the witness is on the footprint's boundary, d from the obstacle along the gradient
            assert np.min(np.linalg.norm(world - witness[:2], axis=1)) < 3e-3


def test_the_arm_s_capsules_end_where_pinocchio_puts_the_joints():
    for name in ("tiago", "panda-omni", "experiment-90"):
        scenario = load_scenario(name)
        robot = scenario.build_robot()
        controller = scenario.build_controller(robot, scenario.build_path())
        rng = np.random.default_rng(0)
        out = np.zeros((robot.n + 1, 3))
        for _ in range(10):
            q = rng.uniform(np.maximum(robot.arm.lower, -3), np.minimum(robot.arm.upper, 3))
            chain_points(controller.obstacle_data, q, out)
            np.testing.assert_allclose(out, robot.arm.link_positions(q), atol=1e-12)


def _material_motion(robot, i, proot, q0, dq0, ddq, base0, nu_of, tau):
    """The world position at time tau of the point fixed in the arm's body i that is at
    ``proot`` (arm root) at tau = 0, under q(τ) = q0 + q̇0 τ + q̈ τ²/2 and the base moving with
    body velocity ν(τ) = nu_of(τ) (integrated finely)."""
    import pinocchio as pin

    model, data = robot.arm.model, robot.arm.model.createData()
    pin.forwardKinematics(model, data, q0)
    local = data.oMi[i + 1].actInv(proot)
    q = q0 + dq0 * tau + 0.5 * ddq * tau * tau
    pin.forwardKinematics(model, data, q)
    p = data.oMi[i + 1].act(local)
    pose = base0.copy()
    steps = 200
    for k in range(steps):  # midpoint rule on the base's pose
        s = (k + 0.5) / steps * tau
        nu = nu_of(s)
        th = pose[2] + 0.5 * (tau / steps) * nu[2]
        c, sn = math.cos(th), math.sin(th)
        pose = pose + (tau / steps) * np.array([c * nu[0] - sn * nu[1], sn * nu[0] + c * nu[1],
                                                 nu[2]])  # fmt: skip
    R, T = robot.data.mount_rotation, robot.data.mount_translation
    b = R @ p + T
    c, sn = math.cos(pose[2]), math.sin(pose[2])
    return np.array([pose[0] + c * b[0] - sn * b[1], pose[1] + sn * b[0] + c * b[1], b[2]])


def test_the_arm_s_rows_are_the_second_derivative_of_the_distance():
    """nᵀp̈ = drift + g_q q̈ + g_b u_b for a point of an arm capsule (the base turning and
    accelerating too), against the second difference of n·p along the motion; and ḣ is the
    distance's rate."""
    scenario = load_scenario("panda-omni")
    robot = scenario.build_robot()
    obstacle = Obstacle("sphere", (0.55, 0.25, 0.75), radius=0.1)
    path = scenario.build_path()
    controller = Controller(robot, path, scenario.build_controller(robot, path).config)
    data = controller.obstacle_data._replace(
        kind=np.array([SPHERE]), center=np.array([obstacle.center]),
        half=np.array([obstacle.half_extents]), yaw=np.zeros(1), velocity=np.zeros((1, 2)),
    )  # fmt: skip
    from pathfollow.control.obstacles import obstacle_work

    n, db = robot.n, robot.base.delta_b
    rng = np.random.default_rng(4)
    q0 = np.array([0.3, 0.4, -0.2, -1.6, 0.1, 2.0, 0.5])[:n]
    dq0 = rng.normal(size=n) * 0.4
    ddq = rng.normal(size=n) * 0.8
    gamma, u_b, rho = np.array([0.2, -0.1, 0.3]), np.array([0.5, 0.3, -0.4]), -10.0
    base0 = np.array([0.1, -0.2, 0.6])
    import pinocchio as pin

    arm = robot.arm
    pin.computeAllTerms(arm.model, arm.data, q0, dq0)
    work = obstacle_work(1, n, db, 0, arm.data.J, arm.data.dJ)
    chain_points(data, q0, work.points)
    S, dS = np.eye(3), np.zeros((0, 3, 3))
    obstacle_terms(data, work, 0.0, base0, np.zeros(0), gamma, rho, 1e-3, S, dS, dq0,
                   robot.data.mount_rotation, robot.data.mount_translation, True)  # fmt: skip
    pairs = [p for p in range(1, n + 1) if np.isfinite(work.h[p])]
    assert pairs, work.h
    grad = np.zeros(3)
    for pair in pairs:
        i = pair - 1
        # the closest point on segment i, at tau = 0, and the gradient there
        p0, p1 = work.points[i], work.points[i + 1]
        world = [_material_motion(robot, i, p, q0, dq0, ddq, base0, lambda s: gamma, 0.0)
                 for p in (p0, p1)]  # fmt: skip
        _, at = segment_distance(SPHERE, data.center[0], data.half[0], 0.0, world[0], world[1],
                                 False, grad)  # fmt: skip
        normal = grad.copy()
        proot = p0 + at * (p1 - p0)
        gamma_dot = rho * gamma + u_b

        def f(tau, i=i, proot=proot, gamma_dot=gamma_dot, normal=normal):
            point = _material_motion(robot, i, proot, q0, dq0, ddq, base0,
                                     lambda s: gamma + gamma_dot * s, tau)  # fmt: skip
            return normal @ point

        h = 1e-4
        first = (f(h) - f(-h)) / (2 * h)
        second = (f(h) - 2 * f(0.0) + f(-h)) / (h * h)
        predicted = work.drift[pair] + work.g_q[pair] @ ddq + work.g_b[pair] @ u_b
        assert work.hdot[pair] == pytest.approx(first, rel=1e-5, abs=1e-7)
        assert predicted == pytest.approx(second, rel=1e-3, abs=1e-4)


def test_the_base_goes_round_a_pillar_and_the_end_effector_stays_on_its_path():
    """experiment-90-pillar: a pillar of radius 0.15 m in the base's way. Every part keeps the
    clearance, the end-effector stays within 1 mm of the path after settling, no limit is
    passed, and the base's route leaves the one it takes without the pillar."""
    scenario = load_scenario("experiment-90-pillar")
    result = run_scenario(scenario)
    s = result.summary()
    assert s["termination"] == "completed"
    assert s["obstacle_clearance_min"] >= scenario.values["controller"]["clearance"]
    assert s["cross_track_max_ss"] <= 1e-3 and s["speed_error_rms_ss"] <= 1e-3
    assert s["joint_limit_violation_max"] == 0.0 and s["joint_velocity_violation_max"] == 0.0
    assert s["input_violation_max"] == 0.0 and s["base_limit_violation_max"] <= 1e-8
    assert s["laps"] > 1.0  # it went on round the loop, past the pillar
    free = run_scenario(load_scenario("experiment-90-pillar", ["obstacles=[]"]))
    route = np.column_stack((result["base_x"], result["base_y"]))
    plain = np.column_stack((free["base_x"], free["base_y"]))
    near = (result.t > 60) & (result.t < 80)
    assert np.linalg.norm(route[near] - plain[near], axis=1).max() > 0.1
    # without the pillar the base would have run into it
    from pathfollow.control.obstacles import robot_distances

    data = result.obstacle_data
    closest = min(robot_distances(data, free.robot, t, q, (x, y, th)).min()
                  for t, q, x, y, th in zip(free.t[::20], free.block("q")[::20],
                                            free["base_x"][::20], free["base_y"][::20],
                                            free["base_theta"][::20], strict=True))  # fmt: skip
    assert closest < 0.0


def test_where_no_way_round_exists_the_robot_waits_on_the_path_and_says_where():
    """A pillar 0.2 m inside the base's route where the arm cannot reach round it: the output
    stops on the path before it, every part clear of it, and the diagnosis names it."""
    sets = ["duration=40", 'obstacles=[{shape = "cylinder", center = [0.204, 0.639, 1.0], '
            'radius = 0.15, height = 2.0}]']  # fmt: skip
    result = run_scenario(load_scenario("experiment-90", sets))
    s = result.summary()
    assert s["obstacle_clearance_min"] >= 0.05
    assert s["cross_track_max_ss"] <= 1e-3
    assert abs(result["eta2"][-1]) < 1e-3 and s["eta1_final"] < 2.5
    text = " ".join(s["diagnosis"])
    assert "obstacle 1 (cylinder)" in text and "waits on the path" in text


def test_a_moving_obstacle_is_kept_clear_of():
    """A box drifting at 2 mm/s where the pillar stands: the base goes round it as it moves."""
    sets = ['obstacles=[{shape = "box", center = [0.228, -0.474, 0.5], size = [0.3, 0.3, 1.0], '
            "yaw_deg = 20, velocity = [0.0, 0.002]}]"]  # fmt: skip
    s = run_scenario(load_scenario("experiment-90-pillar", sets)).summary()
    assert s["obstacle_clearance_min"] >= 0.05
    assert s["cross_track_max_ss"] <= 1e-3 and s["laps"] > 1.0


def test_the_arm_s_links_are_kept_clear_of_an_obstacle_above_the_base():
    """A ball just above where the elbow passes: the arm goes under it (without the barrier
    its capsules would come within 3 cm), the end-effector on its path."""
    sets = ["duration=30", 'obstacles=[{shape = "sphere", center = [0.25, 0.82, 1.13], '
            "radius = 0.08}]"]  # fmt: skip
    result = run_scenario(load_scenario("experiment-90", sets))
    s = result.summary()
    assert s["obstacle_clearance_min"] >= 0.05 and s["cross_track_max_ss"] <= 1e-3
    from pathfollow.control.obstacles import robot_distances

    free = run_scenario(load_scenario("experiment-90", ["duration=30"]))
    closest = min(robot_distances(result.obstacle_data, free.robot, t, q, (x, y, th)).min()
                  for t, q, x, y, th in zip(free.t[::10], free.block("q")[::10],
                                            free["base_x"][::10], free["base_y"][::10],
                                            free["base_theta"][::10], strict=True))  # fmt: skip
    assert closest < 0.04


def test_on_mujoco_the_obstacles_are_bodies_of_the_scene():
    import mujoco

    from pathfollow.sim.mujoco_plant import MujocoPlant

    scenario = load_scenario("experiment-90-pillar")
    robot = scenario.build_robot()
    moving = Obstacle("sphere", (2.5, 0.0, 0.5), radius=0.1, velocity=(0.0, 0.2))
    plant = MujocoPlant(robot, None, [*scenario.build_obstacles(), moving])
    names = [plant.model.geom(i).name for i in range(plant.model.ngeom)]
    assert "obstacle_1" in names and "obstacle_2" in names
    capsules = [i for i in range(plant.model.ngeom)
                if plant.model.geom_type[i] == mujoco.mjtGeom.mjGEOM_CAPSULE]  # fmt: skip
    assert len(capsules) >= robot.n - 1  # the arm's links collide with them
    controller = scenario.build_controller(robot, scenario.build_path())
    initial = scenario.initial_state(robot, controller)
    plant.reset(initial)
    for _ in range(500):
        plant.advance(1e-3, np.zeros(robot.n), np.zeros(robot.base.delta_b), np.zeros(0))
    slot = plant._moving[0][0]
    assert plant.data.mocap_pos[slot][1] == pytest.approx(0.2 * plant.data.time, abs=2e-3)
    result = simulate(controller, initial, 3.0, plant=plant)
    assert result.termination == "completed"
    assert result.summary()["obstacle_clearance_min"] > 0.05


def test_a_start_inside_an_obstacle_and_a_path_through_one_are_refused():
    scenario = load_scenario("experiment-90")
    robot, path = scenario.build_robot(), scenario.build_path()
    config = scenario.build_controller(robot, path).config
    with pytest.raises(ValueError, match=r"obstacles\[1\].*path itself runs through"):
        Controller(robot, path, config, [Obstacle("sphere", (1.5, 0.0, 0.65), radius=0.05)])
    controller = Controller(robot, path, config, [Obstacle("box", (1.9, -0.3, 0.2),
                                                           size=(0.3, 0.3, 0.4))])  # fmt: skip
    initial = scenario.initial_state(robot, controller)
    with pytest.raises(ValueError, match=r"obstacles\[1\].*overlaps the robot at the start"):
        simulate(controller, initial, 1.0)
    with pytest.raises(ValueError, match="radius"):
        Obstacle("cylinder", (0, 0, 0), radius=-1.0, height=1.0)
    with pytest.raises(ValueError, match="shape"):
        Obstacle("cone", (0, 0, 0))
    # a size its shape does not read was ignored: a box given a radius kept only its size
    with pytest.raises(ValueError, match=r"^radius: got 0.3; a box takes size \[m\], not radius"):
        Obstacle("box", (0, 0, 0), radius=0.3, size=(0.2, 0.2, 0.2))
    with pytest.raises(ValueError, match=r"^height: got 1.0; a sphere takes radius \[m\]"):
        Obstacle("sphere", (0, 0, 0), radius=0.3, height=1.0)
    assert RobotState  # (the state record the start is checked in)


@pytest.mark.parametrize("name", ["tiago", "ur5-car", "panda-omni"])
def test_other_bases_keep_clear_of_a_pillar_in_their_way(name):
    """A pillar 0.3 m off the path beside where each base kind drives halfway through its run
    (differential drive, car-like, omni): every part keeps the clearance and the end-effector
    its path, whether the base gets round or waits on the path."""
    free = run_scenario(load_scenario(name))
    k = len(free.t) // 2
    base = np.array([free["base_x"][k], free["base_y"][k]])
    path = load_scenario(name).build_path()
    z = free.block("y")[k][2]
    near = path.point(path.project(np.array([*base, z])))[:2]
    center = base + 0.3 * (base - near) / np.linalg.norm(base - near)
    sets = [f'obstacles=[{{shape = "cylinder", center = [{center[0]:.4f}, {center[1]:.4f}, 1.0], '
            "radius = 0.12, height = 2.0}]"]  # fmt: skip
    s = run_scenario(load_scenario(name, sets)).summary()
    assert s["termination"] == "completed"
    assert s["obstacle_clearance_min"] >= 0.05
    assert s["cross_track_max_ss"] <= 1e-3
    assert s["joint_limit_violation_max"] == 0.0 and s["input_violation_max"] == 0.0


def test_an_obstacle_that_drives_into_the_robot_is_reported_as_an_overlap_and_the_path_regained(
    tmp_path,
):
    """A cylinder crossing TIAGo's route at 0.2 m/s, head on to where its output goes: the
    one-period QP backs the output off along its path, then gives way on it and on the
    barriers (stage 4), and the cylinder comes into the robot (docs/limits.md, what the
    reactive design cannot do; 73.7 mm). The diagnosis said "came within -33.7 mm"; it says
    they overlapped, and by how much. Once the cylinder has passed, the output is back on
    the path. (At 0.1 m/s whether it comes in hangs on the last bits of the state: the start's
    heading changed by 1e-9 to 1e-7° gave 33 mm in three of four runs and 51.6 mm kept in
    one; at 0.2 m/s 73.7 mm in each.)"""
    scenario = tmp_path / "crossing.toml"
    scenario.write_text(
        'extends = "tiago"\nduration = 30.0\n[[obstacles]]\nshape = "cylinder"\n'
        "center = [1.3, 2.5, 0.5]\nradius = 0.1\nheight = 1.6\nvelocity = [0.0, -0.2]\n"
    )
    result = run_scenario(load_scenario(str(scenario)))
    summary = result.summary()
    assert summary["termination"] == "completed"
    overlap = -summary["obstacle_clearance_min"]
    line = next(d for d in summary["diagnosis"] if "obstacle" in d and "clearance" in d)
    assert overlap > 0.0  # the reactive design's limit, measured (73.7 mm): the case here
    assert f"and an obstacle overlapped by {1e3 * overlap:.1f} mm at t = " in line, line
    assert "within -" not in line, line
    cross = np.linalg.norm(result.block("xi1"), axis=1)
    assert cross[result.t > 28.0].max() < 1e-3  # back on its path
