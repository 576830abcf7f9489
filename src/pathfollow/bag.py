"""A run as a ROS 2 bag: rosbag2 (metadata.yaml) with MCAP storage, standard messages only,
written by ``rosbags`` (pure Python, no ROS installation), stamped with the simulation clock.

``rosbags`` because it writes the whole rosbag2 folder (metadata.yaml with QoS profiles, the
MCAP file with its schemas) from the ROS 2 message definitions it ships, with zstd chunk
compression; the ``mcap`` package alone would leave the message definitions and the
metadata to us. The bag is read back in the tests by ``mcap`` with ``mcap-ros2-support``,
a reader that shares no code with the writer.

Topics (:data:`TOPICS`), one message per logged row unless said otherwise:

* ``/tf`` (tf2_msgs/TFMessage): world → base_link (the base pose), then each kept joint's
  frame from its parent's (``arm_root`` → ``<joint>_link`` → …); ``/tf_static`` once, with
  base_link → arm_root (the mount) and the last link → tool;
* ``/robot_description`` (std_msgs/String) once: the URDF of :mod:`pathfollow.robot.description`,
  whose links are those frames; ``/tf_static``, ``/robot_description``, ``/path`` and
  ``/path_marker`` are offered transient-local ("latched"), so a late subscriber gets them;
* ``/joint_states`` (sensor_msgs/JointState): q [rad or m], q̇, and as effort the arm inputs
  u_m (N·m for torque arms, volts for the paper's arm);
* ``/path`` (nav_msgs/Path) and ``/path_marker`` (visualization_msgs/MarkerArray, a line
  strip) once;
* ``/end_effector`` (geometry_msgs/PointStamped): the true end-effector; with [sensing] also
  ``/end_effector/measured``, where the controller put it;
* ``/cmd_vel`` (geometry_msgs/Twist): the base's velocity inputs γ_b (not for a fixed base);
  ``/arm_controller/commands`` (std_msgs/Float64MultiArray): u_m, as a ros2_control forward
  command controller takes it;
* ``/pathfollow/<signal>`` (std_msgs/Float64): η1, η2, ξ1, ξ2, v, σ_min(β) and the speed
  reference and error, by their trajectory.csv names (``/pathfollow/xi1_2``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path as FilePath
from typing import Any, Literal

import numpy as np

from .errors import PathfollowError
from .robot.description import ARM_ROOT, BASE_LINK, TOOL, arm_tree, tool_parent, urdf
from .sim.result import Result

WORLD = "world"
ROS_DISTRIBUTION = "ros2_jazzy"  # the message definitions written into the bag
BAG_VERSION: Literal[9] = 9  # rosbag2 metadata version (Jazzy)
#: the named signals on /pathfollow/<name>, by their column prefix in trajectory.csv
SIGNALS = ("eta1", "eta2", "xi1", "xi2", "v_eta", "v_xi", "sigma_min_beta", "eta2_ref",
           "eta2_governed", "speed_error")  # fmt: skip
PATH_SAMPLES_PER_M = 100  # poses of /path per metre of path
LATCHED = ("/tf_static", "/robot_description", "/path", "/path_marker")


class BagUnavailableError(PathfollowError):
    """``--bag`` without the optional extra that writes bags."""


def require_bag_support() -> None:
    """Raise :class:`BagUnavailableError` unless rosbags is installed (checked before a run
    starts, so that nothing is simulated in vain)."""
    try:
        import rosbags.rosbag2  # noqa: F401
    except ImportError:
        raise BagUnavailableError(
            "--bag: writing bags needs the optional extra: pip install 'pathfollow[bag]'"
        ) from None


def topics(result: Result) -> dict[str, str]:
    """Topic name → message type of the bag of ``result``."""
    out = {
        "/tf": "tf2_msgs/msg/TFMessage",
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/robot_description": "std_msgs/msg/String",
        "/joint_states": "sensor_msgs/msg/JointState",
        "/path": "nav_msgs/msg/Path",
        "/path_marker": "visualization_msgs/msg/MarkerArray",
        "/end_effector": "geometry_msgs/msg/PointStamped",
    }
    if not result.truth_is_logged:
        out["/end_effector/measured"] = "geometry_msgs/msg/PointStamped"
    if result.robot.base.delta_b:
        out["/cmd_vel"] = "geometry_msgs/msg/Twist"
    out["/arm_controller/commands"] = "std_msgs/msg/Float64MultiArray"
    for column in signal_columns(result):
        out[f"/pathfollow/{column}"] = "std_msgs/msg/Float64"
    return out


def signal_columns(result: Result) -> list[str]:
    """The trajectory.csv columns published on /pathfollow/<column>."""

    def numbered(column: str) -> bool:  # xi1_1, v_xi_2: an entry of a vector signal
        stem, _, index = column.rpartition("_")
        return stem in SIGNALS and index.isdigit()

    return [c for c in result.columns if c in SIGNALS or numbered(c)]


def write_bag(
    result: Result, folder: str | FilePath, progress: Callable[[float], None] | None = None
) -> FilePath:
    """Write the bag of ``result`` into ``folder`` (created; it must not exist); returns it."""
    require_bag_support()
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores(ROS_DISTRIBUTION))
    never = QosTime(sec=0, nsec=0)
    latched = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
                  never, never, QosLiveliness.AUTOMATIC, never, False)  # fmt: skip
    folder = FilePath(folder)
    msgs = _Messages(store)
    writer = Writer(folder, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        conn = {
            topic: writer.add_connection(topic, kind, typestore=store,
                                         offered_qos_profiles=[latched] if topic in LATCHED else [])
            for topic, kind in topics(result).items()
        }  # fmt: skip

        def put(topic: str, stamp: int, message: Any) -> None:
            writer.write(conn[topic], stamp, store.serialize_cdr(message, message.__msgtype__))

        def put_raw(topic: str, stamp: int, data: bytes) -> None:
            writer.write(conn[topic], stamp, data)

        _write_once(result, msgs, put)
        _write_rows(result, msgs, put, put_raw, progress)
    return folder


#: the CDR encapsulation header of a little-endian message (ROS 2's default)
CDR_LE = b"\x00\x01\x00\x00"


def float64_cdr(values: np.ndarray) -> np.ndarray:
    """The serialized std_msgs/Float64 message of each value, one row of 12 bytes each: the
    CDR header and the float64, little-endian (what the type store's ``serialize_cdr`` makes
    of ``Float64(data=v)``, byte for byte: tests/test_bag.py). Two thirds of a bag's messages
    are these signals; made here at once, the export of experiment-90 (17,001 rows) takes
    about a third less time."""
    rows = np.empty((len(values), 12), np.uint8)
    rows[:, :4] = np.frombuffer(CDR_LE, np.uint8)
    rows[:, 4:] = np.ascontiguousarray(values, "<f8").reshape(-1, 1).view(np.uint8)
    return rows


def _write_once(result: Result, msgs: _Messages, put: Callable[[str, int, Any], None]) -> None:
    """What a late subscriber needs: the robot, the fixed frames, the path."""
    import pinocchio as pin

    robot = result.robot
    stamp = _ns(result.t[0]) if len(result.t) else 0
    put("/robot_description", stamp, msgs.t["std_msgs/msg/String"](data=urdf(robot, result.name)))
    mount = robot.mount
    fixed = [msgs.transform(stamp, BASE_LINK, ARM_ROOT, (mount.x, mount.y, mount.z),
                            _yaw_quaternion(mount.yaw))]  # fmt: skip
    placement = robot.arm.model.frames[robot.arm.frame_id].placement
    quat = pin.Quaternion(placement.rotation)
    fixed.append(msgs.transform(stamp, tool_parent(robot), TOOL, placement.translation,
                                (quat.x, quat.y, quat.z, quat.w)))  # fmt: skip
    put("/tf_static", stamp, msgs.t["tf2_msgs/msg/TFMessage"](transforms=fixed))
    path = result.path
    lo, hi = path.lam_range
    lam = np.linspace(lo, hi, max(2, int(PATH_SAMPLES_PER_M * path.length) + 1))
    points = _xyz(path.point(lam))
    tangents = _xyz(path.point(lam, 1))
    T = msgs.t
    header = msgs.header(stamp, WORLD)
    poses = []
    for p, d in zip(points, tangents, strict=True):
        turn = pin.Quaternion.FromTwoVectors(np.array([1.0, 0.0, 0.0]), d / np.linalg.norm(d))
        poses.append(T["geometry_msgs/msg/PoseStamped"](header=header, pose=msgs.pose(
            p, (turn.x, turn.y, turn.z, turn.w))))  # fmt: skip
    put("/path", stamp, T["nav_msgs/msg/Path"](header=header, poses=poses))
    line = msgs.line_strip(header, points)
    put("/path_marker", stamp, T["visualization_msgs/msg/MarkerArray"](markers=[line]))


def _write_rows(result: Result, msgs: _Messages, put, put_raw, progress) -> None:
    """Every logged row: /tf, /joint_states, the end-effector, the commands, the signals."""
    import pinocchio as pin

    robot, T = result.robot, msgs.t
    model = robot.arm.model
    data = model.createData()
    n, db = robot.n, robot.base.delta_b
    t = result.t
    q, dq, u = (np.ascontiguousarray(result.block(b)) for b in ("q", "dq", "u"))
    u = np.ascontiguousarray(u[:, :n])  # the arm's inputs
    base = np.c_[result["base_x"], result["base_y"], result["base_theta"]]
    gamma = result.block("gamma") if db else np.zeros((len(t), 0))
    true_y = result.true_output()
    seen_y = None if result.truth_is_logged else result.block("y")
    signals = [(f"/pathfollow/{c}", float64_cdr(result[c])) for c in signal_columns(result)]
    tree = arm_tree(robot)
    names = list(robot.arm.joint_names)
    tool_z = _tool_heights(result) if robot.p < 3 else None
    Point = T["geometry_msgs/msg/PointStamped"]
    every = max(1, len(t) // 100)
    for k in range(len(t)):
        stamp = _ns(t[k])
        header = msgs.header(stamp, WORLD)
        pin.forwardKinematics(model, data, q[k])
        frames = [msgs.transform(stamp, WORLD, BASE_LINK, (base[k, 0], base[k, 1], 0.0),
                                 _yaw_quaternion(base[k, 2]))]  # fmt: skip
        for i, (parent, child) in enumerate(tree, start=1):
            placement = data.liMi[i]
            quat = pin.Quaternion(placement.rotation)
            frames.append(msgs.transform(stamp, parent, child, placement.translation,
                                         (quat.x, quat.y, quat.z, quat.w)))  # fmt: skip
        put("/tf", stamp, T["tf2_msgs/msg/TFMessage"](transforms=frames))
        put("/joint_states", stamp, T["sensor_msgs/msg/JointState"](
            header=msgs.header(stamp, ""), name=names, position=q[k], velocity=dq[k],
            effort=u[k]))  # fmt: skip
        point = _point3(true_y[k], None if tool_z is None else tool_z[k])
        put("/end_effector", stamp, Point(header=header, point=msgs.point(point)))
        if seen_y is not None:
            seen = _point3(seen_y[k], None if tool_z is None else tool_z[k])
            put("/end_effector/measured", stamp, Point(header=header, point=msgs.point(seen)))
        if db:
            put("/cmd_vel", stamp, msgs.twist(robot.base.kind, gamma[k]))
        put("/arm_controller/commands", stamp, T["std_msgs/msg/Float64MultiArray"](
            layout=msgs.no_layout, data=u[k]))  # fmt: skip
        for topic, cdr in signals:
            put_raw(topic, stamp, cdr[k].tobytes())
        if progress is not None and k % every == 0:
            progress(k / len(t))


def _tool_heights(result: Result) -> np.ndarray:
    """z of the tool [m] at every row, for p = 2 (whose output is planar)."""
    robot = result.robot
    return np.array([robot.ee_in_base(q)[2] for q in result.block("q")])


def _point3(y: np.ndarray, z: float | None) -> tuple[float, float, float]:
    return float(y[0]), float(y[1]), float(y[2] if z is None else z)


def _xyz(points: np.ndarray) -> np.ndarray:
    """The first three coordinates of path points (z = 0 for a planar path)."""
    if points.shape[1] >= 3:
        return points[:, :3]
    return np.c_[points, np.zeros(len(points))]


def _ns(t: float) -> int:
    return round(float(t) * 1e9)


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


class _Messages:
    """Builders of the few message shapes the bag uses, from one type store."""

    def __init__(self, store: Any):
        self.t = store.types
        T = self.t
        self._time = T["builtin_interfaces/msg/Time"]
        self._header = T["std_msgs/msg/Header"]
        self._stamped = T["geometry_msgs/msg/TransformStamped"]
        self._transform = T["geometry_msgs/msg/Transform"]
        self._vector = T["geometry_msgs/msg/Vector3"]
        self._quaternion = T["geometry_msgs/msg/Quaternion"]
        self._point = T["geometry_msgs/msg/Point"]
        self._pose = T["geometry_msgs/msg/Pose"]
        self.no_layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)

    def header(self, stamp: int, frame: str) -> Any:
        sec, nsec = divmod(stamp, 1_000_000_000)
        return self._header(stamp=self._time(sec=sec, nanosec=nsec), frame_id=frame)

    def transform(self, stamp: int, parent: str, child: str, xyz, quat) -> Any:
        return self._stamped(
            header=self.header(stamp, parent), child_frame_id=child,
            transform=self._transform(translation=self._vector(
                x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2])),
                rotation=self._quaternion(x=float(quat[0]), y=float(quat[1]), z=float(quat[2]),
                                          w=float(quat[3]))),
        )  # fmt: skip

    def point(self, xyz) -> Any:
        return self._point(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))

    def pose(self, xyz, quat) -> Any:
        return self._pose(position=self.point(xyz), orientation=self._quaternion(
            x=float(quat[0]), y=float(quat[1]), z=float(quat[2]), w=float(quat[3])))  # fmt: skip

    def twist(self, kind: str, gamma: np.ndarray) -> Any:
        """γ_b as a body-frame twist: (v, ω) for diff-drive, (v_x, v_y, ω) for omni, v for
        car-like (its yaw rate follows from the steering angle)."""
        lin = [float(gamma[0]), float(gamma[1]) if kind == "omni" else 0.0, 0.0]
        yaw_rate = float(gamma[-1]) if kind in ("diff-drive", "omni") else 0.0
        V = self._vector
        return self.t["geometry_msgs/msg/Twist"](linear=V(x=lin[0], y=lin[1], z=0.0),
                                                 angular=V(x=0.0, y=0.0, z=yaw_rate))  # fmt: skip

    def line_strip(self, header: Any, points: np.ndarray) -> Any:
        T = self.t
        Marker = T["visualization_msgs/msg/Marker"]
        return Marker(
            header=header, ns="path", id=0, type=Marker.LINE_STRIP, action=Marker.ADD,
            pose=self.pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)),
            scale=self._vector(x=0.01, y=0.0, z=0.0),
            color=T["std_msgs/msg/ColorRGBA"](r=0.1, g=0.1, b=0.1, a=1.0),
            lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False,
            points=[self.point(p) for p in points], colors=[], texture_resource="",
            texture=T["sensor_msgs/msg/CompressedImage"](header=header, format="",
                                                         data=np.zeros(0, dtype=np.uint8)),
            uv_coordinates=[], text="", mesh_resource="",
            mesh_file=T["visualization_msgs/msg/MeshFile"](filename="",
                                                           data=np.zeros(0, dtype=np.uint8)),
            mesh_use_embedded_materials=False,
        )  # fmt: skip
