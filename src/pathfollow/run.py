"""Run a scenario end to end: build, simulate, write summary.json, trajectory.csv, figures."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path as FilePath

from .rundir import run_directory
from .scenarios import Scenario
from .sim import Result, simulate


def run_scenario(scenario: Scenario, progress: Callable[[float], None] | None = None) -> Result:
    """Simulate ``scenario`` and return its result (nothing written)."""
    robot = scenario.build_robot()
    path = scenario.build_path()
    controller = scenario.build_controller(robot, path)
    initial = scenario.initial_state(robot, controller)
    plant, sensing = scenario.build_plant(robot)
    start = time.perf_counter()
    result = simulate(
        controller,
        initial,
        duration=scenario.top("duration"),
        control_rate=scenario.top("control_rate"),
        log_rate=scenario.top("log_rate"),
        continuous=scenario.top("continuous_control"),
        gamma_b0=scenario.initial_gamma_b(robot),
        progress=progress,
        name=scenario.name,
        plant=plant,
        sensing=sensing,
    )
    result.wall_s = time.perf_counter() - start
    result.settle_s = scenario.top("settle_s")
    return result


def write_run(
    scenario: Scenario,
    out: str | FilePath,
    force: bool = False,
    progress: Callable[[float], None] | None = None,
    figures: bool = True,
    animation: bool = False,
) -> Result:
    """Run ``scenario`` and write its directory ``out`` (all or nothing)."""
    from .plots.run_figures import write_figures

    with run_directory(out, force) as stage:
        result = run_scenario(scenario, progress)
        result.write_summary(stage / "summary.json")
        result.to_csv(stage / "trajectory.csv")
        if figures:
            write_figures(result, stage, scenario.top("snapshot_interval"))
        if animation:
            from .plots.animation import animate_top_view

            animate_top_view(result, stage / "animation.gif")
    return result
