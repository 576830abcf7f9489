"""Any arm on any base (eq. 3): real arms from example-robot-data, every base type."""

import json

import numpy as np
import pytest

from pathfollow.errors import RobotError
from pathfollow.robot.arm import assumed_limits
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario
from test_cli import cli

UR5_FIXED = """
extends = "ur5-car"
name = "ur5-fixed"
duration = 30.0
[robot]
base = "fixed"
[path]
waypoints = [[0.95, 0.21, 0.5], [0.95, 0.11, 0.6], [0.95, 0.01, 0.5], [0.95, 0.11, 0.4],
             [0.95, 0.21, 0.5]]
[controller]
speed = 0.05
[initial]
base = [0.0, 0.0, 0.0]
"""

PANDA_CAR = """
extends = "panda-omni"
name = "panda-car"
[robot]
base = "car-like"
wheelbase = 0.5
mount = [0.3, 0.0, 0.35, 0.0]
# a car that can make this tight loop: with a 0.8 m wheelbase and the default 1 rad/s steering
# rate (hard limits now) the steering holds the output back along the path 99 % of the time
steering_rate_limit = 2.0
[path]
waypoints = [
  [1.500, 0.000, 0.850], [1.299, 0.600, 0.893], [0.750, 1.039, 0.893], [0.000, 1.200, 0.850],
  [-0.750, 1.039, 0.807], [-1.299, 0.600, 0.807], [-1.500, 0.000, 0.850], [-1.299, -0.600, 0.893],
  [-0.750, -1.039, 0.893], [-0.000, -1.200, 0.850], [0.750, -1.039, 0.807], [1.299, -0.600, 0.807],
  [1.500, 0.000, 0.850],
]
[initial]
ee_xy = [1.75, 0.0]
"""

CASES = {
    "diff-drive/paper": ("example1", []),
    "diff-drive/tiago": ("tiago", []),
    "omni/panda": ("panda-omni", []),
    "omni/ur5": ("ur5-car", ["robot.base='omni'", "controller.W.base=0.1"]),
    "car-like/ur5": ("ur5-car", []),
    "car-like/panda": (PANDA_CAR, []),
    "fixed/panda": ("panda-fixed", []),
    "fixed/ur5": (UR5_FIXED, []),
}


def run_case(name, tmp_path):
    source, overrides = CASES[name]
    if "\n" in source:
        file = tmp_path / "case.toml"
        file.write_text(source)
        source = str(file)
    return run_scenario(load_scenario(source, [*overrides, "duration=30.0"]))


@pytest.mark.parametrize("name", list(CASES))
def test_pf1_pf2_from_an_offset_on_every_base(name, tmp_path):
    result = run_case(name, tmp_path)
    s = result.summary()
    assert s["termination"] == "completed"
    assert np.linalg.norm(result.block("xi1")[0]) >= 0.2  # starts at least 0.2 m off the path
    assert s["cross_track_max_ss"] <= 1e-3
    assert s["speed_error_rms_ss"] <= 1e-3
    assert s["joint_limit_violation_max"] == 0.0


def test_car_like_base_starts_at_rest_and_the_rank_monitor_says_so():
    result = run_scenario(load_scenario("ur5-car", ["duration=20.0"]))
    assert np.all(result.block("gamma")[0] == 0.0)
    assert result["sigma_min_base"][0] == 0.0  # steering alone cannot move the output
    assert result["sigma_min_base"][-1] > 0.01  # once rolling, it can
    assert np.all(np.isfinite(result.data))
    s = result.summary()
    assert s["termination"] == "completed" and s["cross_track_max_ss"] <= 1e-3
    steering = np.degrees(np.abs(result["psi_1"]))
    assert steering.max() < 35.0  # the steering bias keeps ψ inside its limit


def test_pitch_output_p4_closed_loop():
    """p = 4: position and the pitch of the tool's z axis over the ground, followed together."""
    t = np.linspace(0.0, 2.0 * np.pi, 13)
    pts = np.c_[1.2 * np.cos(t), 0.8 * np.sin(t), 0.85 + 0.05 * np.sin(2 * t),
                -1.2 + 0.15 * np.sin(t)]  # fmt: skip
    pts[-1] = pts[0]
    waypoints = "[" + ", ".join("[" + ", ".join(f"{v:.6f}" for v in row) + "]" for row in pts) + "]"
    result = run_scenario(load_scenario("panda-omni", [
        "robot.output_dim=4", f"path.waypoints={waypoints}", "path.frame='rotation-minimizing'",
        "duration=30.0",
    ]))  # fmt: skip
    s = result.summary()
    assert s["termination"] == "completed"
    assert s["cross_track_max_ss"] <= 1e-3 and s["speed_error_rms_ss"] <= 1e-3
    ss = result.t > s["settle_s"]
    pitch = result["y_4"][ss]
    lam = result["lam"][ss]
    np.testing.assert_allclose(pitch, result.path.point(lam)[:, 3], atol=1e-3)


def test_wrong_ee_frame_lists_the_frames(tmp_path):
    """An unknown frame: the error gives the nearest names first, then every frame."""
    code, _, err = cli("simulate", "panda-omni", "--out", str(tmp_path / "x"),
                       "--set", "robot.ee_frame='hand'")  # fmt: skip
    assert code == 2 and "Traceback" not in err
    head = "robot.ee_frame: no frame 'hand' in panda; the nearest names: "
    assert head in err
    nearest, every = err.split(head)[1].split("; frames are ")
    assert "panda_hand" in nearest.split(", ") and "panda_hand_tcp" in nearest.split(", ")
    assert "panda_link0" not in nearest and "panda_link0" in every


@pytest.mark.parametrize(
    "arm,first",
    [("panda", ["panda_hand_tcp"]), ("ur5", ["tool0", "ee_link"]),
     ("pr2", ["l_gripper_tool_frame", "r_gripper_tool_frame"]), ("xarm7", ["link_eef"])],
)  # fmt: skip
def test_a_missing_ee_frame_names_the_candidates(arm, first):
    """No ee_frame: the error names the frames that could be the tool, those named like one
    (tcp, tool, eef, ...) first, then the tips of the model's chains, the arm's before its
    head's or wheels'; none is chosen for the user."""
    from pathfollow.robot import make_robot

    with pytest.raises(RobotError) as raised:
        make_robot(arm=arm, base="omni")
    message = str(raised.value)
    assert message.startswith("ee_frame: missing; name the end-effector frame")
    named = message.split(f"candidates in {arm}: ")[1].split(" and ")[0].split(", ")
    assert named[: len(first)] == first
    assert len(named) <= 8


def test_a_missing_ee_frame_in_a_urdf_names_its_tip(tmp_path):
    """From a scenario with a URDF arm: one line, exit 2, the file's tip frame named."""
    urdf = tmp_path / "two.urdf"
    urdf.write_text(
        '<robot name="two"><link name="root"/><link name="l1"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
        '</link><link name="pen"/>'
        '<joint name="j1" type="revolute"><parent link="root"/><child link="l1"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>'
        '<joint name="fix" type="fixed"><parent link="l1"/><child link="pen"/>'
        '<origin xyz="0.3 0 0"/></joint></robot>'
    )
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'name = "s"\n[robot]\nurdf = "{urdf}"\nbase = "omni"\noutput_dim = 2\n'
                        '[path]\nwaypoints = [[0, 0], [1, 0]]\n')  # fmt: skip
    code, _, err = cli("simulate", str(scenario), "--out", str(tmp_path / "x"))
    assert code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "robot.ee_frame: missing" in err and "candidates in two.urdf: pen" in err


def test_a_misspelt_ee_frame_is_suggested():
    """Baxter has 146 frames; a name near one (a typo, a different suffix) is named first."""
    from pathfollow.robot import make_robot

    with pytest.raises(RobotError) as raised:
        make_robot(arm="baxter", ee_frame="right_grippr", base="fixed")
    nearest = str(raised.value).split("the nearest names: ")[1].split(";")[0].split(", ")
    assert nearest[0] == "right_gripper"
    assert len(nearest) <= 5
    with pytest.raises(RobotError) as raised:  # nothing near: no suggestion, the full list
        make_robot(arm="baxter", ee_frame="qqqqqqqq", base="fixed")
    assert "nearest" not in str(raised.value) and "right_gripper" in str(raised.value)
    with pytest.raises(RobotError) as raised:  # a letter is in most names: not a suggestion
        make_robot(arm="baxter", ee_frame="r", base="fixed")
    assert "nearest" not in str(raised.value)


def test_joints_the_model_gives_no_limit_are_bounded_like_their_kind(tmp_path):
    """Bravo 7's URDF gives its three rolls (continuous joints) no <limit>: no effort and no
    velocity bound. It was refused ("give input limits"); given them, its wrist roll, light
    and unbounded in speed, spun to 537 rad/s while the QP leant on it, and the state was
    not finite at 2.3 s. Each takes the largest bound the model gives a joint of its kind
    (9 N·m, 0.5 rad/s), which holds it, and the run says so."""
    # an S ahead of the tool, as the robot zoo draws it
    out, summary = _simulated(
        tmp_path,
        'duration = 3.0\nsettle_s = 1.0\nlog_rate = 1000.0\n[robot]\narm = "bravo7_no_ee"\n'
        'ee_frame = "contact_point"\nbase = "fixed"\n[path]\nwaypoints = [\n'
        "[-0.1325, 0.4117, 0.4333], [-0.1199, 0.3261, 0.4333], [-0.1364, 0.2650, 0.4333],\n"
        "[-0.1938, 0.2385, 0.4333], [-0.2803, 0.2365, 0.4333], [-0.3668, 0.2346, 0.4333],\n"
        "[-0.4242, 0.2081, 0.4333], [-0.4407, 0.1470, 0.4333], [-0.4281, 0.0614, 0.4333]]\n"
        'closed = false\nframe = "rotation-minimizing"\n',
    )
    assert summary["termination"] == "completed"
    notes = "\n".join(summary["diagnosis"])
    assert ("the model gives joint1, joint4, joint6 no effort limit; assumed: joint1 9 N·m, "
            "joint4 9 N·m, joint6 9 N·m") in notes  # fmt: skip
    assert "joint1, joint4, joint6 no velocity limit; assumed: joint1 0.5 rad/s" in notes
    rows = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    for j in (1, 4, 6):
        assert np.max(np.abs(rows[f"dq_{j}"])) <= 0.5, j


def test_assumed_limits_take_the_largest_of_the_joints_own_kind():
    """A revolute joint's torque is not taken from a prismatic joint's force: the yaw gets
    the elbow's 30 N·m, not the lift's 500 N; a kind with no figure at all is refused for
    effort and left unbounded for velocity."""
    names, prismatic = ["lift", "yaw", "elbow"], [True, False, False]
    limit, assumed = assumed_limits([500.0, 0.0, 30.0], names, prismatic, "effort")
    np.testing.assert_array_equal(limit, [500.0, 30.0, 30.0])
    assert assumed == {"yaw": 30.0}
    limit, assumed = assumed_limits([np.inf, 2.0, np.nan], names, prismatic, "velocity")
    np.testing.assert_array_equal(limit, [np.inf, 2.0, 2.0])
    assert assumed == {"elbow": 2.0}
    with pytest.raises(RobotError, match="the model gives joint 'lift' no effort limit"):
        assumed_limits([0.0, 10.0, 30.0], names, prismatic, "effort")


def _simulated(tmp_path, scenario: str) -> tuple:
    """``pathfollow simulate`` of the scenario text (its files beside it in ``tmp_path``):
    the run folder and its summary; exit 0 and no traceback asserted."""
    (tmp_path / "scenario.toml").write_text(scenario)
    out = tmp_path / "run"
    code, _, err = cli("simulate", str(tmp_path / "scenario.toml"), "--out", str(out), "--quiet")
    assert code == 0 and "Traceback" not in err, err
    return out, json.loads((out / "summary.json").read_text())


def test_unknown_arm_lists_the_robots(tmp_path):
    code, _, err = cli("simulate", "panda-omni", "--out", str(tmp_path / "x"),
                       "--set", "robot.arm='pandas'")  # fmt: skip
    assert code == 2 and "Traceback" not in err
    head = "robot.arm: no robot 'pandas' in example-robot-data; the nearest names: "
    assert head in err
    nearest, every = err.split(head)[1].split("; robots are ")
    assert nearest.split(", ")[0] == "panda" and "ur5" not in nearest
    assert "ur5" in every and "tiago" in every


def test_unknown_base_lists_the_kinds(tmp_path):
    code, _, err = cli("simulate", "panda-omni", "--out", str(tmp_path / "x"),
                       "--set", "robot.base='tank'")  # fmt: skip
    assert code == 2 and "robot.base: got 'tank'; valid bases are diff-drive, omni" in err


def test_an_arm_from_a_urdf_file_relative_to_the_scenario(tmp_path):
    """Any URDF: here the paper's arm file, torque-driven, on an omni base."""
    import shutil

    from pathfollow.robot.paper import urdf_path

    shutil.copy(urdf_path(), tmp_path / "my_arm.urdf")
    (tmp_path / "mine.toml").write_text(
        'extends = "example1"\nname = "urdf-omni"\nduration = 20.0\n'
        '[robot]\nurdf = "my_arm.urdf"\nee_frame = "tool"\nbase = "omni"\n'
        "mount = [-0.12, 0.0, 0.38, 0.0]\n"
        "[controller.W]\narm = 0.01\nbase = 0.1\n"
    )
    result = run_scenario(load_scenario(str(tmp_path / "mine.toml")))
    assert result.robot.arm.actuator.unit == "N·m"  # torque inputs by default
    np.testing.assert_allclose(result.robot.arm.actuator.limit, 180.0)  # the URDF's efforts
    s = result.summary()
    assert s["termination"] == "completed"
    assert s["cross_track_max_ss"] <= 1e-3 and s["speed_error_rms_ss"] <= 1e-3


def test_a_missing_urdf_is_one_line(tmp_path):
    code, _, err = cli("simulate", "example1", "--out", str(tmp_path / "x"), "--set",
                       "robot.urdf='nowhere.urdf'", "--set", "robot.ee_frame='tool'")  # fmt: skip
    assert code == 2 and "robot.urdf: no file 'nowhere.urdf'" in err


def test_continuous_joints_are_plain_angles_without_limits():
    """Kinova's continuous joints (a cos/sin pair each in Pinocchio) become revolute joints
    about the same axes: the same kinematics and dynamics at every angle, no position limit."""
    import example_robot_data as erd
    import pinocchio as pin

    from pathfollow.robot.arm import Arm

    arm = Arm.from_example_robot_data("kinova", "j2s6s200_end_effector")
    original = erd.load("kinova").model
    assert arm.model.nq == arm.model.nv == arm.n == 6
    continuous = [i for i in range(arm.n) if "RUB" in original.joints[i + 1].shortname()]
    assert continuous == [0, 3, 5]
    assert np.all(np.isinf(arm.lower[continuous])) and np.all(np.isinf(arm.upper[continuous]))
    data = original.createData()
    rng = np.random.default_rng(2)
    for _ in range(5):
        q = rng.uniform(-4.0, 4.0, arm.n)  # beyond ±π too
        q_pin = []
        for i in range(arm.n):
            q_pin += [np.cos(q[i]), np.sin(q[i])] if i in continuous else [q[i]]
        pin.framesForwardKinematics(original, data, np.array(q_pin))
        fid = original.getFrameId("j2s6s200_end_effector")
        position, rotation = arm.pose(q)
        np.testing.assert_allclose(position, data.oMf[fid].translation, atol=1e-12)
        np.testing.assert_allclose(rotation, data.oMf[fid].rotation, atol=1e-12)
        M = pin.crba(original, data, np.array(q_pin))
        np.testing.assert_allclose(pin.crba(arm.model, arm.data, q), M, atol=1e-12)


def test_a_floating_root_is_the_mount_and_a_continuous_arm_builds_on_mujoco():
    """SO-101's free-flyer root joint is locked (the arm's root is the mount); Kinova with its
    continuous joints builds on MuJoCo, those joints unlimited there too."""
    from pathfollow.robot import Base, MobileManipulator, Mount, RobotState
    from pathfollow.robot.arm import Arm
    from pathfollow.sim.mujoco_plant import MujocoPlant

    so101 = Arm.from_example_robot_data("so101", "gripper_frame_link")
    assert so101.n == 5 and "root_joint" not in so101.joint_names
    kinova = Arm.from_example_robot_data("kinova", "j2s6s200_end_effector")
    robot = MobileManipulator(kinova, Base("omni"), Mount(0.2, 0.0, 0.5, 0.0), 3)
    plant = MujocoPlant(robot)
    assert plant.model.jnt_limited[plant.model.joint("j2s6s200_joint_1").id] == 0
    assert plant.model.jnt_limited[plant.model.joint("j2s6s200_joint_2").id] == 1
    q = np.radians([200.0, 180.0, 90.0, -300.0, 180.0, 45.0])
    state = RobotState(q, np.zeros(6), np.zeros(3))
    back = plant.layout.unpack(plant.reset(state))
    np.testing.assert_allclose(back.q, q, atol=1e-9)
    np.testing.assert_allclose(plant.tool_position(), robot.output(back), atol=1e-6)


def test_a_spherical_joint_inside_the_chain_is_refused_by_name(tmp_path):
    urdf = tmp_path / "ball.urdf"
    urdf.write_text("""<robot name="ball">
  <link name="base"/><link name="upper"><inertial><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool"><inertial><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <joint name="wrist" type="floating"><parent link="upper"/><child link="tool"/></joint>
</robot>""")
    from pathfollow.errors import RobotError
    from pathfollow.robot.arm import Arm

    with pytest.raises(RobotError, match=r"^arm: joint 'wrist' of ball.urdf is a free-flyer "
                       r"joint \(with 6 degrees of freedom\) inside the chain"):  # fmt: skip
        Arm.from_urdf(urdf, "tool")


def _three_joint_urdf(
    limits: str = 'lower="-2.5" upper="2.5"',
    last_mass: float = 0.5,
    effort: float = 50.0,
    elbow_effort: float = 30.0,
    lift_effort: float = 500.0,
) -> str:
    """A lift, a yaw and an elbow; the elbow's limits and its link's mass as given."""
    inertia = 0.01 * last_mass
    return f"""<robot name="three">
  <link name="base_link"/>
  <link name="l1"><inertial><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.2 0 0"/><mass value="{last_mass}"/>
    <inertia ixx="{inertia}" iyy="{inertia}" izz="{inertia}" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="tool"/>
  <joint name="lift" type="prismatic"><parent link="base_link"/><child link="l1"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="0.6" effort="{lift_effort:g}" velocity="0.3"/></joint>
  <joint name="yaw" type="revolute"><parent link="l1"/><child link="l2"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="{effort}" velocity="2"/></joint>
  <joint name="elbow" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>
    <limit {limits} effort="{elbow_effort:g}" velocity="2"/></joint>
  <joint name="t" type="fixed"><parent link="l3"/><child link="tool"/>
    <origin xyz="0.35 0 0"/></joint>
</robot>"""


_ONE_JOINT_URDF = """<robot name="lift">
  <link name="base_link"/>
  <link name="l1"><inertial><origin xyz="0.15 0 0"/><mass value="2"/>
    <inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool"/>
  <joint name="lift" type="prismatic"><parent link="base_link"/><child link="l1"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="0.6" effort="500" velocity="0.3"/></joint>
  <joint name="t" type="fixed"><parent link="l1"/><child link="tool"/>
    <origin xyz="0.3 0 0"/></joint>
</robot>"""


@pytest.mark.parametrize("engine", ["model", "mujoco"])
def test_an_arm_of_one_joint_follows_on_an_omni_base(tmp_path, engine):
    """N = 1, δb = 3: Pinocchio hands a single joint's (6, 1) Jacobian over as a vector,
    which the compiled step could not index (a 90-line numba TypingError, exit 3)."""
    (tmp_path / "lift.urdf").write_text(_ONE_JOINT_URDF)
    _, summary = _simulated(
        tmp_path,
        f'duration = 12.0\n[robot]\nurdf = "lift.urdf"\nee_frame = "tool"\nbase = "omni"\n'
        f'[plant]\nengine = "{engine}"\n'
        "[path]\nwaypoints = [[1.0, 0.0, 0.7], [0.0, 1.0, 0.8], [-1.0, 0.0, 0.7], "
        "[0.0, -1.0, 0.6], [1.0, 0.0, 0.7]]\nclosed = true\n[initial]\nee_xy = [1.2, 0.0]\n",
    )
    assert summary["termination"] == "completed"
    assert summary["cross_track_max_ss"] < 5e-3, summary["cross_track_max_ss"]
    assert summary["laps"] > 0.1  # it goes round


_UPRIGHT_URDF = """<robot name="upright">
  <link name="base_link"/>
  <link name="l1"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="yaw" type="revolute"><parent link="base_link"/><child link="l1"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="50" velocity="2"/></joint>
  <joint name="shoulder" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="50" velocity="2"/></joint>
  <joint name="elbow" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="50" velocity="2"/></joint>
</robot>"""


def test_an_arm_held_straight_up_at_the_centre_of_its_loop_goes_to_it(tmp_path):
    """The default start: the middle of the limits (straight up, so that no joint moves the
    tool, the elbow's own point, vertically) with the base at the origin, the centre of a
    loop round it: its twelve waypoints given to 0.1 mm put the start just inside the chart's
    tube (1 − κξ = 3e-4, the η row scaled by ~3500; given to 1 µm it is just outside, and the
    run stops at once saying so). Eq. (33)'s damped inverse of rows 15
    decades apart was NaN (exit 3 at t = 0) before the smallest eigenvalue and the damping's
    factor were made to hold there (control/redundancy.py)."""
    (tmp_path / "upright.urdf").write_text(_UPRIGHT_URDF)
    loop = [[round(float(np.cos(a)), 4), round(float(np.sin(a)), 4), 0.7]
            for a in np.linspace(0.0, 2.0 * np.pi, 13)]  # fmt: skip
    _, summary = _simulated(
        tmp_path,
        f'duration = 12.0\n[robot]\nurdf = "upright.urdf"\nee_frame = "l3"\nbase = "omni"\n'
        f"[path]\nwaypoints = {loop}\nclosed = true\n",
    )
    assert summary["termination"] == "completed"
    assert summary["cross_track_max_ss"] < 1e-3, summary["cross_track_max_ss"]
    assert summary["speed_error_rms_ss"] < 1e-3, summary["speed_error_rms_ss"]
    for key in ("joint_limit_violation_max", "joint_velocity_violation_max",
                "input_violation_max", "base_limit_violation_max"):  # fmt: skip
        assert summary[key] == 0.0, key


def test_a_limit_passed_under_a_weight_the_input_cannot_hold_says_so(tmp_path):
    """The lift carries 2.5 kg (24.5 N) on a 20 N actuator: no input holds it, it sinks
    through its barriers, and the diagnosis names the weight, not a joint moving too fast
    to brake."""
    (tmp_path / "three.urdf").write_text(_three_joint_urdf(lift_effort=20.0))
    _, summary = _simulated(
        tmp_path,
        'duration = 2.0\nsettle_s = 1.0\n[robot]\nurdf = "three.urdf"\nee_frame = "tool"\n'
        'base = "fixed"\n[path]\nwaypoints = [[0.5, 0.3, 0.6], [0.4, 0.4, 0.6], '
        '[0.3, 0.5, 0.6]]\nframe = "rotation-minimizing"\n',
    )
    line = next(d for d in summary["diagnosis"] if d.startswith("lift passed its"))
    assert ("the barriers gave way (limit_stage 4 or 5): the arm's weight alone needs 24.5 N "
            "at lift there, more than its input's 20 N") in line, line  # fmt: skip


@pytest.mark.parametrize(
    "kind,needle",
    [
        ("no lower and upper", "robot.urdf: joint 'elbow' cannot move: its position limits are "
                               "[0, 0] (a URDF <limit> without lower and upper means 0 and 0)"),
        ("lower above upper", "robot.urdf: joint 'elbow' cannot move: its position limits "
                              "are [2.5, -2.5] (its lower limit above its upper one)"),
        ("massless", "robot.urdf: joint 'elbow' moves no inertia (M(q) is singular"),
        ("zero effort", "robot.urdf: the model gives joint 'yaw' no effort limit (0), nor any "
                        "other revolute joint one to assume from; give input limits "
                        "(controller.input_limits"),
        # it was "moves no inertia ... the links it carries have no mass or inertia"
        ("zero axis", "robot.urdf: joint 'elbow' of three.urdf has a zero axis (<axis "
                      'xyz="0 0 0">) on the chain to the end-effector: it moves nothing'),
        # the binding said only "The file ... does not contain a valid URDF model."
        ("no limit tag", "' (Joint [elbow] is of type REVOLUTE but it does not specify "
                         "limits)"),
    ],
)  # fmt: skip
def test_a_urdf_joint_that_cannot_be_driven_is_refused_by_name(tmp_path, kind, needle):
    """Each was a run that failed late or said the wrong thing: a revolute <limit> without
    lower and upper (0 and 0) was "the arm's limits are not finite"; links without inertia
    were "state not finite at t = 0.000 s" (exit 3); the effort error named robot.arm."""
    text = {
        "no lower and upper": _three_joint_urdf(limits=""),
        "lower above upper": _three_joint_urdf(limits='lower="2.5" upper="-2.5"'),
        "massless": _three_joint_urdf(last_mass=0.0),
        "zero effort": _three_joint_urdf(effort=0.0, elbow_effort=0.0),
        "zero axis": _three_joint_urdf().replace(
            '<origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>',
            '<origin xyz="0.4 0 0"/><axis xyz="0 0 0"/>',
        ),
        "no limit tag": _three_joint_urdf().replace(
            '<limit lower="-2.5" upper="2.5" effort="30" velocity="2"/>', ""
        ),
    }[kind]
    assert kind != "no limit tag" or text.count("<limit") == 2
    assert kind != "zero axis" or text.count('<axis xyz="0 0 0"/>') == 1
    (tmp_path / "three.urdf").write_text(text)
    (tmp_path / "three.toml").write_text(
        'duration = 1.0\n[robot]\nurdf = "three.urdf"\nee_frame = "tool"\nbase = "omni"\n'
        "[path]\nwaypoints = [[1.2, 0.0, 0.6], [0.0, 0.8, 0.7], [-1.2, 0.0, 0.6], "
        "[1.2, 0.0, 0.6]]\nclosed = true\n"
    )
    code, _, err = cli("simulate", str(tmp_path / "three.toml"), "--out", str(tmp_path / "x"))
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err


def test_input_limits_bound_the_joints_the_model_gives_no_effort(tmp_path):
    """A model whose revolute joints give no effort limit at all (refused, "give input
    limits") runs once the scenario gives them: each such joint takes its entry of
    controller.input_limits, a joint the model bounds keeps the model's. Before, the robot
    was refused with that same message even when the limits were given."""
    (tmp_path / "three.urdf").write_text(_three_joint_urdf(effort=0.0, elbow_effort=0.0))
    (tmp_path / "three.toml").write_text(
        'duration = 2.0\n[robot]\nurdf = "three.urdf"\nee_frame = "tool"\nbase = "omni"\n'
        "[path]\nwaypoints = [[1.2, 0.0, 0.6], [0.0, 0.8, 0.7], [-1.2, 0.0, 0.6], "
        "[1.2, 0.0, 0.6]]\nclosed = true\n"
    )
    given = "controller.input_limits=[400.0, 40.0, 20.0]"
    robot = load_scenario(str(tmp_path / "three.toml"), [given]).build_robot()
    np.testing.assert_array_equal(robot.arm.actuator.limit, [500.0, 40.0, 20.0])
    assert robot.arm.assumed_effort == {}
    code, _, err = cli("simulate", str(tmp_path / "three.toml"), "--set", given,
                       "--out", str(tmp_path / "run"), "--quiet")  # fmt: skip
    assert code == 0, err
    bad = "controller.input_limits=[40.0]"
    code, _, err = cli("simulate", str(tmp_path / "three.toml"), "--set", bad,
                       "--out", str(tmp_path / "bad"))  # fmt: skip
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert ("controller.input_limits: got [40.0]; expected 3 positive numbers [N·m or N], one "
            "per joint: lift, yaw, elbow") in err, err  # fmt: skip


def test_a_mimic_joint_on_the_chain_is_refused_unless_locked(tmp_path):
    """Pinocchio reads a <mimic> joint as a free one: the controller would have driven the
    elbow on its own, against the robot's coupling, and said nothing."""
    text = _three_joint_urdf().replace('<limit lower="-2.5" upper="2.5" effort="30"',
                                       '<mimic joint="yaw"/><limit lower="-2.5" upper="2.5" '
                                       'effort="30"')  # fmt: skip
    assert "<mimic" in text
    (tmp_path / "three.urdf").write_text(text)
    scenario = (
        'duration = 1.0\n[robot]\nurdf = "three.urdf"\nee_frame = "tool"\nbase = "omni"\n'
        "[path]\nwaypoints = [[1.2, 0.0, 0.6], [0.0, 0.8, 0.7], [-1.2, 0.0, 0.6], "
        "[1.2, 0.0, 0.6]]\nclosed = true\n"
    )
    (tmp_path / "three.toml").write_text(scenario)
    code, _, err = cli("simulate", str(tmp_path / "three.toml"), "--out", str(tmp_path / "x"))
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "robot.urdf: joint 'elbow' of three.urdf mimics 'yaw' (<mimic>)" in err
    (tmp_path / "locked.toml").write_text(
        scenario.replace('base = "omni"\n', 'base = "omni"\nlocked_joints = ["elbow"]\n')
    )
    code, _, err = cli("simulate", str(tmp_path / "locked.toml"), "--out", str(tmp_path / "y"),
                       "--quiet")  # fmt: skip
    assert code == 0, err


def test_an_armature_for_every_joint_at_once_makes_a_massless_link_drivable(tmp_path):
    from pathfollow.errors import RobotError
    from pathfollow.robot import make_robot

    (tmp_path / "three.urdf").write_text(_three_joint_urdf(last_mass=0.0))
    robot = make_robot(urdf=str(tmp_path / "three.urdf"), ee_frame="tool", base="omni",
                       armature=0.01)  # fmt: skip
    np.testing.assert_allclose(robot.arm.actuator.armature, [0.01, 0.01, 0.01])
    with pytest.raises(RobotError, match="moves no inertia"):
        make_robot(urdf=str(tmp_path / "three.urdf"), ee_frame="tool", base="omni")


@pytest.mark.parametrize(("robot", "tool_name", "shared"), [
    ("so100", "gripper", "gripper"),  # a joint and a link
    ("b1_z1", "gripperMover", "gripperStator"),  # a fixed joint and a link, the root locked
])  # fmt: skip
def test_a_name_that_two_frames_share_does_not_stop_the_reduction(robot, tool_name, shared):
    """SO-100's jaw joint and its gripper link are both "gripper"; on B1, the Z1's fixed
    joint and the link it carries are both "gripperStator": Pinocchio's reduction, which
    finds frames by name, refused either model (a traceback); the tool must load and move
    exactly as in the full model, and the frames keep their names."""
    import example_robot_data as erd
    import pinocchio as pin

    from pathfollow.robot.arm import Arm

    arm = Arm.from_example_robot_data(robot, tool_name)
    full = erd.load(robot).model
    data = full.createData()
    tool = next(i for i, f in enumerate(full.frames)
                if f.name == tool_name and f.type == pin.FrameType.BODY)  # fmt: skip
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = rng.uniform(arm.lower, arm.upper)
        qf = pin.neutral(full)
        for name, value in zip(arm.joint_names, q, strict=True):
            qf[full.joints[full.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(full, data, qf)
        np.testing.assert_allclose(arm.pose(q)[0], data.oMf[tool].translation, atol=1e-12)
    assert sum(f.name == shared for f in arm.model.frames) >= 1  # its names are back
    assert not any("\x00" in f.name for f in arm.model.frames)


def test_the_ur3_of_example_robot_data_is_a_ur3():
    """example-robot-data 5.0.0 maps "ur3" to the UR5's loader: the arm asked for by name is
    the arm built, whatever that table says."""
    import pinocchio as pin

    from pathfollow.robot.arm import Arm

    reach = {}
    for name in ("ur3", "ur5"):
        arm = Arm.from_example_robot_data(name, "tool0")
        data = arm.model.createData()
        pin.framesForwardKinematics(arm.model, data, pin.neutral(arm.model))
        reach[name] = float(np.linalg.norm(data.oMf[arm.frame_id].translation))
        assert arm.model.name == name
    # the UR3's links: 0.244 + 0.213 m along the arm at zero angles, the UR5's 0.425 + 0.392
    assert reach["ur3"] < 0.7 * reach["ur5"]


def test_an_armature_given_keeps_what_the_arm_was_given_beside_its_model():
    """An armature rebuilds the arm; Kinova's SRDF reference posture was lost with it (the
    preferred posture moved to the middle of the limits), and Bravo 7's note on the velocity
    limits it assumed went silent."""
    from pathfollow.robot import make_robot

    for arm, frame in (("kinova", "j2s6s200_end_effector"), ("bravo7_no_ee", "contact_point")):
        plain = make_robot(arm=arm, ee_frame=frame, base="fixed").arm
        given = make_robot(arm=arm, ee_frame=frame, base="fixed", armature=0.01).arm
        assert plain.reference is not None
        np.testing.assert_array_equal(given.reference, plain.reference)
        assert given.assumed_effort == plain.assumed_effort
        assert given.assumed_velocity == plain.assumed_velocity
        np.testing.assert_allclose(given.actuator.armature, 0.01)


#: the robot zoo's out-of-reach ellipse for example-robot-data's ``human`` on a fixed base
#: (scripts/robot_zoo.py): its left hand stops on it where the clavicle's range ends, its
#: shoulder's middle angle passing 90° on the way
HUMAN_SCENARIO = """
name = "human-gimbal"
duration = 8.0
settle_s = 6.0

[robot]
arm = "human"
ee_frame = "left_hand"
base = "fixed"

[path]
waypoints = [
  [0.3986, 1.4882, -0.1233], [0.3279, 1.4525, -0.1233], [0.2488, 1.3244, -0.1233],
  [0.1825, 1.1382, -0.1233], [0.1468, 0.9439, -0.1233], [0.1513, 0.7934, -0.1233],
  [0.1948, 0.7271, -0.1233], [0.2655, 0.7628, -0.1233], [0.3446, 0.8909, -0.1233],
  [0.4109, 1.0771, -0.1233], [0.4465, 1.2715, -0.1233], [0.4420, 1.4219, -0.1233],
  [0.3986, 1.4882, -0.1233],
]
closed = true
"""


def test_a_spherical_joint_split_through_massless_links_gets_an_armature(tmp_path):
    """example-robot-data's ``human`` splits its shoulder (and lumbar, thoracic) into Z-X-Y
    revolute joints through massless links: M(q) is singular where the shoulder's middle
    angle is 90°, and there the arm's state became non-finite (its shoulder's Z and Y
    joints at ±1470 rad/s within 3 ms, t = 3.98 s). Each such joint gets an armature of 1 %
    of the inertia it moves; M is regular at the lock, the run completes, passes no limit,
    stops on its path where the clavicle's range ends, and its notes name the joints."""
    import pinocchio as pin

    from pathfollow.robot import make_robot
    from pathfollow.robot.arm import Arm
    from pathfollow.robot.factory import GIMBAL_ARMATURE_SHARE

    arm = make_robot(arm="human", ee_frame="left_hand", base="fixed").arm
    bare = Arm.from_example_robot_data("human", "left_hand")
    assert {"left_shoulder_Z", "left_shoulder_X"} <= set(arm.assumed_armature)
    assert "left_shoulder_Y" not in arm.assumed_armature  # (it carries the upper arm)
    neutral = pin.crba(bare.model, bare.model.createData(), pin.neutral(bare.model))
    for name, value in arm.assumed_armature.items():
        i = arm.joint_names.index(name)
        assert value == pytest.approx(GIMBAL_ARMATURE_SHARE * neutral[i, i])
    lock = pin.neutral(bare.model)
    lock[arm.joint_names.index("left_shoulder_X")] = np.pi / 2  # Z and Y aligned

    def least(model) -> float:
        M = pin.crba(model, model.createData(), lock)
        M = np.triu(M) + np.triu(M, 1).T
        return float(np.linalg.eigvalsh(M)[0] / np.max(np.diag(M)))

    assert least(bare.model) < 1e-12  # singular there without the armature
    assert least(arm.model) > 1e-5
    (tmp_path / "human.toml").write_text(HUMAN_SCENARIO)
    s = run_scenario(load_scenario(str(tmp_path / "human.toml"))).summary()
    assert s["termination"] == "completed", s["termination"]
    for key in ("joint_limit_violation_max", "joint_velocity_violation_max",
                "input_violation_max"):  # fmt: skip
        assert s[key] == 0.0, (key, s[key])
    assert s["cross_track_max_ss"] < 1e-3
    assert any("left_shoulder_Z" in d and "armature assumed" in d for d in s["diagnosis"])


def test_a_run_on_a_raster_starts_on_its_first_pass(tmp_path):
    """The fixed Panda starts 0.2 m from a three-pass raster on its wall, 5 mm between the
    passes; its tool is nearer the last pass, where the nearest point put the start (a
    seventh of the path drawn); a run on an open path starts on its first pass."""
    ys = np.linspace(0.1, -0.1, 9)
    passes = [[[0.45, y, z] for y in (ys if k % 2 == 0 else ys[::-1])]
              for k, z in enumerate((0.300, 0.305, 0.310))]  # fmt: skip
    rows = ", ".join(f"[{x:.4f}, {y:.4f}, {z:.4f}]" for leg in passes for x, y, z in leg)
    (tmp_path / "raster.toml").write_text(
        f'extends = "panda-fixed"\nname = "raster"\nduration = 0.05\nsettle_s = 0.0\n\n'
        f"[path]\nwaypoints = [{rows}]\nclosed = false\n"
    )
    scenario = load_scenario(str(tmp_path / "raster.toml"))
    path = scenario.build_path()
    s = run_scenario(scenario).summary()
    assert s["eta1_initial"] < path.length / 3, (s["eta1_initial"], path.length)
    # the same raster through its corners alone: the spline strays (0.38 m), the run says so
    corners = [passes[k][j] for k in range(3) for j in (0, -1)]
    rows = ", ".join(f"[{x:.4f}, {y:.4f}, {z:.4f}]" for x, y, z in corners)
    (tmp_path / "sparse.toml").write_text(
        f'extends = "panda-fixed"\nname = "sparse"\nduration = 0.05\nsettle_s = 0.0\n\n'
        f"[path]\nwaypoints = [{rows}]\nclosed = false\n"
    )
    s = run_scenario(load_scenario(str(tmp_path / "sparse.toml"))).summary()
    assert any("strays" in d and "add waypoints" in d for d in s["diagnosis"]), s["diagnosis"]
