"""The command line: ``pathfollow scenarios``, ``simulate``, ``demo`` and ``export``.

Bad input prints one line naming the field, the value and what would be valid, and exits
with code 2; no traceback.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path as FilePath

from .errors import PathfollowError

DEMO_SCENARIOS = ("experiment-90", "experiment-160", "example1", "example1-undamped",
                  "experiment-90-mujoco", "experiment-160-mujoco")  # fmt: skip
DEMO_ANIMATED = ("experiment-90-mujoco",)  # animation.gif too


def _progress(
    label: str, quiet: bool, total: float = 100.0, unit: str = "%", what: str = "run"
) -> Callable[[float], None] | None:
    """A progress bar (tqdm) with the rate and the time left on a terminal (``total`` in
    ``unit``: the simulated seconds of a run, say); elsewhere (a CI log, a pipe) one line
    when the work is done; nothing with ``--quiet``. The callback takes the fraction done."""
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
    result = write_run(scenario, args.out, args.force, progress, animation=args.animate,
                       bag=args.bag)  # fmt: skip
    _done(progress)
    _report(result, args.out)
    return EXIT_COMPLETED if result.termination == "completed" else EXIT_STOPPED_EARLY


def _demo(args: argparse.Namespace) -> int:
    from .run import run_scenario, write_result
    from .rundir import run_directory
    from .scenarios import load_scenario

    scenarios = [load_scenario(name) for name in DEMO_SCENARIOS]
    stopped = 0
    with run_directory(args.out, args.force) as stage:
        for scenario in scenarios:
            progress = _progress(scenario.name, args.quiet, scenario.top("duration"), "s")
            result = run_scenario(scenario, progress)
            _done(progress)
            folder = stage / scenario.name
            folder.mkdir()
            write_result(result, scenario, folder,
                         animation=scenario.name in DEMO_ANIMATED)  # fmt: skip
            _report(result, FilePath(args.out) / scenario.name)
            stopped += result.termination != "completed"
    print(f"figures: {args.out}/<scenario>/top_view.png, view_3d.png, joints.png, "
          f"virtual_outputs.png; {args.out}/{DEMO_ANIMATED[0]}/animation.gif")  # fmt: skip
    return EXIT_STOPPED_EARLY if stopped else EXIT_COMPLETED


def _export(args: argparse.Namespace) -> int:
    from .run import export_bag

    progress = _progress(f"{args.run_dir}: bag", args.quiet, what="export")
    folder = export_bag(args.run_dir, args.force, progress)
    _done(progress)
    print(f"wrote {folder}/ (rosbag2, MCAP; docs/bags.md says how to open it)")
    return EXIT_COMPLETED


def _report(result, out) -> None:
    s = result.summary()

    def mm(value: float | None) -> str:
        return "n/a" if value is None else f"{1e3 * value:.3f}"

    print(
        f"{s['scenario']}: {s['termination']}; after {s['settle_s']:g} s cross-track max "
        f"{mm(s['cross_track_max_ss'])} mm, speed error rms {mm(s['speed_error_rms_ss'])} mm/s;"
        f" {s['laps']:.2f} laps; {s['simulated_s']:g} of {s['duration_s']:g} s simulated;"
        f" wrote {out}/"
    )
    if not result.sensing_exact and s["estimate_error_max_ss"] is not None:
        print(
            f"  {s['scenario']}: as the controller measured it: cross-track max "
            f"{mm(s['cross_track_max_ss_measured'])} mm; its estimate of the end-effector was "
            f"off by up to {mm(s['estimate_error_max_ss'])} mm (odometry, encoders, latency)"
        )
    for line in s["diagnosis"]:
        print(f"  {s['scenario']}: {line}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pathfollow", description=__doc__.splitlines()[0])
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
    export = sub.add_parser("export", help="write RUN_DIR/bag, a ROS 2 bag of a written run")
    export.add_argument("run_dir", metavar="RUN_DIR", help="a folder `pathfollow simulate` wrote")
    export.add_argument("--force", action="store_true", help="replace RUN_DIR/bag if it exists")
    export.add_argument("--quiet", action="store_true", help="no progress")
    export.set_defaults(run=_export)
    return parser


#: exit codes (docs/scenarios.md)
EXIT_COMPLETED, EXIT_BAD_INPUT, EXIT_STOPPED_EARLY = 0, 2, 3
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143


class Terminated(BaseException):
    """SIGTERM (e.g. from ``timeout``), raised like KeyboardInterrupt so that every
    half-written run directory is removed on the way out."""


def _on_signal(signum: int, frame: object) -> None:
    raise KeyboardInterrupt if signum == signal.SIGINT else Terminated


def _ignore_signals() -> None:
    """Once the run is abandoned, a second Ctrl-C must not cut the last line short."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)
    try:
        return int(args.run(args))
    except PathfollowError as exc:
        print(f"pathfollow: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        _ignore_signals()
        print("pathfollow: interrupted; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Terminated:
        _ignore_signals()
        print("pathfollow: terminated; nothing written", file=sys.stderr)
        return EXIT_TERMINATED


if __name__ == "__main__":
    sys.exit(main())
