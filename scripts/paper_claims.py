"""The numbers behind docs/paper-reproduction.md: every claim of Example 1 and Sec. 5,
measured on the built-in runs (nominal and MuJoCo) and on the set-ups tried for the claim
that does not reproduce. Run: ``.venv/bin/python scripts/paper_claims.py`` (about 2 min)."""

from __future__ import annotations

import numpy as np

from pathfollow.reproduction import (
    base_side,
    heading_turns,
    reversals,
    speed_at_curvature,
)
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario

RUNS = {
    "example1": ("example1", []),
    "example1-undamped": ("example1-undamped", []),
    "experiment-90": ("experiment-90", []),
    "experiment-160": ("experiment-160", []),
    "experiment-90-mujoco": ("experiment-90-mujoco", []),
    "experiment-160-mujoco": ("experiment-160-mujoco", []),
    "experiment-90, started facing backwards on the path": (
        "experiment-90", ["initial.ee_xy=[1.5, 0.0]", "initial.heading_deg=-90.0"]),
    "experiment-90, shoulder and elbow held to ±5°": (
        "experiment-90", ["controller.joint_intervals_deg.shoulder=[40.0, 50.0]",
                          "controller.joint_intervals_deg.elbow=[-85.0, -75.0]"]),
    "experiment-90, base weights 0.01 / 1.0": (
        "experiment-90", ["controller.W=[20.0, 20.0, 20.0, 20.0, 0.01, 0.01]"]),
    "experiment-90, arm root 0.4 m behind the axle": (
        "experiment-90", ["robot.mount=[-0.4, 0.0, 0.38, 0.0]"]),
    "experiment-90, ρ = −1": ("experiment-90", ["controller.rho=-1.0"]),
    "experiment-90-narrow (ends of radius 0.17 m)": ("experiment-90-narrow", []),
}  # fmt: skip


def main() -> None:
    for label, (name, overrides) in RUNS.items():
        result = run_scenario(load_scenario(name, overrides))
        s = result.summary()
        settled = result.t >= result.steady_start()
        waist = np.degrees(result["q_1"][settled])
        side = base_side(result)[settled]
        high, low, corr = speed_at_curvature(result, settled)
        back = reversals(result, after_s=0.5)
        print(f"## {label}")
        print(
            f"  {s['termination']}; {s['laps']:.2f} laps; cross-track max after "
            f"{s['steady_start'] if 'steady_start' in s else s['settle_s']:g} s "
            f"{1e3 * s['cross_track_max_ss']:.2f} mm; speed error rms "
            f"{1e3 * s['speed_error_rms_ss']:.2f} mm/s"
        )
        print(
            f"  waist after settling: {waist.mean():.2f}° (from {waist.min():.2f} to "
            f"{waist.max():.2f})"
        )
        print(
            f"  base left of the path in {100 * np.mean(side > 0):.0f} % of the settled run, "
            f"mean offset {side.mean():+.2f} m"
        )
        print(
            f"  base speed: {high:.3f} m/s where the path is most curved, {low:.3f} m/s where "
            f"least (correlation {corr:+.2f})"
        )
        print(
            f"  heading turned {heading_turns(result):+.2f} turns; yaw total variation "
            f"{s['base_yaw_total_variation']:.1f} rad"
        )
        if not back:
            print("  never drives backwards after 0.5 s")
        for r in back:
            print(
                f"  drives backwards in lap {r.lap} from t = {r.start_s:.1f} s at "
                f"({r.start_xy[0]:+.2f}, {r.start_xy[1]:+.2f}) m to t = {r.end_s:.1f} s at "
                f"({r.end_xy[0]:+.2f}, {r.end_xy[1]:+.2f}) m"
            )


if __name__ == "__main__":
    main()
