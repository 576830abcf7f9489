"""The command line: ``pathfollow demo``, ``pathfollow scenarios``, ``pathfollow simulate``.

Bad input prints one line naming the field, the value and what would be valid, and exits
with code 2; no traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from .errors import PathfollowError
from .rundir import run_directory


def _demo(args: argparse.Namespace) -> int:
    from .path import Path
    from .plots import path_figure

    t = np.linspace(0.0, 2.0 * np.pi, 13)
    pts = np.c_[2.0 * np.cos(t), 1.5 * np.sin(t), 0.4 + 0.2 * np.sin(2.0 * t)]
    pts[-1] = pts[0]
    path = Path.from_waypoints(pts, closed=True)
    with run_directory(args.out, args.force) as stage:
        path_figure(path).savefig(stage / "path.png", dpi=110)
    print(f"wrote {args.out}/path.png")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pathfollow", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="run the main demonstration and write its figures")
    demo.add_argument("--out", default="runs/demo", help="output directory")
    demo.add_argument("--force", action="store_true", help="replace --out if it exists")
    demo.set_defaults(run=_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args))
    except PathfollowError as exc:
        print(f"pathfollow: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
