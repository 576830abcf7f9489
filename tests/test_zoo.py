"""A subset of the robot zoo (scripts/robot_zoo.py, docs/robots.md) in CI: robots the project
was never tuned for, from default settings, at least 0.2 m off their paths."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import robot_zoo

CELLS = [
    # the example: an xArm7 on a car-like base diverged at t = 13.3 s; from its
    # best-conditioned posture (its ±360° limits give none) it was then held on the path by
    # the steering rate, stopping and creeping, while its base was free to race (up to
    # 20 m/s², any speed); with a real car-like base's bounds (1 m/s, 2 m/s²) it followed,
    # and with the base's speed lowered toward full steering lock it slows on the path where
    # its base turns at lock (limits.steering_speed_share; docs/robots.md gives the trade);
    # with the base's carry, a car-like base's default, it follows
    ("xarm7", "car-like", "loop", "follows"),
    # Kinova's base, its steering at full lock, sped up to 0.9 m/s while the tool waited and
    # the arm left its path by 3.6-5.7 mm; with its speed lowered at lock it stays on it
    ("kinova", "car-like", "s-curve", ("follows", "slowed")),
    # SO-101 on a car-like S tighter than its base can turn: the base's carry, uncapped,
    # shuttled its base at 0.5 m/s under the tool, which left its path by 2.8 mm
    ("so101", "car-like", "s-curve", ("follows", "slowed", "stops on the path")),
    # Kinova (continuous joints) from its reference posture (a singular start before; then
    # a posture drawn near its home clipped to a stop; now its SRDF home)
    ("kinova", "omni", "loop", "follows"),
    # SO-100's tool frame shares its name with a joint (a traceback before)
    ("so100", "diff-drive", "loop", "follows"),
    # the Unitree Z1 ("Several frames match" before) on a path out of its reach: it stops
    ("z1", "fixed", "out-of-reach", "stops on the path"),
    ("panda", "fixed", "out-of-reach", "stops on the path"),
    # Talos' arm reaches the path, but its shoulder's torque cannot hold it there: out of
    # reach (it left the path, 28 mm, and the table said "off the path")
    ("talos_arm", "fixed", "out-of-reach", "out of reach"),
    # Bravo 7 cannot hold itself at a third of its postures: its shoulder sank through its
    # velocity barrier (by 2.5 rad/s) and the arm ended 0.77 m off the path; the holding rows
    # keep it where its inputs hold it, and it stops on the path where they bind
    ("bravo7_no_ee", "fixed", "out-of-reach", "stops on the path"),
]


@pytest.mark.parametrize(
    "arm,base,path,outcome", CELLS, ids=[f"{c[0]}-{c[1]}-{c[2]}" for c in CELLS]
)
def test_a_zoo_cell(tmp_path, arm, base, path, outcome):
    cell = robot_zoo.run_cell(arm, base, path, tmp_path)
    assert cell is not None
    assert cell.outcome in ((outcome,) if isinstance(outcome, str) else outcome), cell
    if cell.outcome != "follows":
        assert cell.detail, cell  # the limit that holds it, by name
    assert cell.violation == 0.0, cell  # no limit passed, on the nominal plant
    if cell.outcome == "out of reach":  # the nearest point it can hold, and the limit
        assert "closer than" in cell.detail and "binding: " in cell.detail, cell
        return
    assert cell.cross_mm is not None and cell.cross_mm <= 1.0, cell


def test_a_short_chain_on_a_car_like_base_stays_on_its_path(tmp_path, monkeypatch):
    """TriFinger's finger (example-robot-data's finger_edu, 0.34 m of reach, not a zoo arm)
    on the zoo's car-like loop: with the base's carry, a car-like base's default, its base
    shuttled under a finger held at its limits and the path gave way by 43 mm. The carry
    yields while a limit holds the output back, and the finger waits or slows on its path."""
    monkeypatch.setitem(robot_zoo.ARMS, "finger_edu", "finger_tip_link")
    cell = robot_zoo.run_cell("finger_edu", "car-like", "loop", tmp_path)
    assert cell is not None
    assert cell.outcome in ("follows", "slowed", "stops on the path"), cell
    assert cell.cross_mm is not None and cell.cross_mm <= 1.0, cell
    assert cell.violation == 0.0, cell


def _cell_scenario(tmp_path, arm, kind):
    from pathfollow.scenarios import load_scenario

    h0, reach = robot_zoo.geometry(arm, "fixed")
    points, closed = robot_zoo.waypoints(kind, "fixed", h0, reach)
    file = tmp_path / f"{arm}-{kind}.toml"
    file.write_text(robot_zoo.scenario_text(arm, "fixed", kind, points, closed))
    return load_scenario(str(file))


def test_the_nearest_reach_tells_a_path_out_of_reach_from_one_within_it(tmp_path):
    """:func:`robot_zoo.nearest_reach`, which the table's "out of reach" rests on: the Panda's
    out-of-reach ellipse has points it holds (it stops on the path there); TIAGo's has none
    inside its limits; Talos' has points inside its position limits, but none its inputs
    hold against gravity (without that condition it would be 0)."""
    assert robot_zoo.nearest_reach(_cell_scenario(tmp_path, "panda", "out-of-reach"))[0] < 1e-3
    assert robot_zoo.nearest_reach(_cell_scenario(tmp_path, "tiago_no_hand",
                                                  "out-of-reach"))[0] > 0.05  # fmt: skip
    assert robot_zoo.nearest_reach(_cell_scenario(tmp_path, "talos_arm",
                                                  "out-of-reach"))[0] > 5e-3  # fmt: skip


def _first_seconds(tmp_path, arm, base, kind, seconds, extra=()):
    """The zoo cell's scenario, run for its first ``seconds`` (no settling time), with the
    scenario's ``extra`` settings."""
    from pathfollow.run import run_scenario
    from pathfollow.scenarios import load_scenario

    h0, reach = robot_zoo.geometry(arm, base)
    file = tmp_path / "cell.toml"
    points, closed = robot_zoo.waypoints(kind, base, h0, reach)
    file.write_text(robot_zoo.scenario_text(arm, base, kind, points, closed))
    overrides = [f"duration={seconds}", "settle_s=0", "log_rate=1000", *extra]
    result = run_scenario(load_scenario(str(file), overrides))
    return result, result.summary()


def test_a_car_like_base_carries_its_arm_instead_of_leaving_it_to_stretch(tmp_path):
    """The xArm7 on its car-like loop: with eq. (32)'s r_b = 0 (carry_rate = 0) the base
    moves only as far as eq. (31)'s pull on the arm drags it, and falls behind: the tool
    drifts 0.73 m from h*, its place in the base frame at the preferred posture, the arm at
    the edge of its reach. The carry (a car-like base's default, carry_rate = 0.5) brings it
    back within 0.06 m in about 11 s and keeps it there. Both with the constant W = I these
    figures were measured with: under the inertia-weighted W, the default for a torque arm
    since, the carry holds the tool 0.11 m from h* (0.74 m without it; docs/controller.md)."""

    def drift(result):  # |h − h*|: the tool's distance from its place in the base frame
        x, y, th = result["base_x"], result["base_y"], result["base_theta"]
        dx, dy = result["y_1"] - x, result["y_2"] - y
        h = result.limits.carry_target
        ex = np.cos(th) * dx + np.sin(th) * dy - h[0]
        ey = -np.sin(th) * dx + np.cos(th) * dy - h[1]
        return np.hypot(ex, ey)

    constant = "controller.W='identity'"
    carried, s = _first_seconds(tmp_path, "xarm7", "car-like", "loop", 20.0, [constant])
    left, _ = _first_seconds(tmp_path, "xarm7", "car-like", "loop", 20.0,
                             [constant, "controller.carry_rate=0"])  # fmt: skip
    assert carried.limits.carry_rate == 0.5 and left.limits.carry_rate == 0.0
    late = carried.t >= 12.0
    assert drift(left)[late].min() > 0.5  # the arm stretched, its base behind
    assert drift(carried)[late].max() < 0.06, drift(carried)[late].max()
    assert s["termination"] == "completed"


def test_a_car_like_base_at_full_steering_lock_slows_instead_of_racing(tmp_path):
    """Kinova's car-like S-curve: where the path turns harder than the steering can, the
    steering at its bound leaves the base's speed as the only way to turn it (yaw rate
    v tan ψ / L), and the step sped the base up to 0.9 m/s, 0.9 of its bound, while the
    tool waited, until the arm could no longer cancel it. The speed's bound, lowered toward
    full lock to limits.steering_speed_share of it, keeps the base slow there and the tool
    on its path (the same run with the share at 1 is the case). Both with eq. (32)'s r_b = 0
    (controller.carry_rate = 0): the base's carry, a car-like base's default, keeps this base
    from reaching the case."""
    from pathfollow.control.limits import STEERING_SPEED_SHARE

    # (and with the constant W = I: under the inertia-weighted W, a torque arm's default, this
    # S is taken without reaching full lock)

    def at_lock(result):  # the base's fastest speed with its steering at 95 % of its bound
        psi, gamma = np.abs(result["psi_1"]), np.abs(result["gamma_1"])
        lock = psi >= 0.95 * result.hard_limits.psi_max
        assert lock.any()  # the case: the steering reaches its bound
        return float(gamma[lock].max())

    paper = "controller.carry_rate=0"  # (the base's carry, the default, avoids the case)
    # from the middle of its limits: from its SRDF home (the default) the S it is given there
    # is taken without reaching full lock
    middle = "controller.posture=middle"
    constant = "controller.W='identity'"
    racing = "limits.steering_speed_share=1"
    free, _ = _first_seconds(tmp_path, "kinova", "car-like", "s-curve", 18.0,
                             [paper, middle, constant, racing])  # fmt: skip
    held, s = _first_seconds(tmp_path, "kinova", "car-like", "s-curve", 18.0,
                             [paper, middle, constant, "settle_s=15"])  # fmt: skip
    bound = float(held.hard_limits.gamma_max[0])
    assert at_lock(free) > 0.8 * bound  # the base raced at lock
    # the steering swings into lock faster than the base (2 m/s²) sheds its speed, which
    # comes down to the share's bound from above (0.3 m/s here, against 0.225)
    assert at_lock(held) <= 1.6 * STEERING_SPEED_SHARE * bound, at_lock(held)
    assert s["termination"] == "completed"
    assert s["cross_track_max_ss"] <= 1e-3, s["cross_track_max_ss"]
    assert s["base_limit_violation_max"] == 0.0


def test_barriers_that_cannot_be_held_are_held_as_nearly_as_the_inputs_allow(tmp_path, monkeypatch):
    """A fixed arm on a path it cannot reach: within 3 s the barriers and the input bounds
    cannot all be met (27 periods of the UR3's ellipse). On SO-100's S, stage 4 dropped the
    barriers, and the path's penalties drove the wrist to 26 rad/s past its limit within a
    step; the barriers softened (slack rows) brake as hard as the inputs allow, and no limit
    is passed. (SO-100's S is now refused at the start: none of its points is within the
    arm's reach; the UR3's ellipse is too, no posture inside its limits coming within 113 mm
    of it, so the start's reach check is told here that it is in reach, to drive the QP
    there.)"""
    from pathfollow.control import controller as module
    from pathfollow.control.reach import Reach

    def in_reach(robot, path, base, q, lower, upper):
        return Reach(0.0, 0.0, np.zeros(3), q, np.nan, np.nan)

    monkeypatch.setattr(module, "nearest_reach", in_reach)
    result, s = _first_seconds(tmp_path, "ur3", "fixed", "out-of-reach", 3.0)
    assert s["termination"] == "completed"
    assert (result["limit_stage"] == 4).any()  # the case: barriers infeasible
    for key in ("joint_limit_violation_max", "joint_velocity_violation_max",
                "input_violation_max"):  # fmt: skip
        assert s[key] == 0.0, (key, s[key])


def test_a_posture_the_arm_cannot_hold_against_gravity_is_not_preferred(tmp_path):
    """PR2's best-conditioned posture needs 39 N·m at its shoulder, of 30 (its counterbalance
    springs are not in the model): the arm fell through every limit. The preferred posture is
    now one it holds with at most 80 % of each joint's effort, and it follows its loop."""
    from pathfollow.control.controller import HOLDING_SHARE

    result, s = _first_seconds(tmp_path, "pr2", "omni", "loop", 2.0)
    arm = result.robot.arm
    effort = arm.actuator.gain * arm.actuator.limit
    posture = 0.5 * (result.limits.q_min + result.limits.q_max)
    assert arm.holding_share(posture, effort) <= HOLDING_SHARE
    assert s["termination"] == "completed"
    for key in ("joint_limit_violation_max", "joint_velocity_violation_max",
                "input_violation_max"):  # fmt: skip
        assert s[key] == 0.0, (key, s[key])


def _preferred_posture(arm, ee_frame, **settings):
    from pathfollow import Path as Curve
    from pathfollow.control import Controller, ControllerConfig
    from pathfollow.robot import make_robot

    robot = make_robot(arm=arm, ee_frame=ee_frame, base="fixed")
    square = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0]]
    controller = Controller(robot, Curve.from_waypoints(square, closed=True),
                            ControllerConfig(**settings))  # fmt: skip
    return robot.arm, 0.5 * (controller.limits.q_min + controller.limits.q_max)


def test_a_reference_angle_a_turn_outside_the_limits_is_the_same_angle_inside():
    """Kinova's SRDF home gives j2s6s200_joint_3 −90°, a joint whose range is [19°, 341°]:
    the same posture as 270°, where it is preferred. It was clipped to 19°, its stop, and as
    that start was nearly singular a posture near it drawn at random was preferred instead."""
    arm, posture = _preferred_posture("kinova", "j2s6s200_end_effector")
    i = arm.joint_names.index("j2s6s200_joint_3")
    assert arm.reference[i] == pytest.approx(1.5 * np.pi, abs=1e-3)
    assert arm.lower[i] < arm.reference[i] < arm.upper[i]
    np.testing.assert_allclose(posture, arm.reference, atol=1e-12)  # the home, as it is


@pytest.mark.parametrize("margin_deg", [0.5, 0.0])
def test_a_reference_posture_against_the_stops_is_not_preferred_there(margin_deg):
    """b1_z1's arm home (example-robot-data's SRDF state "standing_with_arm_home") folds the
    Z1 with joint2 and joint3 on their limits: the barriers keep the arm off them, and a
    preferred interval centred there pulls it into them. Those joints prefer the middle of
    their limits (with no margin too: on the limit is at it); the others keep the home."""
    from pathfollow.control.limits import LimitsConfig

    limits = LimitsConfig(position_margin=np.radians(margin_deg))
    arm, posture = _preferred_posture("b1_z1", "gripperStator", limits=limits)
    stops = [arm.joint_names.index(j) for j in ("joint2", "joint3")]
    assert all(arm.reference[i] in (arm.lower[i], arm.upper[i]) for i in stops)  # the case
    middle = 0.5 * (arm.lower + arm.upper)
    np.testing.assert_allclose(posture[stops], middle[stops])
    others = [i for i in range(len(posture)) if i not in stops]
    np.testing.assert_allclose(posture[others], arm.reference[others])
    room = np.minimum(posture - arm.lower, arm.upper - posture)
    assert room.min() > np.radians(10.0), np.degrees(room)


def test_a_z1_from_its_folded_home_follows_a_loop_in_its_reach(tmp_path, monkeypatch):
    """The zoo's fixed loop about b1_z1's tool: about its home against the stops (nearly
    singular there, so a posture drawn near it was preferred, joint2 0.4° off its stop) it
    stopped on the path at joint4's upper limit; from the middle of those joints' limits it
    follows."""
    monkeypatch.setitem(robot_zoo.ARMS, "b1_z1", "gripperStator")
    cell = robot_zoo.run_cell("b1_z1", "fixed", "loop", tmp_path)
    assert cell is not None and cell.outcome == "follows", cell
    assert cell.violation == 0.0, cell


def test_an_arm_too_weak_for_its_weight_keeps_to_the_postures_it_holds(tmp_path):
    """Bravo 7's shoulder needs 11.3 N·m of its 9 in the middle of its range: on its fixed
    loop it sank at its input bound through its velocity barrier (by 2.1 rad/s, at
    t = 0.9 s). With the holding rows (an arm that needs more than 90 % of a bound somewhere
    keeps them) the torque that holds it stays inside 90 % of each bound at every logged
    period, and no limit is passed. An arm that holds itself everywhere (the Panda) pays for
    no such rows."""
    from pathfollow.control.limits import HOLDING_ROWS_SHARE, needs_holding
    from pathfollow.robot import make_robot

    result, s = _first_seconds(tmp_path, "bravo7_no_ee", "fixed", "loop", 3.0)
    assert result.hard_limits.holding
    assert s["termination"] == "completed"
    for key in ("joint_limit_violation_max", "joint_velocity_violation_max",
                "input_violation_max"):  # fmt: skip
        assert s[key] == 0.0, (key, s[key])
    arm = result.robot.arm
    effort = arm.actuator.gain * arm.actuator.limit
    q = result.block("q")
    shares = [arm.holding_share(q[k], effort) for k in range(0, len(q), 10)]
    assert max(shares) <= HOLDING_ROWS_SHARE * (1 + 1e-3), max(shares)
    panda = make_robot(arm="panda", ee_frame="panda_hand_tcp", base="fixed").arm
    assert not needs_holding(panda, panda.actuator.gain * panda.actuator.limit)


def test_a_joint_driven_past_its_velocity_limit_by_its_neighbours_is_held():
    """TIAGo Pro on a car-like loop: its fifth joint, nearly unloaded, is driven by the
    others' accelerations, which change within a 1 ms period, and gained 0.01 rad/s a period
    beyond the velocity rows' one-period prediction, until it passed its limit by 0.06 rad/s
    at t = 0.3 s. The rows now add what the last period's prediction missed
    (limits.velocity_drift)."""
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        _, s = _first_seconds(Path(folder), "tiago_pro", "car-like", "loop", 1.0)
    assert s["termination"] == "completed"
    assert s["joint_velocity_violation_max"] == 0.0
    assert s["joint_limit_violation_max"] == 0.0


def test_a_run_of_a_few_arms_updates_only_their_rows():
    head = "| arm | base | path | outcome |\n|---|---|---|---|"
    old = f"\n{head}\n| ur3 | omni | loop | a |\n| ur5 | omni | loop | b |\n"
    new = f"{head}\n| ur3 | omni | loop | c |\n| z1 | fixed | loop | d |"
    assert robot_zoo.merged(old, new).splitlines() == [
        *head.splitlines(), "| ur3 | omni | loop | c |", "| ur5 | omni | loop | b |",
        "| z1 | fixed | loop | d |",
    ]  # fmt: skip


def test_an_arm_whose_path_is_out_of_reach_waits_still_at_the_nearest_point_it_holds(tmp_path):
    """SO-100 on a fixed base, an S it cannot reach (no posture it holds comes within 90 mm).
    By default stage 3 runs into the path exact for a period now and then, and its rows weigh
    each cross-track direction by its own norm: the arm keeps moving at its barriers, 0.5-0.9
    rad/s, 127-159 mm from the path. With ``limits.wait_out_of_reach`` a period whose
    cross-track rows cannot be met makes the next one start at stage 3, those rows share one
    weight (their least squares is the nearest point) and the joints are damped there: the
    arm waits still at the nearest point it can hold."""
    from pathfollow.run import run_scenario
    from pathfollow.scenarios import load_scenario

    scenario = _cell_scenario(tmp_path, "so100", "s-curve")
    nearest, _ = robot_zoo.nearest_reach(scenario, starts=10)
    file = tmp_path / "so100-s-curve.toml"
    file.write_text(file.read_text() + "\n[limits]\nwait_out_of_reach = true\n")
    result = run_scenario(load_scenario(str(file)))
    assert result.summary()["termination"] == "completed"
    late = result["t"] >= 25.0
    cross = np.hypot(result["xi1_1"][late], result["xi1_2"][late])
    assert np.all(cross <= nearest + 2e-3), (cross.max(), nearest)  # at its nearest point
    speeds = np.abs(np.stack([result[f"dq_{j + 1}"][late] for j in range(result.robot.n)]))
    assert speeds.max() <= 0.01, speeds.max()  # and still
    assert np.all(result["limit_stage"][late] == 3)  # the cross-track rows given way
    assert np.ptp(result["eta1"][late]) <= 1e-3  # not running along the path


def _assert_no_limit_passed(s):
    """Every limit violation in the summary ``s`` is exactly 0 (the nominal plant)."""
    for key in ("joint_limit_violation_max", "joint_velocity_violation_max",
                "input_violation_max", "base_limit_violation_max"):  # fmt: skip
        assert s[key] == 0.0, (key, s[key])


def _rising_path(tmp_path, arm, base):
    """A path from 0.2 m beside the tool that climbs out of the arm's reach: up by the arm's
    reach every 1.5 m along, for 3 m (a wheeled base moves in the plane only, so the output
    must stop where the tool can climb no higher, on the path)."""
    from pathfollow.scenarios import load_scenario

    h0, reach = robot_zoo.geometry(arm, base)
    ahead = np.array([h0[0], h0[1], 0.0]) / np.hypot(h0[0], h0[1])
    side = np.array([-ahead[1], ahead[0], 0.0])
    start = h0 + 0.2 * side
    points = [(start + s * ahead + s / 1.5 * reach * np.array([0.0, 0.0, 1.0])).tolist()
              for s in np.linspace(0.0, 3.0, 5)]  # fmt: skip
    file = tmp_path / f"{arm}-{base}-rising.toml"
    file.write_text(robot_zoo.scenario_text(arm, base, "rising", points, False))
    return load_scenario(str(file))


@pytest.mark.parametrize(("arm", "base"), [("kinova", "omni"), ("tiago_no_hand", "omni")])
def test_a_wheeled_arm_whose_path_climbs_out_of_its_reach_waits_on_it(tmp_path, arm, base):
    """The path climbs past the tool's highest reach: the output stops at the edge and waits
    there, on the path. Without damping the joints while it waits (a fixed base's rule),
    the arm, held at its barriers, swung between them under a base that went on moving, a
    joint's barrier gave way now and then (stage 4, the posture's input for that period)
    and each such period kicked the output off its path: Kinova 1.1 mm, TIAGo 15.6 mm within
    25 s. A steering base is left out (its output waits while the base turns)."""
    from pathfollow.run import run_scenario

    result = run_scenario(_rising_path(tmp_path, arm, base))
    s = result.summary()
    assert s["termination"] == "completed"
    _assert_no_limit_passed(s)
    waiting = result["t"] >= 25.0
    assert np.ptp(result["eta1"][waiting]) <= 0.05  # it has stopped at the edge
    assert result["eta1"][-1] < 0.8 * result.path.length  # (short of the path's end)
    cross = np.hypot(result["xi1_1"][waiting], result["xi1_2"][waiting])
    assert cross.max() <= 1e-3, cross.max()  # on its path


@pytest.mark.parametrize("arm", ["tiago_no_hand", "tiago_pro", "pr2"])
def test_an_arm_with_light_wrists_rests_where_it_waits_at_the_edge_of_its_reach(tmp_path, arm):
    """The rising path on an omni base: where the output waits at the edge of the reach,
    the whole robot comes to rest. With a constant W = I (eq. 30) the light wrists' torque
    was the cheapest input, and the null space it moved in was not one the posture's damping
    brings to rest: over the last 10 s TIAGo's joints moved at up to 1.76 rad/s and its base
    at 0.128 m/s, TIAGo Pro's joints at 2.25 rad/s, PR2's at 1.66 rad/s, their tools within
    0.02-0.13 mm of the path. W's arm block follows M(q)⁻¹ now (``controller.W =
    "inertia"``, the default for a torque-driven arm: docs/controller.md)."""
    from pathfollow.run import run_scenario

    result = run_scenario(_rising_path(tmp_path, arm, "omni"))
    s = result.summary()
    assert s["termination"] == "completed"
    _assert_no_limit_passed(s)
    waiting = result["t"] >= 30.0
    assert np.abs(result.block("dq")[waiting]).max() <= 1e-2
    assert np.abs(result.block("gamma")[waiting]).max() <= 1e-2
    cross = np.hypot(result["xi1_1"][waiting], result["xi1_2"][waiting])
    assert cross.max() <= 1e-4, cross.max()


@pytest.mark.parametrize(("arm", "base"), [("ur5", "omni"), ("ur5", "diff-drive"),
                                         ("talos_arm", "omni")])  # fmt: skip
def test_a_wheeled_arm_whose_path_climbs_past_its_highest_stops_on_it_as_it_arrives(
    tmp_path, arm, base
):
    """The same path, on arms that met the edge of their reach badly: the UR5 (limits ±2π,
    so no barrier binds first) climbed until its arm was straight and β lost rank, 9.5 mm
    (omni) and 18.9 mm (diff-drive) off as it arrived; Talos' arm, too weak to hold itself
    there, fell back along the path, 55.6 mm off. The reference now stops the output where
    the path climbs past the highest the tool reaches (less 10 mm), as at an open path's end,
    and the run says where."""
    from pathfollow.run import run_scenario

    scenario = _rising_path(tmp_path, arm, base)
    robot = scenario.build_robot()
    stops = scenario.build_controller(robot, scenario.build_path()).height_stops
    assert stops is not None and len(stops.exits) == 1 and len(stops.entries) == 0
    result = run_scenario(scenario)
    s = result.summary()
    assert s["termination"] == "completed"
    _assert_no_limit_passed(s)
    arriving = result["t"] >= 15.0  # settled onto the path; it arrives at about 20 s
    assert result["eta1"][arriving][0] < stops.exits[0] - 0.1  # (still short of it)
    cross = np.hypot(result["xi1_1"][arriving], result["xi1_2"][arriving])
    assert cross.max() <= 1e-3, cross.max()
    assert abs(result["eta1"][-1] - stops.exits[0]) <= 5e-3  # stopped there
    assert any("leaves the heights the tool reaches at η1 = " in d for d in s["diagnosis"])


def test_a_fixed_arm_that_waits_at_the_edge_of_its_reach_rests(tmp_path):
    """The UR5's ellipse leaves its reach: the output stops at the edge, on the path (stage
    2). Its tool stood still there while its joints swung between their barriers at up to
    2.88 rad/s (1.08 on average), the inputs at their bounds; stage 2 now damps the joints
    once the output waits, and the arm rests."""
    result, s = _first_seconds(tmp_path, "ur5", "fixed", "out-of-reach", 40.0)
    assert s["termination"] == "completed"
    late = result["t"] >= 30.0
    speeds = np.abs(result.block("dq")[late])
    assert speeds.max() <= 0.01, speeds.max()
    cross = np.hypot(result["xi1_1"][late], result["xi1_2"][late])
    assert cross.max() <= 1e-3  # on its path
    assert np.ptp(result["eta1"][late]) <= 1e-3  # waiting there
    assert np.all(result["limit_stage"][late] == 2)
    for key in ("joint_limit_violation_max", "joint_velocity_violation_max",
                "input_violation_max"):  # fmt: skip
        assert s[key] == 0.0, (key, s[key])
