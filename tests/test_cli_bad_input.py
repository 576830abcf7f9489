"""Bad input through the real ``pathfollow`` command: one line naming the key, the value and
what is valid; exit code 2; no traceback; nothing written, nothing replaced.

Each case is (the id of its class, arguments after ``simulate``, files to lay down first,
text the one line must hold). ``{tmp}`` in an argument is the folder the files are in.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

PATHFOLLOW = shutil.which("pathfollow", path=str(Path(sys.executable).parent)) or "pathfollow"

_E1 = 'extends = "example1"\n'
CASES: list[tuple[str, list[str], dict[str, bytes | str], str]] = [
    # obstacles
    (
        "refused",
        ["experiment-90", "--set", 'obstacles=[{shape = "cone", center = [0, 0, 0]}]'],
        {},
        "obstacles[1].shape: got 'cone'; valid shapes are cylinder, box, sphere",
    ),
    (
        "refused",
        [
            "experiment-90",
            "--set",
            'obstacles=[{shape = "cylinder", center = [0, 0, 0.5], radius = 0, height = 1}]',
        ],
        {},
        "obstacles[1].radius: got 0; expected a positive size [m]",
    ),
    (
        "refused",
        [
            "experiment-90",
            "--set",
            'obstacles=[{shape = "box", center = [0, 0, 1], size = [1, -1, 1]}]',
        ],
        {},
        "obstacles[1].size: got [1, -1, 1]; expected three positive sizes [m]",
    ),
    (
        "refused",
        [
            "experiment-90",
            "--set",
            'obstacles=[{shape = "cylinder", center = [0, 0, 0], radius = 0.1}]',
        ],
        {},
        "obstacles[1].height: missing; a cylinder needs radius and height [m]",
    ),
    (
        "refused",
        ["experiment-90", "--set", 'obstacles=[{shape = "sphere", center = [0, 0], radius = 0.1}]'],
        {},
        "obstacles[1].center: got [0, 0]; expected 3 finite numbers",
    ),
    (  # a bool is not a size
        "refused",
        [
            "experiment-90",
            "--set",
            'obstacles=[{shape = "sphere", center = [5, 5, 0.5], radius = true}]',
        ],
        {},
        "obstacles[1].radius: got True; expected a positive size [m]",
    ),
    (  # overlapping the robot's start
        "refused",
        [
            "experiment-90",
            "--set",
            'obstacles=[{shape = "box", center = [1.9, -0.3, 0.2], size = [0.3, 0.3, 0.4]}]',
        ],
        {},
        "obstacles[1]: got a box at [1.9, -0.3, 0.2]; it overlaps the robot at the start by",
    ),
    (  # the path itself through its keep-out
        "refused",
        [
            "experiment-90",
            "--set",
            'obstacles=[{shape = "sphere", center = [1.5, 0.0, 0.65], radius = 0.05}]',
        ],
        {},
        "obstacles[1]: got a sphere at [1.5, 0.0, 0.65]; the path itself runs through its keep-out",
    ),
    (
        "refused",
        ["experiment-90-pillar", "--set", "limits.enabled=false"],
        {},
        "limits.enabled: got false; obstacles are rows of the limits' QP",
    ),
    # path following against trajectory tracking, and the disturbances
    (
        "refused",
        ["--set", 'controller.reference="trajectroy"'],
        {},
        "controller.reference: got 'trajectroy'; valid references are 'path', 'trajectory'",
    ),
    (
        "refused",
        ["--set", 'controller.reference="trajectory"', "--set", "continuous_control=true"],
        {},
        "continuous_control: got true; continuous control integrates the path follower's",
    ),
    (
        "refused",
        ["--set", "disturbance.hold_base=[3, 1]"],
        {},
        "disturbance.hold_base: got [3, 1]; expected an interval [t0, t1] [s] with 0 <= t0 < t1",
    ),
    (
        "refused",
        ["--set", "disturbance.hold_base=[-1, 1]"],
        {},
        "disturbance.hold_base: got [-1, 1]; expected an interval [t0, t1] [s] with 0 <= t0",
    ),
    (
        "refused",
        ["--set", "disturbance.hold_base=[70, 71]"],
        {},
        "disturbance.hold_base: got [70.0, 71.0]; it starts after the run ends (duration = 60",
    ),
    (
        "refused",
        ["panda-fixed", "--set", "disturbance.hold_base=[1, 2]"],
        {},
        "disturbance.hold_base: got [1.0, 2.0]; a fixed base cannot move anyway",
    ),
    (
        "refused",
        ["--set", "disturbance.hold_base=[1, 2]", "--set", "continuous_control=true"],
        {},
        "continuous_control: got true; a disturbance acts on the plant between control periods",
    ),
    (
        "refused",
        ["--set", "disturbance.push=[1, 0, 0]"],
        {},
        "disturbance.push: got [1.0, 0.0, 0.0]; a push needs both push [N] and push_interval",
    ),
    (
        "refused",
        ["--set", "disturbance.push=[1, 0]", "--set", "disturbance.push_interval=[1, 2]"],
        {},
        "disturbance.push: got [1, 0]; expected a force [fx, fy, fz] [N]",
    ),
    (
        "refused",
        ["--set", "disturbance.hold_reported=1"],
        {},
        "disturbance.hold_reported: got 1; expected true or false",
    ),
    # hard limits that can never be met
    (
        "refused",
        ["--set", "limits.joint_position_deg.elbow=[20, -20]"],
        {},
        "limits.joint_position_deg.elbow: got [20, -20]; expected [lower, upper] with lower <",
    ),
    (
        "refused",
        ["--set", "limits.wait_out_of_reach=1"],
        {},
        "limits.wait_out_of_reach: got 1; expected true or false",
    ),
    (
        "refused",
        ["--set", "limits.joint_velocity.wrist=0"],
        {},
        "limits.joint_velocity.wrist: got 0; expected a positive number",
    ),
    (
        "refused",
        ["--set", "limits.base_speed=[0.5, -1]"],
        {},
        "limits.base_speed[1]: got -1; expected a positive number",
    ),
    (
        "refused",
        ["--set", "controller.carry_rate=-0.5"],
        {},
        "controller.carry_rate: got -0.5; expected a number >= 0",
    ),
    (
        "refused",
        ["--set", "limits.steering_speed_share=1.5"],
        {},
        "limits.steering_speed_share: got 1.5; expected a share in (0, 1] of the base's speed",
    ),
    (
        "refused",
        ["--set", "limits.steering_speed_share=0"],
        {},
        "limits.steering_speed_share: got 0; expected a positive number",
    ),
    (
        "refused",
        ["--set", "limits.base_acceleration=[0.5]"],
        {},
        "limits.base_acceleration: got [0.5]; expected 2 bounds, one per base velocity input",
    ),
    (
        "refused",
        ["--set", "limits.joint_position_deg.elbow=[-80.2, -80]"],
        {},
        "limits.joint_position_deg.elbow: got [-80.2, -80.0]; expected a range wider than twice",
    ),
    (  # the model's ranges: the margin is what was set too wide
        "refused",
        ["--set", "limits.position_margin_deg=100"],
        {},
        "limits.position_margin_deg: got 100.0; expected less than half of each joint's range",
    ),
    (  # an empty list is not "the default"
        "refused",
        ["--set", "limits.base_acceleration=[]"],
        {},
        "limits.base_acceleration: got []; expected 2 bounds, one per base velocity input",
    ),
    (  # a joint can never enter an interval outside its range: the start cannot recover
        "refused",
        ["--set", "limits.joint_position_deg.elbow=[400, 410]"],
        {},
        "limits.joint_position_deg.elbow: got [400.0, 410.0]; expected an interval that "
        "overlaps the joint's range [-160, 0] [°]",
    ),
    (
        "refused",
        ["--set", "limits.joint_velocity.elbo=1"],
        {},
        "limits.joint_velocity.elbo: no such joint; joints are waist, shoulder, elbow, wrist",
    ),
    # a path no point of which the arm can reach: it drove its barriers for the whole run, 1.1
    # to 1.3 m off the path and moving along it at 0.2-0.4 m/s, saying a limit "slowed" it
    (
        "refused",
        [
            "panda-omni",
            "--set",
            "path.waypoints=[[1, 0, 2.8], [0, 1, 2.8], [-1, 0, 2.8], [0, -1, 2.8], [1, 0, 2.8]]",
        ],
        {},
        "path.waypoints: no point of the path is in the arm's reach: the nearest, at λ = ",
    ),
    (
        "refused",
        [
            "panda-fixed",
            "--set",
            "path.waypoints=[[2.5, 0.1, 0.3], [2.5, 0, 0.4], "
            "[2.5, -0.1, 0.3], [2.5, 0, 0.2], [2.5, 0.1, 0.3]]",
        ],
        {},
        "m from the arm's first joint, and the tool is never more than 1.09 m from that joint",
    ),
    (  # the point as a list (numpy's repr was "[ 1.e+02 -2.e-15  8.e-01]")
        "refused",
        [
            "panda-fixed",
            "--set",
            "path.waypoints=[[100, 0, 0.8], [101, 0, 0.8], [102, 1, 0.8]]",
            "--set",
            "path.closed=false",
        ],
        {},
        "the nearest, at λ = 0 m ([100, 0, 0.8]), is 100 m from the arm's first joint",
    ),
    # within the chain's length but not the joint limits' (control/reach.py): TIAGo's loop
    # 0.3 m under the floor, its tool no lower than 0.044 m (the output wandered 0.34-0.96 m
    # off it), and a circle 0.5 m under the fixed Panda's base
    (
        "refused",
        [
            "tiago",
            "--set",
            "path.waypoints=[[1.5, 0, -0.3], [0, 1, -0.3], [-1.5, 0, -0.3], [0, -1, -0.3], "
            "[1.5, 0, -0.3]]",
        ],
        {},
        "path.waypoints: no point of the path is in the arm's reach: the path runs everywhere "
        "below the heights the tool takes inside the joint limits (less their margins): its "
        "highest point, at λ = ",
    ),
    (
        "refused",
        [
            "panda-fixed",
            "--set",
            "path.waypoints=[[0.05, 0, -0.5], [0, 0.05, -0.5], [-0.05, 0, -0.5], "
            "[0, -0.05, -0.5], [0.05, 0, -0.5]]",
        ],
        {},
        "path.waypoints: no point of the path is in the arm's reach: no posture inside the joint "
        "limits (less their margins) found brings the tool closer than 0.1",
    ),
    # values that were accepted and led to nonsense
    (
        "refused",
        ["--set", "controller.input_limits=[-1.0, 1, 1, 1]"],
        {},
        "controller.input_limits[0]: got -1.0; expected a positive number",
    ),
    (
        "refused",
        ["--set", "controller.posture_damping=[0, -1, 0, 0]"],
        {},
        "controller.posture_damping[1]: got -1; expected a number >= 0",
    ),
    (
        "refused",
        ["--set", "duration=1", "--set", "sensing.latency_s=5"],
        {},
        "sensing.latency_s: got 5; expected less than duration = 1",
    ),
    (
        "refused",
        ["--set", "sensing.latency_s=0.0015"],
        {},
        "sensing.latency_s: got 0.0015; expected a whole number of control periods",
    ),
    ("refused", ["--set", "sensing.latency_s=-0.01"], {}, "sensing.latency_s: got -0.01"),
    ("refused", ["--set", "sensing.seed=1.5"], {}, "sensing.seed: got 1.5; expected a whole"),
    (
        "refused",
        ["--set", "sensing.encoder_counts_per_rev=1000.5"],
        {},
        "sensing.encoder_counts_per_rev: got 1000.5; expected a whole number >= 0",
    ),
    ("refused", ["--set", "sensing.odometry_noise=-0.1"], {}, "sensing.odometry_noise: got -0.1"),
    ("refused", ["--set", "sensing.gyro_noise=nan"], {}, "sensing.gyro_noise: got nan; expected"),
    (
        "refused",
        ["--set", "estimation.joints=median"],
        {},
        "estimation.joints: got 'median'; expected one of kalman, difference",
    ),
    (
        "refused",
        [
            "--set",
            "sensing.encoder_counts_per_rev=1024",
            "--set",
            "estimation.joint_accel_noise=1e-300",
            "--set",
            "estimation.joint_disturbance_drift=1e-300",
        ],
        {},
        "estimation.joint_accel_noise: got 1e-300; the joint filter would be unstable",
    ),
    (
        "refused",
        ["--set", "sensing.localization_noise=0.005", "--set", "sensing.localization_rate_hz=3"],
        {},
        "sensing.localization_rate_hz: got 3; expected control_rate",
    ),
    ("refused", ["--set", "settle_s=-1"], {}, "settle_s: got -1; expected a number >= 0"),
    ("refused", ["--set", "settle_s=100"], {}, "settle_s: got 100; expected a time in [0, "),
    ("refused", ["--set", "log_rate=2000"], {}, "log_rate: got 2000; expected at most control"),
    ("refused", ["--set", "log_rate=300"], {}, "log_rate: got 300; expected control_rate"),
    (
        "refused",
        ["--set", "control_rate=0.5", "--set", "log_rate=0.5"],
        {},
        "control_rate: got 0.5; expected more than 1 Hz (a period under a second)",
    ),
    (
        "refused",
        ["--set", "initial.ee_xy=[1e9, 0.0]"],
        {},
        "initial.ee_xy: got [1000000000.0, 0.0]; expected a position within ±1e+06 m",
    ),
    (
        "refused",
        ["--set", "initial.base=[0.0, -2e6, 0.0]"],
        {},
        "initial.base: got [0.0, -2000000.0]; expected a position within ±1e+06 m",
    ),
    (
        "refused",
        ["--set", "duration=1e9"],
        {},
        "duration, control_rate: got 1e+09 s at 1000 Hz = 1e+12 control steps; expected at "
        "most 1e+08",
    ),
    (
        "refused",
        ["--set", "duration=1e300"],
        {},
        "duration: got 1e+300; expected a positive number (of magnitude at most 1e+12)",
    ),
    (
        "refused",
        ["--set", "control_rate=1e9"],
        {},
        "duration, control_rate: got 60 s at 1e+09 Hz = 6e+10 control steps; expected at most",
    ),
    (
        "refused",
        ["--set", "duration=0.0005"],
        {},
        "duration: got 0.0005; expected at least one control period",
    ),
    (
        "refused",
        ["--set", "initial.psi_deg=[5.0]"],
        {},
        "initial.psi_deg: got [5.0]; the diff-drive base has no steering",
    ),
    (
        "refused",
        ["--set", "controller.damping_threshold=-1"],
        {},
        "controller.damping_threshold: got -1; expected a positive number",
    ),
    ("refused", ["--set", "controller.stop_gain=0"], {}, "controller.stop_gain: got 0"),
    ("refused", ["--set", "controller.target_eta=nan"], {}, "controller.target_eta: got nan"),
    (
        "refused",
        [
            "--set",
            "path.closed=false",
            "--set",
            "controller.target_eta=50.0",
            "--set",
            "path.waypoints=[[1.5, 0.0, 0.65], [0.0, 1.0, 0.7], [-1.5, 0.0, 0.65]]",
        ],
        {},
        "controller.target_eta: got 50; on an open path the arc length η1 runs from 0 to",
    ),
    ("refused", ["--set", "controller.approach_speed=-1"], {}, "controller.approach_speed: got -1"),
    ("refused", ["--set", "controller.robust_bound=-1"], {}, "controller.robust_bound: got -1"),
    ("refused", ["--set", "plant.timestep=0"], {}, "plant.timestep: got 0; expected a positive"),
    (
        "refused",
        ["--set", "plant.timestep=1e-9"],
        {},
        "plant.timestep: got 1e-09; expected at least 1e-06 s",
    ),
    ("refused", ["--set", "plant.base_mass=0"], {}, "plant.base_mass: got 0; expected a positive"),
    (
        "refused",
        ["experiment-90-mujoco", "--set", "plant.base_mass=1e6"],
        {},
        "plant.base_mass: got 1000000.0; expected a mass in [1, 10000] kg",
    ),
    (
        "refused",
        ["--set", "plant.base_mass=0.5"],
        {},
        "plant.base_mass: got 0.5; expected a mass in [1, 10000] kg",
    ),
    (
        "refused",
        ["--set", "robot.mount=[0, 0, 1e9, 0]"],
        {},
        "robot.mount: got [0.0, 0.0, "
        "1000000000.0]; expected the arm's root within 100 m of the base's origin",
    ),
    (
        "refused",
        ["experiment-90-mujoco", "--set", "plant.timestep=0.01"],
        {},
        "plant.timestep: got 0.01; expected at most 0.001 s",
    ),
    ("refused", ["--set", "duration=nan"], {}, "duration: got nan; expected a positive number"),
    ("refused", ["--set", "duration=inf"], {}, "duration: got inf; expected a positive number"),
    ("refused", ["--set", "controller.speed=nan"], {}, "controller.speed: got nan"),
    ("refused", ["--set", "robot.output_dim=2.5"], {}, "robot.output_dim: got 2.5"),
    # silently ignored before: the parents are resolved before --set applies
    ("refused", ["--set", "extends=example1"], {}, "--set extends: a scenario's parent cannot"),
    # tracebacks before: scenario files
    ("files", ["{tmp}/self.toml"], {"self.toml": 'extends = "self.toml"\n'}, "extends itself"),
    (
        "files",
        ["{tmp}/a.toml"],
        {"a.toml": 'extends = "b.toml"\n', "b.toml": 'extends = "a.toml"\n'},
        "a scenario cannot extend itself, directly or through others",
    ),
    (
        "files",
        ["{tmp}/latin.toml"],
        {"latin.toml": _E1.encode() + b"# waist 90\xb0\n"},
        "is not UTF-8 text (byte 0xb0 on line 2)",
    ),
    ("files", ["{tmp}/blob.toml"], {"blob.toml": b"\x00\x01\x02PK\x03\x04"}, "is not a text file"),
    ("files", ["{tmp}/syntax.toml"], {"syntax.toml": "duration = = 3\n"}, "not valid TOML"),
    ("files", ["{tmp}"], {}, "is neither a built-in"),
    ("files", ["{tmp}/mine.toml"], {"mine.toml": 'extends = "nope.toml"\n'}, "extends: '"),
    ("files", ["{tmp}/mine.toml"], {"mine.toml": "extends = 5\n"}, "extends: got 5"),
    (
        "files",
        ["{tmp}/mine.toml"],
        {"mine.toml": 'extend = "example1"\n'},
        "'extend': unknown (did you mean 'extends'?)",
    ),
    (
        "files",
        ["{tmp}/u.toml"],
        {
            "u.toml": _E1 + '[robot]\nurdf = "bad.urdf"\nee_frame = "tool"\n',
            "bad.urdf": "not xml\n",
        },
        "robot.urdf: ",
    ),
    (
        "files",
        ["{tmp}/u.toml"],
        {
            "u.toml": _E1 + '[robot]\nurdf = "r.urdf"\nee_frame = "tool"\n',
            "r.urdf": '<?xml version="1.0"?>\n<sdf version="1.6"><model name="m"/></sdf>\n',
        },
        "has root element <sdf>",
    ),
    # tracebacks before: strings and ragged rows in number lists
    (
        "numbers",
        ["--set", "controller.W=[1, 'a', 3, 4, 5, 6]"],
        {},
        "controller.W[1]: got 'a'; expected a positive number",
    ),
    (
        "numbers",
        ["--set", "controller.W=[[1.0, 0.0], [0.0]]"],
        {},
        "controller.W[1]: got 1 numbers",
    ),
    (
        "numbers",
        ["--set", "controller.W=[[1.0, 'x'], [0.0, 1.0]]"],
        {},
        "controller.W[0][1]: got 'x'",
    ),
    (
        "numbers",
        ["--set", "controller.W='inertial'"],
        {},
        'controller.W: got \'inertial\'; expected "inertia", "identity", a list',
    ),
    (
        "numbers",
        ["--set", "controller.W={arm = 'inertial'}"],
        {},
        "controller.W.arm: got 'inertial'; expected one of inertia, identity, a positive",
    ),
    (
        "numbers",
        ["--set", "controller.input_limits=['12', 12, 12, 12]"],
        {},
        "controller.input_limits[0]: got '12'",
    ),
    (
        "numbers",
        ["--set", "controller.posture_damping=[0, [1], 0, 0]"],
        {},
        "controller.posture_damping[1]: got [1]",
    ),
    (
        "numbers",
        ["--set", "controller.speed=[[0.0, 0.1], [1.0]]"],
        {},
        "controller.speed[1]: got 1 numbers [1.0]; expected 2",
    ),
    (
        "numbers",
        ["--set", "controller.speed=[[0.0, 'fast']]"],
        {},
        "controller.speed[0][1]: got 'fast'",
    ),
    ("numbers", ["--set", "controller.speed=[]"], {}, "controller.speed: got []"),
    (
        "numbers",
        ["--set", "controller.speed=[[1.0, 0.1], [0.5, 0.2]]"],
        {},
        "profile times must increase strictly",
    ),
    ("numbers", ["--set", "robot.armature=['a', 0, 0, 0]"], {}, "robot.armature[0]: got 'a'"),
    (
        "numbers",
        ["--set", "path.waypoints=[[0.0, 0.0, 0.6], [1.0, 0.0]]", "--set", "path.closed=false"],
        {},
        "path.waypoints[1]: got 2 numbers [1.0, 0.0]; expected 3 like the first row",
    ),
    (
        "numbers",
        ["--set", "controller.transversal_poles=['a', -2.0]"],
        {},
        "controller.transversal_poles[0]: got 'a'",
    ),
    ("numbers", ["--set", "initial.base=['a', 0.0, 0.0]"], {}, "initial.base[0]: got 'a'"),
    ("numbers", ["--set", "robot.locked_joints=[1]"], {}, "robot.locked_joints[0]: got 1"),
    (
        "numbers",
        ["--set", "controller.joint_intervals_deg.waist='x'"],
        {},
        "controller.joint_intervals_deg.waist: got 'x'",
    ),
    ("numbers", ["--set", "initial.heading_deg='north'"], {}, "initial.heading_deg: got 'north'"),
    # messages that misled
    (
        "messages",
        ["--set", "controller=5"],
        {},
        "controller: got 5; expected the table [controller]",
    ),
    (
        "messages",
        ["--set", "controller.joint_intervals_deg.waist=[100.0, 80.0]"],
        {},
        "joint_intervals_deg.waist: got [100.0, 80.0]; expected [lower, upper] with lower",
    ),
    (
        "messages",
        ["--set", "controller.W=[1.0, 2.0, 3.0]"],
        {},
        "controller.W: got 3 numbers; expected 6",
    ),
    (
        "messages",
        ["--set", "controller.W=[1, 2, 3, 4, 5, -6]"],
        {},
        "controller.W[5]: got -6; expected a positive number",
    ),
    ("messages", ["--set", "controller.W={arm = -1}"], {}, "controller.W.arm: got -1"),
    ("messages", ["--set", "controller.W={foo = 1}"], {}, "controller.W.foo: unknown key"),
    (
        "messages",
        ["--set", "controller.W=[1, 2, 3"],
        {},
        "--set controller.W: '[1, 2, 3' is not a TOML value",
    ),
    ("messages", ["--set", "controller..rho=1"], {}, "--set: got key 'controller..rho'"),
    (
        "messages",
        ["--set", "path.closed='yes'"],
        {},
        "path.closed: got 'yes'; expected true or false",
    ),
    (
        "messages",
        ["--set", "plant.engine='bullet'"],
        {},
        "plant.engine: got 'bullet'; valid engines",
    ),
    ("messages", ["--set", "robot.base='tank'"], {}, "robot.base: got 'tank'"),
    # where the run goes
    ("out", ["--out", "{tmp}/afile"], {"afile": "mine\n"}, "exists and is not a directory"),
    # (it said "(File exists)" or "(Not a directory)": not which)
    ("out", ["--out", "{tmp}/afile/sub/run"], {"afile": "mine\n"}, "/afile' is a file)"),
    (
        "out",
        ["--out", "{tmp}/mine", "--force"],
        {"mine/notes.txt": "keep me\n"},
        "is not a pathfollow run",
    ),
]


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([PATHFOLLOW, "simulate", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)  # fmt: skip


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() if p.is_file() else b"<dir>"
            for p in sorted(folder.rglob("*"))}  # fmt: skip


@pytest.mark.parametrize(
    "kind,args,files,needle", CASES, ids=[f"{c[0]}-{i}" for i, c in enumerate(CASES)]
)
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, kind, args, files, needle):
    inputs = tmp_path / "in"
    inputs.mkdir()
    for name, content in files.items():
        file = inputs / name
        file.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            file.write_bytes(content)
        else:
            file.write_text(content)
    args = [a.replace("{tmp}", str(inputs)) for a in args]
    if not args or args[0].startswith("--"):
        args = ["example1", *args]
    if "--out" not in args:
        args += ["--out", str(tmp_path / "run")]
    before = _snapshot(tmp_path)
    proc = _run([*args, "--quiet"], tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("pathfollow: error: ")
    assert needle in lines[0], lines[0]
    assert "np.float64" not in lines[0] and "array(" not in lines[0]
    assert _snapshot(tmp_path) == before  # nothing written, nothing replaced or removed


def test_out_that_is_the_current_directory_is_refused_before_the_run(tmp_path):
    proc = _run(["example1", "--out", ".", "--force", "--quiet"], tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "is (or contains) the current directory" in proc.stderr
    assert list(tmp_path.iterdir()) == []
