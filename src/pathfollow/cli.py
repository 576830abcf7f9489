"""The command line: ``pathfollow scenarios``, ``simulate``, ``demo``, ``sweep``, ``export``.

Bad input prints one line naming the field, the value and what would be valid, and exits
with code 2; no traceback.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path as FilePath
from typing import NoReturn

from .errors import STOPS, PathfollowError, Terminated, run_so_far, stopped_how

DEMO_SCENARIOS = ("experiment-90", "experiment-160", "example1", "example1-undamped",
                  "experiment-90-mujoco", "experiment-160-mujoco", "experiment-90-held",
                  "experiment-90-held-trajectory")  # fmt: skip
#: drawn side by side into the demo's path-vs-trajectory.png
DEMO_COMPARED = ("experiment-90-held", "experiment-90-held-trajectory")
DEMO_ANIMATED = ("experiment-90-mujoco",)  # animation.gif too


def _progress(
    label: str, quiet: bool, total: float = 100.0, unit: str = "%", what: str = "run"
) -> Callable[[float], None]:
    """A progress bar (tqdm) with the rate and the time left on a terminal (``total`` in
    ``unit``: the simulated seconds of a run, say); elsewhere (a CI log, a pipe) one line
    when the work is done; nothing with ``--quiet``. The callback takes the fraction done,
    and raises a signal that arrived where it could not be raised (see :func:`_on_signal`)."""
    shown = _shown_progress(label, quiet, total, unit, what)

    def report(fraction: float) -> None:
        _raise_pending()
        if shown is not None:
            shown(fraction)

    return report


def _shown_progress(
    label: str, quiet: bool, total: float, unit: str, what: str
) -> Callable[[float], None] | None:
    if quiet:
        return None
    if not sys.stderr.isatty():
        start = time.perf_counter()

        def line(fraction: float) -> None:
            if fraction >= 1.0:
                print(f"{label}: {what} done in {time.perf_counter() - start:.1f} s",
                      file=sys.stderr, flush=True)  # fmt: skip

        return line
    from tqdm import tqdm

    bar = tqdm(total=total, desc=label, unit=unit, file=sys.stderr, leave=False,
               dynamic_ncols=True, bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/"
               "{total:.0f} " + unit + " [{elapsed}<{remaining}, {rate_fmt}]")  # fmt: skip

    def show(fraction: float) -> None:
        bar.update(fraction * total - bar.n)
        if fraction >= 1.0:
            bar.close()

    return show


def _done(progress: Callable[[float], None] | None) -> None:
    if progress is not None:
        progress(1.0)


def _scenarios(args: argparse.Namespace) -> int:
    from .scenarios import builtin_names, load_scenario

    for name in builtin_names():
        print(f"{name:<22} {load_scenario(name).top('description')}")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from .run import write_run
    from .scenarios import load_scenario

    scenario = load_scenario(args.scenario, args.set)
    progress = _progress(scenario.name, args.quiet, scenario.top("duration"), "s")
    try:
        result = write_run(scenario, args.out, args.force, progress, animation=args.animate,
                           bag=args.bag)  # fmt: skip
    except STOPS as exc:  # stopped mid-run: what it wrote, if it did
        if getattr(exc, "written", None) is not None:
            _report(run_so_far(exc), args.out)
        raise
    _done(progress)
    _report(result, args.out)
    return EXIT_COMPLETED if result.termination == "completed" else EXIT_STOPPED_EARLY


TRACKER = "controller.reference='trajectory'"


def _compile(args: argparse.Namespace) -> int:
    """Compile (or load from numba's cache) every kernel a run uses: a held and a continuous
    run of example1 for a few steps, the limits' QP (compiled otherwise the first time a
    limit binds), the obstacles' terms (the first time a run has obstacles), and the law's
    variants with the trajectory tracker's branch or the obstacles' check (control_law
    compiles only what a controller uses). The kernels' types do not depend on the robot,
    the base or the output dimension, so this serves every scenario. The chart and the frame
    called from Python (a run's metrics and figures call them on the log's rows), a path with
    the rotation-minimizing frame (its normals are transported by a kernel), and with MuJoCo
    installed a few steps of experiment-90-mujoco for the estimator's and the MuJoCo period's
    kernels (and a few with a push, which steps MuJoCo from Python), complete the set.

    What it compiles is cached beside the sources (numba stamps it with the sources' content
    hash, not their time), so it survives being packed: ``make wheel`` ships it in the wheel,
    and the first run after installing that wheel compiles nothing (on a CPU of the same kind:
    numba keys its cache by the CPU's name and features)."""
    import importlib.util
    import time as clock

    import numpy as np

    from .run import run_scenario
    from .scenarios import load_scenario

    start = clock.perf_counter()
    for extra in ([], ["continuous_control=true"]):
        run_scenario(load_scenario("example1", ["duration=0.01", "log_rate=100", *extra]))
    for name, extra in (("experiment-90-pillar", []), ("example1", [TRACKER]),
                        ("experiment-90-pillar", [TRACKER])):  # fmt: skip
        run_scenario(load_scenario(name, ["duration=0.002", "log_rate=100", *extra]))
    scenario = load_scenario("example1")
    controller = scenario.build_controller(scenario.build_robot(), scenario.build_path())
    n, ds = controller.robot.n, controller.robot.base.delta_s
    controller.limited_kernel(np.zeros(n), np.zeros(n), np.zeros(ds), 1e-3)
    controller.obstacle_kernel(np.zeros(n), np.zeros(n), np.zeros(3), np.zeros(ds), 1e-3)
    for frame in ("frenet", "rotation-minimizing"):  # the chart and the frame from Python, as
        # a run's metrics and figures call them; the transported frame's construction
        path = load_scenario("experiment-90", [f"path.frame='{frame}'"]).build_path()
        path.chart(path.point(0.0) + 0.01, np.zeros(path.dim))
        path.frame(0.0)
    if importlib.util.find_spec("mujoco") is not None:  # (with a push: MuJoCo stepped from
        # Python, its base loop compiled on its own)
        run_scenario(load_scenario("experiment-90-mujoco", ["duration=0.01", "log_rate=100"]))
        run_scenario(load_scenario("experiment-90-mujoco", [
            "duration=0.01", "log_rate=100", "disturbance.push=[0.0, 0.0, 1.0]",
            "disturbance.push_interval=[0.0, 0.002]"]))  # fmt: skip
    if not args.quiet:
        print(f"pathfollow: kernels compiled and cached in {clock.perf_counter() - start:.1f} s")
    return EXIT_COMPLETED


def _compile_notice(quiet: bool) -> None:
    """On a terminal, one line before the first kernel compiles (a first run)."""
    if quiet or not sys.stderr.isatty():
        return
    from .compiled import NOTICES

    def notice(name: str) -> None:
        if not told:
            print("pathfollow: compiling the controller for this machine, once (about 40 s; "
                  "`pathfollow compile` does it ahead)", file=sys.stderr, flush=True)  # fmt: skip
            told.append(name)

    told: list[str] = []
    NOTICES.append(notice)


def _demo(args: argparse.Namespace) -> int:
    from .run import run_scenario, write_result
    from .rundir import run_directory
    from .scenarios import load_scenario

    scenarios = [load_scenario(name) for name in DEMO_SCENARIOS]
    stopped = 0
    compared = {}
    signal_: BaseException | None = None  # Ctrl-C or SIGTERM: the scenarios so far are kept
    with run_directory(args.out, args.force) as stage:
        for scenario in scenarios:
            progress = _progress(scenario.name, args.quiet, scenario.top("duration"), "s")
            try:
                result = run_scenario(scenario, progress)
            except STOPS as exc:
                signal_ = exc
                if run_so_far(exc) is None:  # between two scenarios
                    if not any(stage.iterdir()):
                        raise
                    break
                result = run_so_far(exc)
            else:
                _done(progress)
            if scenario.name in DEMO_COMPARED:
                compared[scenario.name] = result
            folder = stage / scenario.name
            folder.mkdir()
            try:
                drawn = signal_ is None  # (a run stopped mid-way: its log alone)
                write_result(result, scenario, folder, figures=drawn,
                             animation=drawn and scenario.name in DEMO_ANIMATED)  # fmt: skip
            except STOPS as exc:  # while drawing: its log is written, and kept
                signal_ = exc
            _report(result, FilePath(args.out) / scenario.name)
            stopped += result.termination != "completed"
            if signal_ is not None:
                break
        if signal_ is None and len(compared) == len(DEMO_COMPARED):
            from .plots.comparison import comparison_figure

            try:
                comparison_figure([compared[name] for name in DEMO_COMPARED],
                                  stage / "path-vs-trajectory.png")  # fmt: skip
            except STOPS as exc:  # the scenarios are written: keep them
                signal_ = exc
                exc.drawing = True  # type: ignore[union-attr]
                (stage / "path-vs-trajectory.png").unlink(missing_ok=True)
    if signal_ is not None:
        signal_.written = args.out  # type: ignore[attr-defined]
        raise signal_
    print(f"figures: {args.out}/<scenario>/top_view.png, view_3d.png, joints.png, "
          f"virtual_outputs.png; {args.out}/{DEMO_ANIMATED[0]}/animation.gif; "
          f"{args.out}/path-vs-trajectory.png")  # fmt: skip
    return EXIT_STOPPED_EARLY if stopped else EXIT_COMPLETED


def _export(args: argparse.Namespace) -> int:
    from .run import export_bag

    progress = _progress(f"{args.run_dir}: bag", args.quiet, what="export")
    folder = export_bag(args.run_dir, args.force, progress)
    _done(progress)
    print(f"wrote {folder}/ (rosbag2, MCAP; docs/bags.md says how to open it)")
    return EXIT_COMPLETED


def _sweep(args: argparse.Namespace) -> int:
    import os

    from .campaign import plan
    from .campaign.figures import attraction_map, write_sweep_figures
    from .campaign.runner import ISO_FIELDS, SUMMARY_FIELDS, require_ray, run_sweep
    from .scenarios import load_scenario

    require_ray()
    numeric = [f for f in SUMMARY_FIELDS if f not in ("scenario", "termination", "left_tube",
                                                       "speed_ref")]  # fmt: skip
    numeric += [f"iso9283_{f}" for f in ISO_FIELDS] + ["start_cross_track", "wall_s"]
    if args.color not in numeric:
        raise PathfollowError(f"--color: got {args.color!r}; valid are {', '.join(numeric)}")
    workers = (os.cpu_count() or 1) if args.workers is None else args.workers
    if workers < 1:
        raise PathfollowError(f"--workers: got {workers}; expected at least 1")
    if args.samples < 1:
        raise PathfollowError(f"--samples: got {args.samples}; expected at least 1")
    grid = [plan.parse_grid(g) for g in args.grid]
    random = [plan.parse_random(r) for r in args.random]
    if args.preset == "attraction":
        if grid or random:
            raise PathfollowError("--preset attraction: draws its own starts; drop --grid/--random")
        if not args.max_distance > 0:
            raise PathfollowError(f"--max-distance: got {args.max_distance}; expected > 0 [m]")
        specs = plan.attraction_plan(args.scenario, args.set, args.samples, args.seed,
                                     args.max_distance)  # fmt: skip
    else:
        if not grid and not random:
            raise PathfollowError("sweep: give --grid KEY=V1,V2,... or --random KEY=LO:HI "
                                  "(or --preset attraction)")  # fmt: skip
        specs = plan.grid_plan(grid, random, args.samples, args.seed)
    plan.validate(args.scenario, args.set, specs)
    out = FilePath(args.out)
    if out.exists() and not out.is_dir():
        raise PathfollowError(f"--out: {args.out!r} exists and is not a directory")
    bar = _sweep_progress(len(specs), args.quiet)
    outcome = run_sweep(args.scenario, args.set, specs, out, workers, args.address,
                        args.keep_runs, bar)  # fmt: skip
    figures = []
    try:
        bar(-1, 0, 0)
        if outcome.rows:
            if args.preset == "attraction":
                path = load_scenario(args.scenario, args.set).build_path()
                figures.append(attraction_map(outcome.rows, path, out))
            else:
                swept = [k for k, _ in grid], [k for k, _, _ in random]
                figures = write_sweep_figures(outcome.rows, *swept, args.color, out)
    except STOPS as exc:  # every run is in: only the figures are cut short
        exc.written = out  # type: ignore[union-attr]
        kept = f"all {outcome.total} runs in results.csv and results.parquet, not every figure"
        exc.kept = kept  # type: ignore[union-attr]
        raise
    converged = sum(bool(r.get("converged")) for r in outcome.rows)
    failed = sum(r.get("exit_class") != "completed" for r in outcome.rows)
    print(f"sweep: {outcome.total} runs ({outcome.resumed} kept from before, {outcome.ran} run "
          f"now in {outcome.wall_s:.1f} s on {workers} workers); {failed} did not complete; "
          f"{converged} converged; wrote {out}/results.parquet, results.csv"
          + "".join(f", {f}" for f in figures))  # fmt: skip
    return EXIT_COMPLETED


def _sweep_progress(total: int, quiet: bool) -> Callable[[int, int, int], None]:
    """runs done / failed / left with the time left (tqdm) on a terminal; one line a run in
    a log; nothing with --quiet. Called with done = -1 at the end. Each call first raises a
    signal that arrived where it could not be raised (Ray's native wait swallowed it, and a
    quiet sweep ran every run before seeing it: see :func:`_on_signal`)."""
    shown = _shown_sweep_progress(total, quiet)

    def report(done: int, failed: int, left: int) -> None:
        _raise_pending()
        if shown is not None:
            shown(done, failed, left)

    return report


def _shown_sweep_progress(total: int, quiet: bool) -> Callable[[int, int, int], None] | None:
    if quiet:
        return None
    if not sys.stderr.isatty():

        def line(done: int, failed: int, left: int) -> None:
            if done >= 0:
                print(f"sweep: {done} done, {failed} failed, {left} left", file=sys.stderr,
                      flush=True)  # fmt: skip

        return line
    from tqdm import tqdm

    bar = tqdm(total=total, desc="sweep", unit="run", file=sys.stderr, leave=False)

    def show(done: int, failed: int, left: int) -> None:
        if done < 0:
            bar.close()
            return
        bar.set_postfix_str(f"failed {failed}, left {left}")
        bar.update(done - bar.n)

    return show


def _travelled(result, s: dict) -> str:
    """How far the output went: laps of a closed path, metres along an open one (which has
    no laps: summary.json's ``laps`` is 0 there), of its length."""
    if result.path.closed:
        return f"{round(s['laps'], 2) + 0.0:.2f} laps"
    if s["eta1_final"] is None or s["eta1_initial"] is None:
        return f"0.00 m of the path's {s['path_length']:.2f} m"
    along = round(s["eta1_final"] - s["eta1_initial"], 2) + 0.0
    return f"{along:.2f} m of the path's {s['path_length']:.2f} m"


def _report(result, out) -> None:
    s = result.summary()

    def mm(value: float | None) -> str:
        return "n/a" if value is None else f"{1e3 * value:.3f}"

    print(
        f"{s['scenario']}: {s['termination']}; after {s['settle_s']:g} s cross-track max "
        f"{mm(s['cross_track_max_ss'])} mm, speed error rms {mm(s['speed_error_rms_ss'])} mm/s;"
        f" {_travelled(result, s)}; {s['simulated_s']:g} of {s['duration_s']:g} s"
        " simulated;"
        f" wrote {out}/"
    )
    if not result.truth_is_logged and s["estimate_error_max_ss"] is not None:
        print(
            f"  {s['scenario']}: as the controller measured it: cross-track max "
            f"{mm(s['cross_track_max_ss_measured'])} mm; its estimate of the end-effector was "
            f"off by up to {mm(s['estimate_error_max_ss'])} mm (sensing; the plant against "
            "the model)"
        )
    for line in s["diagnosis"]:
        print(f"  {s['scenario']}: {line}")


class _Parser(argparse.ArgumentParser):
    """argparse with the project's one-line errors (exit 2): what was wrong, and where the
    options are listed, instead of the usage block before it."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (`{self.prog} --help` lists the options)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pathfollow", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("scenarios", help="list the built-in scenarios").set_defaults(run=_scenarios)
    sim = sub.add_parser("simulate", help="run one scenario and write its run directory")
    sim.add_argument("scenario", help="a built-in name (see `pathfollow scenarios`) or a file")
    sim.add_argument("--out", required=True, help="run directory to write")
    sim.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key, dotted for tables: controller.rho=-5",
    )
    sim.add_argument("--force", action="store_true", help="replace --out if it exists")
    sim.add_argument("--quiet", action="store_true", help="no progress")
    sim.add_argument(
        "--animate",
        action="store_true",
        help="also write animation.gif, the top view moving (a frame per second)",
    )
    sim.add_argument(
        "--bag",
        action="store_true",
        help="also write bag/, a ROS 2 bag (MCAP) of the run (needs pathfollow[bag])",
    )
    sim.set_defaults(run=_simulate)
    demo = sub.add_parser("demo", help="run the paper's four scenarios and write their figures")
    demo.add_argument("--out", default="runs/demo", help="output directory")
    demo.add_argument("--force", action="store_true", help="replace --out if it exists")
    demo.add_argument("--quiet", action="store_true", help="no progress")
    demo.set_defaults(run=_demo)
    sweep = sub.add_parser("sweep", help="run a scenario over a grid or random samples, on Ray")
    sweep.add_argument("scenario", help="a built-in name or a file")
    sweep.add_argument("--out", required=True, help="folder of results.parquet/.csv, figures")
    sweep.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="a key and its values (TOML); every combination runs",
    )
    sweep.add_argument(
        "--random",
        action="append",
        default=[],
        metavar="KEY=LO:HI",
        help="a key drawn uniformly in [LO, HI], --samples times per grid cell",
    )
    sweep.add_argument("--samples", type=int, default=1, help="random draws (or starts)")
    sweep.add_argument("--seed", type=int, default=0, help="seed of the draws")
    sweep.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a key fixed for every run, as in simulate",
    )
    sweep.add_argument(
        "--workers", type=int, default=None, help="local Ray processes (default: the cores)"
    )
    sweep.add_argument(
        "--address",
        default=None,
        help="join a running Ray cluster, e.g. "
        "auto or HOST:6379 (ray start --head on the head node)",
    )
    sweep.add_argument(
        "--keep-runs", action="store_true", help="also keep every run's folder under OUT/runs/"
    )
    sweep.add_argument(
        "--color", default="cross_track_max_ss", help="the summary figure that colours the figures"
    )
    sweep.add_argument(
        "--preset",
        choices=("attraction",),
        default=None,
        help="attraction: random starts around the path, which converge",
    )
    sweep.add_argument(
        "--max-distance",
        type=float,
        default=0.5,
        help="attraction: farthest start from the path [m]",
    )
    sweep.add_argument("--quiet", action="store_true", help="no progress")
    sweep.set_defaults(run=_sweep)  # fmt: skip
    export = sub.add_parser("export", help="write RUN_DIR/bag, a ROS 2 bag of a written run")
    export.add_argument("run_dir", metavar="RUN_DIR", help="a folder `pathfollow simulate` wrote")
    export.add_argument("--force", action="store_true", help="replace RUN_DIR/bag if it exists")
    export.add_argument("--quiet", action="store_true", help="no progress")
    export.set_defaults(run=_export)
    warm = sub.add_parser("compile", help="compile the kernels once, ahead of a first run")
    warm.add_argument("--quiet", action="store_true", help="no message")
    warm.set_defaults(run=_compile)
    return parser


#: exit codes (docs/scenarios.md)
EXIT_COMPLETED, EXIT_BAD_INPUT, EXIT_STOPPED_EARLY = 0, 2, 3
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, as a shell reports a reader that left


_PENDING: list[int] = []  # signals received


def _on_signal(signum: int, frame: object) -> None:
    """Raise the signal's exception where Python is (KeyboardInterrupt, or
    :class:`~pathfollow.errors.Terminated` for SIGTERM), once: a second signal, while the run
    stopped by the first writes its log, is only kept. A signal that lands in native code
    which swallows exceptions (numba compiling through a ctypes callback, on a first run) is
    kept, and raised again at the next progress report or seen by :func:`main`."""
    _PENDING.append(signum)
    if len(_PENDING) == 1:
        _raise_pending()


def _raise_pending() -> None:
    if _PENDING:
        raise KeyboardInterrupt if _PENDING[0] == signal.SIGINT else Terminated


def _ignore_signals() -> None:
    """Once the run is abandoned, a second Ctrl-C must not cut the last line short."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    _compile_notice(getattr(args, "quiet", False))
    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)
    try:
        try:
            return int(args.run(args))
        except Exception as error:
            try:
                _raise_pending()  # an error that a swallowed signal left behind is the signal
            except STOPS as stop:  # ... and what the error says was kept, the signal keeps
                for name in ("written", "kept"):
                    if hasattr(error, name):
                        setattr(stop, name, getattr(error, name))
                raise stop from None
            raise
    except PathfollowError as exc:
        print(f"pathfollow: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except STOPS as exc:
        _ignore_signals()
        word = stopped_how(exc)
        written = getattr(exc, "written", None)
        if written is None:
            print(f"pathfollow: {word}; nothing written", file=sys.stderr)
        elif hasattr(exc, "kept"):  # a sweep: the rows so far
            print(f"pathfollow: {word}; wrote {written}/: {exc.kept}", file=sys.stderr)
        else:
            result = run_so_far(exc)
            if getattr(exc, "drawing", False):
                print(f"pathfollow: {word} while the figures were drawn; wrote {written}/: the "
                      "run's whole log (summary.json, trajectory.csv), not every figure",
                      file=sys.stderr)  # fmt: skip
            else:
                stopped_here = result is not None and result.termination.startswith(word)
                when = result.termination.removeprefix(word) if stopped_here else ""
                print(f"pathfollow: {word}{when}; wrote {written}/: the run's log so far "
                      "(summary.json, trajectory.csv), no figures", file=sys.stderr)  # fmt: skip
        return EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader left (`pathfollow scenarios | head -3`): no traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # (the exit's flush)
        return EXIT_BROKEN_PIPE


if __name__ == "__main__":
    sys.exit(main())
