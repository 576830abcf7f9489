"""The robot zoo: every serial arm example-robot-data ships, on every base kind, on three paths,
from default settings; a table of what each cell does (docs/robots.md).

    python scripts/robot_zoo.py                 # every cell, the table on stdout
    python scripts/robot_zoo.py --write         # ... and into docs/robots.md
    python scripts/robot_zoo.py --only panda ur5 --bases fixed

Each cell is a scenario written from the arm's own geometry: the tool's position at the
default start posture (the middle of the preferred intervals), h0 in the base frame, and the
arm's reach (the distance from the first joint to the tool, summed along the chain). The
paths start at least 0.2 m from the tool:

* loop: on a wheeled base, a circle of radius 1.5 m at the tool's height; on a fixed base, a
  circle of radius 0.15 reach in the vertical plane across the arm, the tool 0.2 m outside it;
* s-curve: an open S over 3 m (wheeled) or 0.5 reach (fixed), 0.2 m away, in the
  rotation-minimizing frame (an S has an inflection, where the Frenet frame does not exist);
* out-of-reach (fixed base only): an ellipse that leaves the reach by 30 %.

A cell reports: follows (cross-track <= 1 mm and speed error <= 1 mm/s after settling), slowed
by a limit (which), stopped on the path at the edge of its reach, out of reach (a fixed-base
cell off its path where no posture inside the margined joint limits that the inputs hold
against gravity comes within 1 mm of any point of the path: :func:`nearest_reach` says how
close one can), or what went wrong; and
every limit violation (all must be 0 on the nominal plant).

    python scripts/robot_zoo.py --plant mujoco --write   # the same cells on MuJoCo

On MuJoCo a cell reports how it ended, its cross-track error after settling (the engine's own
tool) and each limit's largest excess as a share of the limit (a joint's velocity limit, its
position range, its input bound): the issue asks for at most 1 %.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: arm name in example-robot-data, its tool frame
ARMS = {
    "panda": "panda_hand_tcp",
    "ur3": "tool0",
    "ur5": "tool0",
    "ur10": "tool0",
    "xarm7": "link_eef",
    "z1": "gripperStator",
    "kinova": "j2s6s200_end_effector",
    "so101": "gripper_frame_link",
    "so100": "gripper",
    "bravo7_no_ee": "contact_point",
    "tiago_no_hand": "arm_tool_link",
    "tiago_pro": "arm_right_tool_link",
    "pr2": "r_gripper_tool_frame",
    "talos_arm": "wrist_left_ft_tool_link",
}
BASES = ("diff-drive", "omni", "car-like", "fixed")
PATHS = ("loop", "s-curve", "out-of-reach")
#: a wheeled base's arm mount: on top of the chassis, [x, y, z, yaw_deg]
MOUNT = [0.2, 0.0, 0.4, 0.0]
SETTLE_S, DURATION_S = 15.0, 40.0
DOCS = Path(__file__).resolve().parents[1] / "docs" / "robots.md"
BEGIN, END = "<!-- zoo table begin -->", "<!-- zoo table end -->"
MUJOCO_BEGIN, MUJOCO_END = "<!-- zoo mujoco table begin -->", "<!-- zoo mujoco table end -->"
#: a fixed-base cell is out of reach when no posture comes closer to its path than this [m]
REACH_TOLERANCE = 1e-3


@dataclass
class Cell:
    arm: str
    base: str
    path: str
    outcome: str
    cross_mm: float | None = None
    speed_mm_s: float | None = None
    violation: float = 0.0
    detail: str = ""


def geometry(arm: str, base: str) -> tuple[np.ndarray, float]:
    """The tool's home position h0 in the base frame [m] (at the default start posture, the
    middle of the preferred intervals) and the arm's reach [m]."""
    import pinocchio as pin

    from pathfollow import Path as Curve
    from pathfollow.control import Controller, ControllerConfig

    robot = _robot(arm, base)
    square = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0]]  # any path: the posture
    controller = Controller(robot, Curve.from_waypoints(square, closed=True), ControllerConfig())
    q = 0.5 * (controller.limits.q_min + controller.limits.q_max)
    h0 = robot.ee_in_base(q)

    model = robot.arm.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    points = [data.oMi[j].translation for j in range(1, model.njoints)]
    points.append(data.oMf[robot.arm.frame_id].translation)
    reach = float(sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(points)))
    return h0, reach


def _robot(arm: str, base: str):
    from pathfollow.robot import Mount, make_robot

    mount = Mount() if base == "fixed" else Mount(x=MOUNT[0], y=MOUNT[1], z=MOUNT[2])
    kwargs = {"wheelbase": 0.8} if base == "car-like" else {}
    return make_robot(arm=arm, ee_frame=ARMS[arm], base=base, mount=mount, **kwargs)


def waypoints(kind: str, base: str, h0: np.ndarray, reach: float) -> tuple[list, bool] | None:
    """The cell's path as (waypoints, closed), in the world with the base at the origin
    facing +x; None where the path does not apply (out-of-reach on a wheeled base)."""
    x0, y0, z0 = (float(v) for v in h0)
    ahead = np.array([1.0, 0.0, 0.0]) if math.hypot(x0, y0) < 1e-3 else np.array(
        [x0, y0, 0.0]) / math.hypot(x0, y0)  # fmt: skip
    side = np.array([-ahead[1], ahead[0], 0.0])
    if base != "fixed":
        if kind == "loop":
            radius = 1.5
            center = np.array([x0, y0, z0]) - (radius + 0.25) * side
            th = np.linspace(0.0, 2.0 * np.pi, 13)
            pts = [center + radius * (np.cos(t) * side + np.sin(t) * ahead) for t in th]
            pts[-1] = pts[0]
            return [p.tolist() for p in pts], True
        if kind == "s-curve":
            s = np.linspace(0.0, 3.0, 9)
            start = np.array([x0, y0, z0]) + 0.25 * side
            pts = [start + si * ahead + 0.4 * np.sin(np.pi * si / 1.5) * side for si in s]
            return [p.tolist() for p in pts], False
        return None
    if kind == "loop":  # in the vertical plane across the arm, the tool 0.2 m outside it
        radius = 0.15 * reach
        center = np.array([x0, y0, z0]) + (radius + 0.2) * side
        th = np.linspace(0.0, 2.0 * np.pi, 13)
        up = np.array([0.0, 0.0, 1.0])
        pts = [center + radius * (np.cos(t) * side + np.sin(t) * up) for t in th]
        pts[-1] = pts[0]
        return [p.tolist() for p in pts], True
    if kind == "s-curve":
        length = 0.5 * reach
        s = np.linspace(-0.5 * length, 0.5 * length, 9)
        start = np.array([x0, y0, z0]) + 0.2 * ahead
        pts = [start + si * side + 0.1 * reach * np.sin(2 * np.pi * si / length) * ahead
               for si in s]  # fmt: skip
        return [p.tolist() for p in pts], False
    # out of reach: an ellipse from 0.2 m ahead of the tool to 1.3 reach from the base
    near = np.array([x0, y0, z0]) + 0.2 * ahead
    far = 1.3 * reach
    along = float(np.dot(near, ahead))
    half = 0.5 * (far - along)
    center = near + half * ahead
    th = np.linspace(0.0, 2.0 * np.pi, 13)
    pts = [center + half * np.cos(t) * ahead + 0.3 * half * np.sin(t) * side for t in th]
    pts[-1] = pts[0]
    return [p.tolist() for p in pts], True


def nearest_reach(scenario, starts: int = 40) -> tuple[float, float]:
    """How close the tool of a fixed-base ``scenario`` can be held still to its path: the
    least distance [m] over (q, λ) of |y(q) − σ(λ)| with every joint inside its margined
    position limits (the hard limits' barriers) and the input that holds q against gravity,
    g(q) / gain, inside the input bounds (inside the holding rows' share of them, where the
    controller keeps those rows); from ``starts`` starts (the start posture first).
    Returns it and the λ where it is."""
    import pinocchio as pin
    from scipy.optimize import minimize

    robot, path = scenario.build_robot(), scenario.build_path()
    controller = scenario.build_controller(robot, path)
    state = scenario.initial_state(robot, controller)
    hard, gain = controller.hard_limits, robot.data.gain
    lower = np.where(np.isfinite(hard.q_lower), hard.q_lower, -np.pi)
    upper = np.where(np.isfinite(hard.q_upper), hard.q_upper, np.pi)
    first, last = path.lam_range
    model = robot.arm.model
    data = model.createData()

    def squared(x: np.ndarray) -> float:
        state.q = x[:-1]
        return float(np.sum((robot.output(state)[:3] - path.point(x[-1])[:3]) ** 2))

    def holding(x: np.ndarray) -> np.ndarray:  # >= 0: the gravity hold inside the bounds
        torque = pin.computeGeneralizedGravity(model, data, x[:-1])
        if hard.holding:  # the holding rows' share of the bounds (control/limits.py)
            return np.r_[hard.g_upper - torque, torque - hard.g_lower]
        hold = torque / gain
        return np.r_[hard.u_upper - hold, hold - hard.u_lower]

    rng = np.random.default_rng(0)
    home = state.q.copy()
    lam_home = path.project(robot.output(state)[: robot.p])
    best, where = np.inf, first
    for k in range(starts):
        x0 = np.r_[home, lam_home] if k == 0 else np.r_[rng.uniform(lower, upper),
                                                        rng.uniform(first, last)]  # fmt: skip
        found = minimize(squared, x0, method="SLSQP",
                         bounds=[*zip(lower, upper, strict=True), (first, last)],
                         constraints=[{"type": "ineq", "fun": holding}])  # fmt: skip
        if found.fun < best and np.all(holding(found.x) >= -1e-6):
            best, where = float(found.fun), float(found.x[-1])
    return float(np.sqrt(best)), where


def scenario_text(arm: str, base: str, kind: str, pts: list, closed: bool,
                  plant: str = "nominal") -> str:  # fmt: skip
    rows = ",\n".join("  [" + ", ".join(f"{v:.4f}" for v in p) + "]" for p in pts)
    frame = 'frame = "rotation-minimizing"\n' if kind == "s-curve" else ""
    mount = "" if base == "fixed" else f"mount = {MOUNT}\n"
    wheelbase = "wheelbase = 0.8\n" if base == "car-like" else ""
    return (
        f'name = "zoo-{arm}-{base}-{kind}"\nduration = {DURATION_S}\nsettle_s = {SETTLE_S}\n'
        f"log_rate = {1000.0 if plant == 'mujoco' else 50.0}\n\n"
        f'[robot]\narm = "{arm}"\nee_frame = "{ARMS[arm]}"\nbase = "{base}"\n'
        f"{mount}{wheelbase}\n[path]\nwaypoints = [\n{rows},\n]\nclosed = {str(closed).lower()}\n"
        f"{frame}" + ('\n[plant]\nengine = "mujoco"\n' if plant == "mujoco" else "")
    )


def run_cell(arm: str, base: str, kind: str, folder: Path, plant: str = "nominal") -> Cell | None:
    from pathfollow.errors import PathfollowError
    from pathfollow.run import run_scenario
    from pathfollow.scenarios import load_scenario

    try:
        h0, reach = geometry(arm, base)
    except PathfollowError as exc:
        return Cell(arm, base, kind, "refused", detail=str(exc).splitlines()[0])
    except Exception as exc:  # a bug: the table must show it
        return Cell(arm, base, kind, "traceback", detail=f"{type(exc).__name__}: {exc}")
    made = waypoints(kind, base, h0, reach)
    if made is None:
        return None
    file = folder / f"{arm}-{base}-{kind}.toml"
    file.write_text(scenario_text(arm, base, kind, *made, plant=plant))
    try:
        result = run_scenario(load_scenario(str(file)))
    except PathfollowError as exc:
        return Cell(arm, base, kind, "refused", detail=str(exc).splitlines()[0])
    except Exception as exc:  # a bug: the table must show it
        return Cell(arm, base, kind, "traceback", detail=f"{type(exc).__name__}: {exc}")
    if plant == "mujoco":
        return _engine_cell(arm, base, kind, result)
    s = result.summary()
    violation = max(s[k] for k in ("joint_limit_violation_max", "joint_velocity_violation_max",
                                   "input_violation_max", "base_limit_violation_max"))  # fmt: skip
    cross = s["cross_track_max_ss"]
    speed = s["speed_error_rms_ss"]
    cell = Cell(arm, base, kind, "", None if cross is None else 1e3 * cross,
                None if speed is None else 1e3 * speed, violation)  # fmt: skip
    if s["termination"] != "completed":
        cell.outcome, cell.detail = "failed", s["termination"]
        return cell
    slowed = next((d for d in s["diagnosis"] if "slowed the output" in d), "")
    limit = (
        slowed.split("the binding limit most of that time: ")[-1].split(";")[0] if slowed else ""
    )
    on_path = cross is not None and cross <= 1e-3
    if on_path and speed is not None and speed <= 1e-3:
        cell.outcome = "follows"
    elif on_path and "waits on the path" in slowed:
        cell.outcome, cell.detail = "stops on the path", limit
    elif on_path and slowed:
        cell.outcome, cell.detail = "slowed", limit
    elif base == "fixed" and (reach := nearest_reach(load_scenario(str(file))))[0] > (
        REACH_TOLERANCE
    ):
        cell.outcome = "out of reach"
        cell.detail = (f"no posture inside the limits, held against gravity by the inputs, is "
                       f"closer than {1e3 * reach[0]:.0f} mm to the path (at λ = "
                       f"{reach[1]:.3f})")  # fmt: skip
        if limit:
            cell.detail += f"; binding: {limit}"
    else:
        said = [d for d in s["diagnosis"] if not d.startswith("the model gives")]  # (assumed)
        cell.outcome, cell.detail = "off the path", "; ".join(said)[:120]
    return cell


def excess_shares(result) -> dict[str, float]:
    """Each kind of limit's largest excess over the run, as a share of the limit (0 where
    nothing passes), over the logged rows (a MuJoCo cell logs every period, 1 kHz, so that
    none is missed; the summary's absolute figures count every period whatever the rate):
    a joint's velocity over its velocity limit, its position beyond its interval over the
    interval's width, its input beyond a bound over that bound, the base's speeds over
    theirs. Limits that are infinite are left out."""
    hard, robot = result.hard_limits, result.robot
    n, db = robot.n, robot.base.delta_b
    q, dq, u = result.block("q"), result.block("dq"), result.block("u")[:, :n]
    width = hard.q_upper_limit - hard.q_lower_limit
    past = np.maximum(q - hard.q_upper_limit, hard.q_lower_limit - q)
    bound = np.maximum(np.abs(hard.u_upper), np.abs(hard.u_lower))
    pairs = {
        "velocity": (np.abs(dq) - hard.dq_limit, hard.dq_limit),
        "position": (past, width),
        "input": (np.maximum(u - hard.u_upper, hard.u_lower - u), bound),
    }
    if db:
        pairs["base speed"] = (np.abs(result.block("gamma")) - hard.gamma_limit,
                               hard.gamma_limit)  # fmt: skip
    shares = {}
    for name, (excess, limit) in pairs.items():
        finite = np.isfinite(limit) & (limit > 0.0)
        share = excess[:, finite] / limit[finite]
        shares[name] = max(0.0, float(share.max())) if share.size else 0.0
    return shares


def _engine_cell(arm: str, base: str, kind: str, result) -> Cell:
    """A MuJoCo cell: how it ended, the engine's cross-track error, the limits' excess."""
    s = result.summary()
    shares = excess_shares(result)
    worst = max(shares, key=lambda k: shares[k])
    cross = s["cross_track_max_ss"]
    cell = Cell(arm, base, kind, "", None if cross is None else 1e3 * cross,
                None if s["speed_error_rms_ss"] is None else 1e3 * s["speed_error_rms_ss"],
                100.0 * shares[worst])  # fmt: skip
    if s["termination"] != "completed":
        cell.outcome, cell.detail = "failed", s["termination"]
    elif shares[worst] <= 0.01:
        cell.outcome = "inside the limits"
    else:
        cell.outcome, cell.detail = "passes a limit", f"{worst} by {100 * shares[worst]:.1f} %"
    return cell


def merged(old: str, new: str) -> str:
    """The table ``old`` with the rows of ``new``'s cells (arm, base, path) replaced in place
    and its other rows kept, so that a run of a few arms (``--only``) updates just those."""

    def key(row: str) -> tuple[str, ...]:
        return tuple(c.strip() for c in row.strip().strip("|").split("|")[:3])

    fresh = {key(r): r for r in new.strip().splitlines()[2:]}
    rows = [r for r in old.strip().splitlines() if r.startswith("|")]
    if len(rows) < 2:
        return new.strip()
    kept = [fresh.pop(key(r), r) for r in rows[2:]]
    return "\n".join(new.strip().splitlines()[:2] + kept + list(fresh.values()))


def table(cells: list[Cell], plant: str = "nominal") -> str:
    passed = "limits passed by [% of the limit]" if plant == "mujoco" else "limits passed by"
    lines = [f"| arm | base | path | outcome | cross-track max [mm] | speed error rms [mm/s] "
             f"| {passed} | detail |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for c in cells:
        cross = "—" if c.cross_mm is None else f"{c.cross_mm:.3f}"
        speed = "—" if c.speed_mm_s is None else f"{c.speed_mm_s:.3f}"
        detail = c.detail.replace("|", "/")
        lines.append(f"| {c.arm} | {c.base} | {c.path} | {c.outcome} | {cross} | {speed} | "
                     f"{c.violation:.3g} | {detail} |")  # fmt: skip
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", nargs="*", default=list(ARMS), help="arms (default: all)")
    parser.add_argument("--bases", nargs="*", default=list(BASES))
    parser.add_argument("--paths", nargs="*", default=list(PATHS))
    parser.add_argument("--plant", choices=("nominal", "mujoco"), default="nominal")
    parser.add_argument("--write", action="store_true", help="put the table in docs/robots.md")
    args = parser.parse_args(argv)
    cells = []
    with tempfile.TemporaryDirectory() as tmp:
        for arm in args.only:
            for base in args.bases:
                for kind in args.paths:
                    cell = run_cell(arm, base, kind, Path(tmp), args.plant)
                    if cell is None:
                        continue
                    cells.append(cell)
                    print(f"{arm:14s} {base:10s} {kind:12s} {cell.outcome:18s} "
                          f"{cell.detail[:70]}", file=sys.stderr, flush=True)  # fmt: skip
    text = table(cells, args.plant)
    print(text)
    if args.write:
        doc = DOCS.read_text()
        begin, end = (MUJOCO_BEGIN, MUJOCO_END) if args.plant == "mujoco" else (BEGIN, END)
        start, stop = doc.index(begin) + len(begin), doc.index(end)
        DOCS.write_text(doc[:start] + "\n" + merged(doc[start:stop], text) + "\n" + doc[stop:])
    return 0


if __name__ == "__main__":
    sys.exit(main())
