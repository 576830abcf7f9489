"""Figures of a run, after the paper's: top view with base snapshots (Figs. 4, 7, 10), 3-D
view (Fig. 6), joint positions (Fig. 8) and virtual outputs (Fig. 9)."""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import Any

import numpy as np

from ..sim.metrics import iso9283_summary
from ..sim.result import Result
from .drawing import arm_in_world, draw_obstacles, draw_obstacles_3d, footprint, pyplot

LAP_COLORS = ["tab:blue", "tab:purple", "tab:orange", "tab:green"]


def _snapshots(result: Result, interval: float) -> np.ndarray:
    t = result.t
    interval = max(interval, t[-1] / len(t))  # never more marks than logged rows
    marks = np.arange(0.0, t[-1] + 1e-9, interval)
    return np.unique(np.searchsorted(t, marks).clip(0, len(t) - 1))


def _lap_index(result: Result, k: int) -> int:
    path = result.path
    return max(int(result["eta1"][k] // path.length), 0) if path.closed else 0


def top_view(result: Result, interval: float = 2.0) -> Any:
    """Path, end-effector trace and base snapshots every ``interval`` s, coloured by lap."""
    plt = pyplot()
    path = result.path
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    lam = np.linspace(*path.lam_range, 800)
    pts = path.point(lam)
    ax.plot(pts[:, 0], pts[:, 1], color="0.15", lw=2.2, label="path", zorder=3)
    y = result.true_output()
    ax.plot(y[:, 0], y[:, 1], color="tab:red", lw=1.0, label="end-effector", zorder=4)
    if not result.truth_is_logged:
        seen = result.block("y")
        ax.plot(seen[:, 0], seen[:, 1], color="tab:green", lw=0.8, ls="--", zorder=4,
                label="end-effector, as measured")  # fmt: skip
    ax.plot(result["base_x"], result["base_y"], color="0.55", lw=0.8, ls="--", label="base origin")
    draw_obstacles(ax, result)
    for k in _snapshots(result, interval):
        color = LAP_COLORS[_lap_index(result, k) % len(LAP_COLORS)]
        fp = footprint(result, k)
        ax.fill(fp[:, 0], fp[:, 1], color=color, alpha=0.08)
        ax.plot(fp[:, 0], fp[:, 1], color=color, lw=0.8)
        x, yb, th = result["base_x"][k], result["base_y"][k], result["base_theta"][k]
        length = result.robot.base.footprint[0]
        ax.plot([x, x + 0.5 * length * np.cos(th)], [yb, yb + 0.5 * length * np.sin(th)],
                color=color, lw=1.2)  # fmt: skip
        arm = arm_in_world(result, k)
        ax.plot(arm[:, 0], arm[:, 1], color=color, lw=1.6, alpha=0.9)
        ax.plot(arm[-1, 0], arm[-1, 1], "o", color=color, ms=3)
    laps = {_lap_index(result, k) for k in range(len(result.t))}
    for lap in sorted(laps):
        ax.plot([], [], color=LAP_COLORS[lap % len(LAP_COLORS)], label=f"base, lap {lap + 1}")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{result.name}: top view, base every {interval:g} s", fontsize=10)
    fig.tight_layout()
    return fig


def view_3d(result: Result, interval: float = 4.0) -> Any:
    """Path and end-effector in 3-D, with the arm drawn at snapshots."""
    plt = pyplot()
    path = result.path
    fig = plt.figure(figsize=(8, 6.5))
    ax: Any = fig.add_subplot(projection="3d")
    lam = np.linspace(*path.lam_range, 800)
    pts = path.point(lam)
    z = pts[:, 2] if path.dim == 3 else np.zeros(len(pts))
    ax.plot(pts[:, 0], pts[:, 1], z, color="0.15", lw=2.0, label="path")
    y = result.true_output()
    yz = y[:, 2] if y.shape[1] >= 3 else np.zeros(len(y))
    ax.plot(y[:, 0], y[:, 1], yz, color="tab:red", lw=1.0, label="end-effector")
    ax.plot(result["base_x"], result["base_y"], 0 * result["base_x"], color="0.55", lw=0.8,
            ls="--", label="base origin")  # fmt: skip
    draw_obstacles_3d(ax, result)
    for k in _snapshots(result, interval):
        color = LAP_COLORS[_lap_index(result, k) % len(LAP_COLORS)]
        arm = arm_in_world(result, k)
        ax.plot(arm[:, 0], arm[:, 1], arm[:, 2], color=color, lw=1.5, alpha=0.8)
        fp = footprint(result, k)
        ax.plot(fp[:, 0], fp[:, 1], np.zeros(len(fp)), color=color, lw=0.6, alpha=0.6)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    span = np.ptp(np.vstack((pts[:, :2], np.c_[result["base_x"], result["base_y"]])), axis=0)
    height = max(float(np.max(yz)), 0.5)
    # each side at least a tenth of the largest: a vertical stroke above a fixed base has no
    # y extent, and matplotlib divided by it (a RuntimeWarning on stderr)
    span = np.maximum(span, 0.1 * max(float(span.max()), height))
    ax.set_box_aspect((span[0], span[1], height))
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"{result.name}: 3-D view, arm every {interval:g} s", fontsize=10)
    fig.tight_layout()
    return fig


def joints(result: Result) -> Any:
    """Joint positions over time [°], with the preferred intervals and the joint limits."""
    plt = pyplot()
    robot, limits = result.robot, result.limits
    q = result.block("q")
    t = result.t
    fig, axes = plt.subplots(robot.n, 1, figsize=(8, 1.9 * robot.n + 0.6), sharex=True)
    for i, ax in enumerate(np.atleast_1d(axes)):
        linear = robot.arm.prismatic[i]
        scale, unit = (1.0, "m") if linear else (180.0 / np.pi, "°")
        ax.axhspan(scale * limits.q_min[i], scale * limits.q_max[i], color="tab:green",
                   alpha=0.15, label="preferred interval")  # fmt: skip
        for lim in (robot.arm.lower[i], robot.arm.upper[i]):
            if np.isfinite(lim):  # (a continuous joint has no limits)
                ax.axhline(scale * lim, color="tab:red", ls=":", lw=1)
        ax.plot(t, scale * q[:, i], color="tab:blue", lw=1.2)
        ax.set_ylabel(f"{robot.arm.joint_names[i]} [{unit}]", fontsize=8)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(loc="upper right", fontsize=8)
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    fig.suptitle(f"{result.name}: joint positions (limits dotted)", fontsize=10)
    fig.tight_layout()
    return fig


def virtual_outputs(result: Result) -> Any:
    """η1, η2 (with its reference), ξ1 [mm] and ξ2 [mm/s] over time, as the controller
    measured them; with [sensing], also the true end-effector's ‖ξ1‖."""
    plt = pyplot()
    t = result.t
    fig, axes = plt.subplots(4, 1, figsize=(8, 8.5), sharex=True)
    axes[0].plot(t, result["eta1"], color="tab:blue")
    axes[0].set_ylabel("η1 [m]")
    path = result.path
    if path.closed:
        for lap in range(1, int(result["eta1"].max() // path.length) + 1):
            axes[0].axhline(lap * path.length, color="0.6", ls=":", lw=1)
    axes[1].plot(t, result["eta2"], color="tab:blue", label="η2")
    if not result.truth_is_logged:
        true_eta2 = result.true_speed_error() + result["eta2_ref"]
        axes[1].plot(t, true_eta2, color="tab:red", lw=0.8, label="η2 of the true end-effector")
    axes[1].plot(t, result["eta2_ref"], color="k", ls="--", lw=1, label="η2 ref")
    axes[1].set_ylabel("η2 [m/s]")
    axes[1].legend(fontsize=8)
    xi1, xi2 = result.block("xi1") * 1e3, result.block("xi2") * 1e3
    for j in range(xi1.shape[1]):
        axes[2].plot(t, xi1[:, j], label=f"ξ1^{j + 1}")
        axes[3].plot(t, xi2[:, j], label=f"ξ2^{j + 1}")
    if not result.truth_is_logged:
        axes[2].plot(t, result.true_cross_track() * 1e3, color="k", lw=0.8,
                     label="‖ξ1‖ of the true end-effector")  # fmt: skip
    axes[2].set_ylabel("ξ1 [mm]")
    axes[3].set_ylabel("ξ2 [mm/s]")
    settle = result.steady_start()
    for ax in axes[2:]:
        ax.axvline(settle, color="0.5", ls=":", lw=1)
        ax.legend(fontsize=8)
        ax.set_yscale("symlog", linthresh=1.0)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{result.name}: virtual outputs (steady state from the dotted line)",
                 fontsize=10)  # fmt: skip
    fig.tight_layout()
    return fig


def iso9283_figure(result: Result) -> Any:
    """ISO 9283 path characteristics (None when they do not apply): the attained paths of
    the laps after settling, their barycentre and the command, seen from above, and along
    η1 the barycentre's distance from the command (path accuracy) and l̄ + 3 S_l (path
    repeatability) [mm]."""
    st = result.iso9283_stations()
    if st is None:
        return None
    plt = pyplot()
    fig, (top, along) = plt.subplots(2, 1, figsize=(8, 8.5),
                                     gridspec_kw={"height_ratios": [3, 2]})  # fmt: skip
    for i, lap in enumerate(st.attained):
        top.plot(lap[:, 0], lap[:, 1], lw=0.8, alpha=0.8, label=f"attained, cycle {i + 1}")
    top.plot(st.centre[:, 0], st.centre[:, 1], color="k", lw=1.2, ls="--", label="barycentre")
    top.plot(st.command[:, 0], st.command[:, 1], color="0.5", lw=2.5, alpha=0.4, zorder=0,
             label="command (the path)")  # fmt: skip
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.legend(fontsize=8)
    top.grid(alpha=0.3)
    iso = iso9283_summary(result) or {}
    along.plot(
        st.eta, 1e3 * st.accuracy, label=f"accuracy ‖G − C‖ (AT_p {1e3 * iso['AT_p']:.3g} mm)"
    )
    along.plot(st.eta, 1e3 * st.repeatability,
               label=f"repeatability l̄ + 3 S_l (RT_p {1e3 * iso['RT_p']:.3g} mm)")  # fmt: skip
    along.set_xlabel("η1 of the station [m]")
    along.set_ylabel("[mm]")
    along.legend(fontsize=8)
    along.grid(alpha=0.3)
    top.set_title("attained paths after settling (their deviations, in mm, below)", fontsize=9)
    fig.suptitle(f"{result.name}: ISO 9283 path characteristics over {iso['cycles']} cycles\n"
                 f"AV {iso['AV']:.3g} %, RV {iso['RV']:.3g} %, FV {iso['FV']:.3g} % of the "
                 "commanded speed; simulated runs, no certification", fontsize=9)  # fmt: skip
    fig.tight_layout()
    return fig


def write_figures(result: Result, folder: FilePath, snapshot_interval: float) -> list[str]:
    """Write the four figures into ``folder``: top view (paper Figs. 4, 7, 10), 3-D view
    (Fig. 6), joints (Fig. 8), virtual outputs (Fig. 9), and iso9283.png when the ISO 9283
    characteristics apply; returns the file names."""
    plt = pyplot()
    figs = {
        "top_view.png": top_view(result, snapshot_interval),
        "view_3d.png": view_3d(result, 2.0 * snapshot_interval),
        "joints.png": joints(result),
        "virtual_outputs.png": virtual_outputs(result),
    }
    iso = iso9283_figure(result)
    if iso is not None:
        figs["iso9283.png"] = iso
    for name, fig in figs.items():
        fig.savefig(folder / name, dpi=110)
        plt.close(fig)
    return list(figs)
