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
    with run_directory(out, force) as stage:
        result = run_scenario(scenario, progress)
        write_result(result, scenario, stage, figures, animation)
    return result


def write_result(
    result: Result, scenario: Scenario, folder: FilePath, figures: bool = True,
    animation: bool = False,
) -> None:  # fmt: skip
    """summary.json, trajectory.csv, the figures and optionally animation.gif into ``folder``."""
    result.write_summary(folder / "summary.json")
    result.to_csv(folder / "trajectory.csv")
    if not len(result.t):  # stopped before its first row: nothing to draw
        return
    if figures:
        from .plots.run_figures import write_figures

        write_figures(result, folder, scenario.top("snapshot_interval"))
    if animation:
        from .plots.animation import animate_top_view

        animate_top_view(result, folder / "animation.gif")
