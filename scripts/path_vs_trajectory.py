"""Path following against trajectory tracking on the paper's robot, the base held for 3 s
mid-path (the built-in scenarios experiment-90-held and experiment-90-held-trajectory): prints
each run's path_deviation_max and writes the README's figure.

    python scripts/path_vs_trajectory.py [--out docs/figures/path-vs-trajectory.png]
"""

from __future__ import annotations

import argparse

from pathfollow.plots.comparison import comparison_figure
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario

SCENARIOS = ("experiment-90-held", "experiment-90-held-trajectory")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/figures/path-vs-trajectory.png")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an override for both scenarios, as in pathfollow simulate",
    )
    args = parser.parse_args()
    results = [run_scenario(load_scenario(name, args.set)) for name in SCENARIOS]
    for result in results:
        s = result.summary()
        print(f"{result.name:32s} path_deviation_max {1e3 * s['path_deviation_max']:8.2f} mm   "
              f"η1 at the end {s['eta1_final']:.3f} m   {s['termination']}")  # fmt: skip
    first, second = (r.summary()["path_deviation_max"] for r in results)
    print(f"ratio {second / first:.1f}")
    comparison_figure(results, args.out)
    print(f"figure: {args.out}")


if __name__ == "__main__":
    main()
