"""Step time on real arms: a 7-DOF Panda on an omnidirectional base and TIAGo, each at the state
its scenario reaches on its path (where a controller spends its time), with and without hard
limits binding; and how the step grows with the number of joints (4: the paper's arm, 7: Panda,
12: a generated serial chain, frozen at mid-range joints far off the path)."""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path as FilePath

import numpy as np

from common import median_seconds, report
from pathfollow import Path
from pathfollow.control import Controller, ControllerConfig, Measurement
from pathfollow.control.limits import LimitsConfig
from pathfollow.control.obstacles import Obstacle
from pathfollow.robot import make_robot
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario


def chain_urdf(joints: int) -> str:
    """A serial arm of ``joints`` revolute joints, alternating yaw and pitch, 0.12 m links."""
    parts = ['<?xml version="1.0"?>\n<robot name="chain">\n<link name="l0"/>\n']
    for i in range(joints):
        axis = "0 0 1" if i % 2 == 0 else "0 1 0"
        parts.append(
            f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
            f'<origin xyz="0 0 {0.12 if i else 0.0}"/><axis xyz="{axis}"/>'
            f'<limit lower="-2.5" upper="2.5" effort="50" velocity="2"/></joint>\n'
            f'<link name="l{i + 1}"><inertial><origin xyz="0 0 0.06"/><mass value="0.8"/>'
            f'<inertia ixx="0.002" iyy="0.002" izz="0.001" ixy="0" ixz="0" iyz="0"/>'
            f"</inertial></link>\n"
        )
    parts.append(f'<joint name="tip" type="fixed"><parent link="l{joints}"/>'
                 '<child link="tool"/><origin xyz="0 0 0.12"/></joint>\n'
                 '<link name="tool"/>\n</robot>\n')  # fmt: skip
    return "".join(parts)


def stepper(robot, path: Path):
    """A call of one warm ``controller.step`` on a frozen measurement."""
    controller = Controller(robot, path, ControllerConfig(rho=-10.0))
    q = 0.5 * (robot.arm.lower + robot.arm.upper)
    meas = Measurement(q, np.zeros(robot.n), np.zeros(3), np.zeros(robot.base.delta_s))
    controller.step(meas, 1e-3)  # warm start
    return _frozen(controller, meas)


def holding_stepper(path: Path):
    """A warm step of PR2's arm on an omni base, which keeps the holding rows (an arm that
    cannot hold itself everywhere, docs/limits.md), frozen at its preferred posture far off
    the path (eight rows bind: a QP); and a call of its holding terms alone."""
    robot = make_robot(arm="pr2", ee_frame="r_gripper_tool_frame", base="omni")
    controller = Controller(robot, path, ControllerConfig(rho=-10.0))
    assert controller.hard_limits.holding
    q = 0.5 * (controller.limits.q_min + controller.limits.q_max)
    meas = Measurement(q, np.zeros(robot.n), np.zeros(3), np.zeros(0))
    controller.step(meas, 1e-3)
    n, dq = robot.n, np.full(robot.n, 0.1)
    buffers = (np.zeros(n), np.zeros((n, n)), np.zeros(n))

    def terms():
        robot.arm.holding_terms(q, dq, *buffers)

    return _frozen(controller, meas), terms


def _frozen(controller, meas):
    state = controller.state
    gamma_b, lam, integral, t = state.gamma_b, state.lam, state.speed_integral, state.t

    def call():
        # the measurement is frozen: put the controller's own states back after each step
        # (the time too: each call is the same step, not a next one that finds the joints'
        # velocities where the last one predicted they would not be)
        controller.step(meas, 1e-3)
        state.gamma_b, state.speed_integral, state.lam, state.t = gamma_b, integral, lam, t

    return call


#: five cylinders about a base, in its frame [m] (x, y, radius): near enough that every one
#: has rows (within the obstacles' activation distance of the footprint), none on the path
NEAR_OBSTACLES = ((-0.75, 0.0, 0.12), (-0.6, 0.55, 0.1), (-0.6, -0.55, 0.1), (0.1, -0.75, 0.1),
                  (0.55, -0.65, 0.08))  # fmt: skip


def settled_stepper(name: str, limits: LimitsConfig, binding: bool = False,
                    obstacles: bool = False):  # fmt: skip
    """A step of scenario ``name`` at the state its run reaches after 8 s (on the path, as a
    controller spends its time), with hard ``limits``; with ``binding``, that state pushed
    into its limits: three joints at 99.5 % of their velocity limits, the base at its speed
    limits; with ``obstacles``, the five :data:`NEAR_OBSTACLES` about the base."""
    scenario = load_scenario(name, ["duration=8.0"])
    result = run_scenario(scenario)
    robot, path = scenario.build_robot(), scenario.build_path()
    config = replace(scenario.build_controller(robot, path).config, limits=limits)
    last = -1
    base = np.array([result["base_x"][last], result["base_y"][last], result["base_theta"][last]])
    placed = []
    if obstacles:
        c, s = np.cos(base[2]), np.sin(base[2])
        for x, y, radius in NEAR_OBSTACLES:
            center = (base[0] + c * x - s * y, base[1] + s * x + c * y, 0.5)
            placed.append(Obstacle("cylinder", center, radius=radius, height=1.0))
    controller = Controller(robot, path, config, placed)
    q, dq = result.block("q")[last].copy(), result.block("dq")[last].copy()
    meas = Measurement(q, dq, base, result.block("psi")[last].copy())
    state = controller.state
    state.lam, state.gamma_b = float(result["lam"][last]), result.block("gamma")[last]
    state.speed_integral, state.t = float(result["speed_integral"][last]), 8.0
    if binding:
        hard = controller.hard_limits
        dq[1:4] = 0.995 * hard.dq_limit[1:4] * np.sign(dq[1:4] + 1e-9)
        state.gamma_b = 0.999 * hard.gamma_limit
    command = controller.step(meas, 1e-3)
    if obstacles:  # every obstacle has rows this step
        active = np.isfinite(controller._obstacle_work.h[: len(placed)])
        assert active.all(), controller._obstacle_work.h
    if binding:
        assert command.active_limits >= 2, command.active_limits  # the figure is of a QP
    else:
        assert command.limit_stage == 0, controller.limit_names[int(command.binding_limit)]
    return _frozen(controller, meas)


def interleaved_us(calls: dict, rounds: int = 3) -> dict:
    """Median step time of each call [µs], measured in turns; the best round of each, so that a
    burst of load on this shared machine does not land on one of them only."""
    best = {name: float("inf") for name in calls}
    for _ in range(rounds):
        for name, call in calls.items():
            best[name] = min(best[name], median_seconds(call, rounds=1) * 1e6)
    return best


def run() -> None:
    scenario = load_scenario("panda-omni")
    panda = scenario.build_robot()
    path = scenario.build_path()
    with tempfile.TemporaryDirectory() as folder:
        urdf = FilePath(folder) / "chain12.urdf"
        urdf.write_text(chain_urdf(12))
        tiago = load_scenario("tiago")
        every = LimitsConfig(base_speed=[0.5, 1.0], base_acceleration=[1.0, 2.0])
        holding, holding_terms = holding_stepper(path)
        calls = {
            "holding": holding,
            "holding-terms": holding_terms,
            "panda-omni": settled_stepper("panda-omni", LimitsConfig()),
            "tiago": settled_stepper("tiago", LimitsConfig()),
            "panda-omni-far": stepper(panda, path),
            "tiago-far": stepper(tiago.build_robot(), tiago.build_path()),
            "tiago-free": settled_stepper("tiago", LimitsConfig(enabled=False)),
            "tiago-all": settled_stepper("tiago", every),
            "tiago-binding": settled_stepper("tiago", every, binding=True),
            "tiago-obstacles": settled_stepper("tiago", every, obstacles=True),
            4: stepper(load_scenario("example1").build_robot(), path),
            7: stepper(make_robot(arm="panda", ee_frame="panda_hand_tcp"), path),
            12: stepper(make_robot(urdf=urdf, ee_frame="tool"), path),
        }
        t = interleaved_us(calls)
    report("controller.step, on its path, 7-DOF Panda on an omni base", t["panda-omni"], "µs",
           15.0)  # fmt: skip
    report("controller.step, on its path, TIAGo (8 joints, diff-drive)", t["tiago"], "µs", 15.0)
    report("  the same, frozen far off the path (limits binding): Panda", t["panda-omni-far"],
           "µs")  # fmt: skip
    report("  the same, frozen far off the path (limits binding): TIAGo", t["tiago-far"], "µs")
    report("TIAGo on its path: limits off", t["tiago-free"], "µs")
    report("  every limit on, none binding / limits off", t["tiago-all"] / t["tiago-free"], "x",
           1.3)  # fmt: skip
    report("  TIAGo, every limit on, several binding (a QP)", t["tiago-binding"], "µs", 25.0)
    report("  TIAGo, every limit on and five obstacles near its base", t["tiago-obstacles"], "µs",
           40.0)  # fmt: skip
    report("controller.step, PR2's arm, omni, holding rows kept, far off the path (a QP)",
           t["holding"], "µs")  # fmt: skip
    report("  of which its holding terms (Arm.holding_terms: three Pinocchio calls)",
           t["holding-terms"], "µs")  # fmt: skip
    for joints in (4, 7, 12):
        report(f"controller.step, diff-drive base, {joints:2d} joints", t[joints], "µs")
    report("  ratio 7 / 4 joints", t[7] / t[4], "x")
    report("  ratio 12 / 4 joints", t[12] / t[4], "x")
