"""Runs as ROS 2 bags, read back by a reader that shares no code with the writer (``mcap``
with ``mcap-ros2-support``): topics, types, counts, and values equal to trajectory.csv to
the last digit written; the robot's URDF moves as the model does."""

from __future__ import annotations

import csv
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from pathfollow.robot import RobotState
from pathfollow.scenarios import load_scenario

PATHFOLLOW = str(Path(sys.executable).parent / "pathfollow")
ONCE = ("/tf_static", "/robot_description", "/path", "/path_marker")


def cli(*args, cwd=None):
    return subprocess.run([PATHFOLLOW, *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)  # fmt: skip


def read_bag(folder: Path) -> tuple[dict[str, str], dict[str, list]]:
    """(topic → type, topic → [(log time [ns], decoded message)]) of the bag's MCAP file."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (file,) = folder.glob("*.mcap")
    types, messages = {}, defaultdict(list)
    with open(file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            types[channel.topic] = schema.name
            messages[channel.topic].append((message.log_time, decoded))
    return types, messages


def read_csv(file: Path) -> dict[str, list[str]]:
    with open(file, newline="") as f:
        rows = list(csv.reader(f))
    return {name: [row[i] for row in rows[1:]] for i, name in enumerate(rows[0])}


def g10(value: float) -> str:
    return f"{value:.10g}"  # how trajectory.csv writes a number


@pytest.fixture(scope="module")
def mujoco_run(tmp_path_factory):
    """The MuJoCo experiment with sensing, 2 s, written with --bag."""
    out = tmp_path_factory.mktemp("bag") / "run"
    proc = cli("simulate", "experiment-90-mujoco", "--out", str(out), "--quiet", "--bag",
               "--set", "duration=2.0")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return out


def test_the_bag_has_every_topic_with_its_standard_type_and_one_message_a_row(mujoco_run):
    types, messages = read_bag(mujoco_run / "bag")
    table = read_csv(mujoco_run / "trajectory.csv")
    rows = len(table["t"])
    expected = {
        "/tf": "tf2_msgs/msg/TFMessage", "/tf_static": "tf2_msgs/msg/TFMessage",
        "/robot_description": "std_msgs/msg/String", "/joint_states": "sensor_msgs/msg/JointState",
        "/path": "nav_msgs/msg/Path", "/path_marker": "visualization_msgs/msg/MarkerArray",
        "/end_effector": "geometry_msgs/msg/PointStamped",
        "/end_effector/measured": "geometry_msgs/msg/PointStamped",
        "/cmd_vel": "geometry_msgs/msg/Twist",
        "/arm_controller/commands": "std_msgs/msg/Float64MultiArray",
    }  # fmt: skip
    for name in ("eta1", "eta2", "xi1_1", "xi1_2", "xi2_1", "xi2_2", "v_eta", "v_xi_1", "v_xi_2",
                 "sigma_min_beta", "eta2_ref", "eta2_governed", "speed_error"):  # fmt: skip
        expected[f"/pathfollow/{name}"] = "std_msgs/msg/Float64"
    assert types == expected
    for topic in types:
        assert len(messages[topic]) == (1 if topic in ONCE else rows), topic
    stamps = [stamp for stamp, _ in messages["/joint_states"]]
    assert [g10(s * 1e-9) for s in stamps] == table["t"]  # the simulation clock
    metadata = (mujoco_run / "bag" / "metadata.yaml").read_text()
    assert "storage_identifier: mcap" in metadata
    for topic in ONCE:  # latched: offered transient-local
        block = metadata.split(f"name: {topic}\n", 1)[1].split("topic_metadata", 1)[0]
        assert "durability: transient_local" in block, topic


def test_the_bag_s_values_are_trajectory_csv_s_to_the_last_digit(mujoco_run):
    _, messages = read_bag(mujoco_run / "bag")
    table = read_csv(mujoco_run / "trajectory.csv")
    n = 4
    for k, (_, js) in enumerate(messages["/joint_states"]):
        assert js.name == ["waist", "shoulder", "elbow", "wrist"]
        for i in range(n):
            assert g10(js.position[i]) == table[f"q_{i + 1}"][k]
            assert g10(js.velocity[i]) == table[f"dq_{i + 1}"][k]
            assert g10(js.effort[i]) == table[f"u_{i + 1}"][k]
    for k, (_, cmd) in enumerate(messages["/arm_controller/commands"]):
        assert [g10(v) for v in cmd.data] == [table[f"u_{i + 1}"][k] for i in range(n)]
    for k, (_, twist) in enumerate(messages["/cmd_vel"]):
        assert g10(twist.linear.x) == table["gamma_1"][k]
        assert g10(twist.angular.z) == table["gamma_2"][k]
    for k, (_, point) in enumerate(messages["/end_effector/measured"]):
        p = point.point
        assert [g10(p.x), g10(p.y), g10(p.z)] == [table[f"y_{i}"][k] for i in (1, 2, 3)]
    for topic, msgs in messages.items():
        if topic.startswith("/pathfollow/"):
            column = table[topic.removeprefix("/pathfollow/")]
            assert [g10(m.data) for _, m in msgs] == column, topic


def _compose(transforms: dict[str, tuple[str, np.ndarray]], frame: str) -> np.ndarray:
    """The 4×4 pose of ``frame`` in the world, following /tf and /tf_static up the tree."""
    pose = np.eye(4)
    while frame != "world":
        parent, local = transforms[frame]
        pose = local @ pose
        frame = parent
    return pose


def _matrix(tf) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    r, t = tf.transform.rotation, tf.transform.translation
    out = np.eye(4)
    out[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
    out[:3, 3] = [t.x, t.y, t.z]
    return out


def test_the_tf_tree_puts_the_tool_where_the_logged_state_has_it(mujoco_run):
    """/tf draws the logged state (joints, planar base pose): its tool is the model's at that
    state exactly; /end_effector is the engine's own tool site, which differs from it by what
    the planar pose leaves out (the chassis sits and tilts on its tyres: tenths of a mm)."""
    from pathfollow.run import load_result

    _, messages = read_bag(mujoco_run / "bag")
    _, result = load_result(mujoco_run)
    robot = result.robot
    states = [RobotState(q, dq, b, np.zeros(0)) for q, dq, b in zip(
        result.block("q"), result.block("dq"),
        np.c_[result["base_x"], result["base_y"], result["base_theta"]], strict=True)]  # fmt: skip
    static = {tf.child_frame_id: (tf.header.frame_id, _matrix(tf))
              for tf in messages["/tf_static"][0][1].transforms}  # fmt: skip
    to_model, to_engine = 0.0, 0.0
    pairs = zip(messages["/tf"], messages["/end_effector"], states, strict=True)
    for (_, tfs), (_, point), state in pairs:
        frames = dict(static)
        frames.update(
            {tf.child_frame_id: (tf.header.frame_id, _matrix(tf)) for tf in tfs.transforms}
        )
        tool = _compose(frames, "tool")[:3, 3]
        to_model = max(to_model, np.abs(tool - robot.output(state)).max())
        engine = [point.point.x, point.point.y, point.point.z]
        to_engine = max(to_engine, np.abs(tool - engine).max())
    assert to_model < 1e-6  # (the CSV's 10 significant digits)
    assert to_engine < 1e-3
    urdf = messages["/robot_description"][0][1].data
    for frame in frames:  # the URDF's links are the frames of /tf, so that viewers draw it
        assert f'<link name="{frame}"' in urdf


def test_export_of_a_written_run_gives_the_same_bag(mujoco_run, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(mujoco_run, copy)
    shutil.rmtree(copy / "bag")
    proc = cli("export", str(copy), "--quiet")
    assert proc.returncode == 0, proc.stderr
    _, original = read_bag(mujoco_run / "bag")
    _, exported = read_bag(copy / "bag")
    assert original.keys() == exported.keys()
    for topic in original:
        assert [s for s, _ in original[topic]] == [s for s, _ in exported[topic]], topic
    pairs = zip(original["/joint_states"], exported["/joint_states"], strict=True)
    for (_, a), (_, b) in pairs:  # the exported run is read from 10-digit rows
        assert [g10(v) for v in a.position] == [g10(v) for v in b.position]
        assert [g10(v) for v in a.effort] == [g10(v) for v in b.effort]
    pairs = zip(original["/pathfollow/xi1_1"], exported["/pathfollow/xi1_1"], strict=True)
    assert all(g10(a.data) == g10(b.data) for (_, a), (_, b) in pairs)
    for (_, a), (_, b) in zip(original["/end_effector"], exported["/end_effector"], strict=True):
        assert abs(a.point.x - b.point.x) < 1e-8  # from 10-digit rows, the same end-effector
    proc = cli("export", str(copy), "--quiet")  # the bag exists now
    assert proc.returncode == 2 and "add --force" in proc.stderr
    assert cli("export", str(copy), "--quiet", "--force").returncode == 0


@pytest.mark.parametrize(
    "args,files,needle",
    [
        (["export", "{tmp}/none"], {}, "RUN_DIR: '"),
        (["export", "{tmp}/half"], {"half/summary.json": "{}"}, "has no scenario.json"),
        (["export", "{tmp}/bad"], {"bad/summary.json": "{", "bad/scenario.json": "{}",
                                   "bad/trajectory.csv": "t\n"}, "damaged JSON"),
    ],
)  # fmt: skip
def test_export_of_something_else_is_one_line_exit_2(tmp_path, args, files, needle):
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    proc = cli(*[a.replace("{tmp}", str(tmp_path)) for a in args])
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and needle in proc.stderr, proc.stderr


def test_bag_without_its_extra_is_one_line_exit_2_before_the_run(tmp_path):
    code = ("import sys; sys.modules['rosbags'] = None; sys.modules['rosbags.rosbag2'] = None; "
            "from pathfollow.cli import main; sys.exit(main(sys.argv[1:]))")  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", code, "simulate", "example1", "--out",
                           str(tmp_path / "run"), "--bag", "--quiet"], capture_output=True,
                          text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        "pathfollow: error: --bag: writing bags needs the optional extra: "
        "pip install 'pathfollow[bag]'"
    )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["example1", "panda-omni", "ur5-car", "tiago", "panda-fixed"])
def test_the_urdf_moves_as_the_model_does(name):
    import pinocchio as pin

    from pathfollow.robot.description import urdf

    robot = load_scenario(name).build_robot()
    model = pin.buildModelFromXML(urdf(robot))
    data = model.createData()
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(np.maximum(robot.arm.lower, -3.0), np.minimum(robot.arm.upper, 3.0))
        full = np.zeros(model.nq)
        for i, joint in enumerate(robot.arm.joint_names):
            full[model.joints[model.getJointId(joint)].idx_q] = q[i]
        pin.framesForwardKinematics(model, data, full)
        tool = data.oMf[model.getFrameId("tool")].translation
        base = np.array([0.3, -0.2, 0.7])
        c, s = np.cos(base[2]), np.sin(base[2])
        world = np.array([c * tool[0] - s * tool[1] + base[0], s * tool[0] + c * tool[1] + base[1],
                          tool[2]])  # fmt: skip
        y = robot.output(RobotState(q, np.zeros(robot.n), base, np.zeros(robot.base.delta_s)))
        np.testing.assert_allclose(world[: min(robot.p, 3)], y[: min(robot.p, 3)], atol=1e-8)


def test_the_signals_bytes_are_the_type_store_s_serialization():
    from rosbags.typesys import Stores, get_typestore

    from pathfollow.bag import ROS_DISTRIBUTION, float64_cdr

    store = get_typestore(Stores(ROS_DISTRIBUTION))
    Float64 = store.types["std_msgs/msg/Float64"]
    values = np.array([0.0, -0.0, 1.5, -2.25e-300, 1e300, np.inf, -np.inf, np.nan, 0.1])
    rows = float64_cdr(values)
    assert rows.shape == (len(values), 12)
    for value, row in zip(values, rows, strict=True):
        expected = bytes(store.serialize_cdr(Float64(data=float(value)), Float64.__msgtype__))
        assert row.tobytes() == expected, value
    # a column of the log (strided, not contiguous) gives the same
    table = np.column_stack([values, 2 * values])
    assert np.array_equal(float64_cdr(table[:, 1]), float64_cdr(2 * values))
