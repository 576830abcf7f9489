"""Controller benchmarks: one warm ``controller.step`` of the 4-DOF robot; example1 at 1 kHz;
the experiment on the MuJoCo plant with sensing."""

from __future__ import annotations

from common import median_seconds, report
from pathfollow.control import Measurement
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario


def run() -> None:
    scenario = load_scenario("example1")
    robot = scenario.build_robot()
    path = scenario.build_path()
    controller = scenario.build_controller(robot, path)
    state = scenario.initial_state(robot, controller)
    meas = Measurement(state.q, state.dq, state.base, state.psi)
    controller.step(meas, 1e-3)  # warm start: λ* known from here on

    def call():
        controller.step(meas, 1e-3)

    report("controller.step, warm, 4-DOF paper robot", median_seconds(call) * 1e6, "µs", 10.0)
    run_scenario(load_scenario("example1", ["duration=1.0"]))  # load the compiled code
    runs = [run_scenario(load_scenario("example1")) for _ in range(2)]  # the better of two
    result = min(runs, key=lambda r: r.wall_s)
    speedup = result.duration / result.wall_s
    report("example1 (60 s at 1 kHz): times faster than real time", speedup, "x", 50.0, True)
    report("  controller step inside the simulation (median)",
           result.summary()["controller_step_us_median"], "µs")  # fmt: skip
    mujoco_runs = [run_scenario(load_scenario("experiment-90-mujoco", ["duration=20.0"]))
                   for _ in range(2)]  # the better of two, as for example1  # fmt: skip
    mujoco_run = min(mujoco_runs, key=lambda r: r.wall_s)
    report("experiment-90-mujoco (20 s, MuJoCo, sensing): times faster than real time",
           mujoco_run.duration / mujoco_run.wall_s, "x", 15.0, True)  # fmt: skip
    report("  controller step inside it (median, PID and robust term)",
           mujoco_run.summary()["controller_step_us_median"], "µs")  # fmt: skip
