"""Run a scenario end to end: build, simulate, write summary.json, trajectory.csv, figures."""

from __future__ import annotations

import csv
import json
import shutil
import time
from collections.abc import Callable
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from .errors import STOPS, ConfigError, run_so_far, stopped_how
from .rundir import BAG, RunDirError, run_directory, signals_held
from .scenarios import Scenario, scenario_from_record
from .scenarios.loader import scenario_error
from .sim import Result, simulate
from .sim.result import column_names


def run_scenario(scenario: Scenario, progress: Callable[[float], None] | None = None) -> Result:
    """Simulate ``scenario`` and return its result (nothing written)."""
    robot = scenario.build_robot()
    path = scenario.build_path()
    controller = scenario.build_controller(robot, path)
    initial = scenario.initial_state(robot, controller)
    plant, sensing = scenario.build_plant(robot)
    start = time.perf_counter()
    try:
        result = _simulate(scenario, controller, initial, plant, sensing, progress)
    except ConfigError as exc:  # a combination the loader let through: the user's key
        raise scenario_error(exc, "") from None
    except STOPS as exc:  # stopped from outside: the run so far, as ``exc.result``
        partial = run_so_far(exc)
        if partial is not None:
            partial.wall_s = time.perf_counter() - start
            partial.settle_s = scenario.top("settle_s")
        raise
    result.wall_s = time.perf_counter() - start
    result.settle_s = scenario.top("settle_s")
    return result


def _simulate(scenario: Scenario, controller, initial, plant, sensing, progress) -> Result:
    """:func:`pathfollow.sim.simulate` with the scenario's settings."""
    robot = controller.robot
    return simulate(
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
        estimation=scenario.build_estimation(),
        disturbance=scenario.build_disturbance(),
    )


def write_run(
    scenario: Scenario,
    out: str | FilePath,
    force: bool = False,
    progress: Callable[[float], None] | None = None,
    figures: bool = True,
    animation: bool = False,
    bag: bool = False,
) -> Result:
    """Run ``scenario`` and write its directory ``out``: all of it, or nothing when the run
    never started (bad input; a signal before the first step). A run stopped by Ctrl-C or a
    termination signal leaves its log (trajectory.csv, summary.json with the termination,
    scenario.json; no figures, animation or bag, which take long, see docs/scenarios.md) and
    the signal's exception is raised again, ``written`` set to ``out``."""
    if bag:
        from .bag import require_bag_support

        require_bag_support()  # before the run, not after it
    stopped: BaseException | None = None
    with run_directory(out, force) as stage:
        try:
            result = run_scenario(scenario, progress)
        except STOPS as exc:
            if run_so_far(exc) is None:  # stopped before the run started: nothing to keep
                raise
            stopped, result = exc, run_so_far(exc)
        try:
            if stopped is None:
                write_result(result, scenario, stage, figures, animation, bag)
            else:
                write_result(result, scenario, stage, figures=False)
        except STOPS as exc:  # while drawing: the log is written, and kept
            stopped = exc
    if stopped is not None:
        stopped.written = out  # type: ignore[attr-defined]
        raise stopped
    return result


def write_result(
    result: Result, scenario: Scenario, folder: FilePath, figures: bool = True,
    animation: bool = False, bag: bool = False,
) -> None:  # fmt: skip
    """summary.json, trajectory.csv, scenario.json, the figures, optionally animation.gif
    and the bag, into ``folder``. A figure that cannot be drawn does not lose the run: the
    diagnosis says so and the rest is written. The log comes first: a Ctrl-C or termination
    signal while the figures, the animation or the bag are made stops them, says so in the
    diagnosis, and is raised again (``drawing`` true, ``result`` the run) with the log kept."""
    to_draw = bag or (len(result.t) > 0 and (figures or animation))
    bag_done = not bag
    try:
        with signals_held():  # the log whole, before anything is drawn
            result.to_csv(folder / "trajectory.csv")
            (folder / "scenario.json").write_text(json.dumps(scenario.record(), indent=2) + "\n")
            result.write_summary(folder / "summary.json")
        if not to_draw:
            return
        if bag:
            from .bag import write_bag

            write_bag(result, folder / BAG)
            bag_done = True
        if len(result.t):  # (a run stopped before its first row has nothing to draw)
            if figures:
                from .plots.run_figures import write_figures

                _drawn(result, "the figures", write_figures, result, folder,
                       scenario.top("snapshot_interval"))  # fmt: skip
            if animation:
                from .plots.animation import animate_top_view

                _drawn(result, "the animation", animate_top_view, result,
                       folder / "animation.gif")  # fmt: skip
    except STOPS as exc:
        if not bag_done:  # a bag half written is none: `pathfollow export` makes it later
            shutil.rmtree(folder / BAG, ignore_errors=True)
        if to_draw:
            word = stopped_how(exc)
            note = f"{word} while the figures, the animation or the bag were made"
            result.notes.append(f"{note}: the run's log is whole, those may not all be there")
            with signals_held():
                result.write_summary(folder / "summary.json")
            exc.drawing = True  # type: ignore[union-attr]
        if run_so_far(exc) is None:
            exc.result = result  # type: ignore[union-attr]
        raise
    result.write_summary(folder / "summary.json")


def _drawn(result: Result, what: str, draw: Callable[..., Any], *args: Any) -> None:
    """``draw(*args)``; an error becomes a line of the run's diagnosis."""
    try:
        draw(*args)
    except Exception as exc:  # matplotlib on data it cannot lay out: keep the run
        result.notes.append(f"{what} could not be drawn ({type(exc).__name__}: {exc})")


def load_result(folder: str | FilePath) -> tuple[Scenario, Result]:
    """A written run read back: its scenario (scenario.json) and its result, rebuilt from
    trajectory.csv and summary.json (values as written: 10 significant digits)."""
    folder = FilePath(folder)
    files = {name: folder / name for name in ("scenario.json", "summary.json", "trajectory.csv")}
    for name, file in files.items():
        if not file.is_file():
            raise RunDirError(
                f"RUN_DIR: {str(folder)!r} has no {name}; give a folder that `pathfollow "
                "simulate` wrote"
            )
    try:
        record = json.loads(files["scenario.json"].read_text("utf-8"))
        summary = json.loads(files["summary.json"].read_text("utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RunDirError(f"RUN_DIR: {str(folder)!r} holds a damaged JSON file ({exc})") from None
    scenario = scenario_from_record(record)
    robot = scenario.build_robot()
    controller = scenario.build_controller(robot, scenario.build_path())
    columns = column_names(robot)
    with open(files["trajectory.csv"], newline="") as f:
        rows = list(csv.reader(f))
    if not rows or rows[0] != columns:
        raise RunDirError(
            f"RUN_DIR: {str(files['trajectory.csv'])!r} does not have the columns of its "
            "scenario's robot"
        )
    try:
        data = np.array(rows[1:], dtype=float).reshape(-1, len(columns))
    except ValueError:
        raise RunDirError(f"RUN_DIR: {str(files['trajectory.csv'])!r} has a damaged row") from None
    result = Result(
        name=scenario.name, columns=columns, data=data, robot=controller.robot,
        path=controller.path, config=controller.config, gains=controller.gains,
        limits=controller.limits,
        control_rate=summary["control_rate_hz"], duration=summary["duration_s"],
        termination=summary["termination"],
        base_yaw_total_variation=summary["base_yaw_total_variation"],
        step_seconds=np.zeros(0), settle_s=summary["settle_s"], wall_s=summary["wall_s"],
        continuous=summary["continuous_control"],
        sensing_exact=scenario.build_sensing().exact, engine=scenario.values["plant"]["engine"],
        hard_limits=controller.hard_limits, limit_names=controller.limit_names,
        disturbance=scenario.build_disturbance() if scenario.build_disturbance().active else None,
        obstacles=controller.obstacles, obstacle_data=controller.obstacle_data,
    )  # fmt: skip
    return scenario, result


def export_bag(
    folder: str | FilePath, force: bool = False, progress: Callable[[float], None] | None = None
) -> FilePath:
    """Write ``folder``/bag for a written run; returns the bag's folder."""
    from .bag import require_bag_support, write_bag

    require_bag_support()
    _, result = load_result(folder)
    target = FilePath(folder) / BAG
    with run_directory(target, force, made=False, key="export") as stage:
        write_bag(result, stage, progress)
    return target
