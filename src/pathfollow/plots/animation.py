"""An animation of a run's top view (GIF, rendered offscreen with matplotlib and Pillow)."""

from __future__ import annotations

from pathlib import Path as FilePath

import numpy as np

from ..sim.result import Result
from .drawing import arm_in_world, draw_obstacles, footprint, obstacle_outline, pyplot


def animate_top_view(result: Result, file: str | FilePath, frame_every: float = 1.0,
                     fps: int = 15, dpi: int = 70) -> int:  # fmt: skip
    """Write the base, the arm and the end-effector trace moving over the path, one frame
    every ``frame_every`` simulated seconds; returns the number of frames."""
    plt = pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    path = result.path
    t = result.t
    frames = np.unique(np.searchsorted(t, np.arange(0.0, t[-1] + 1e-9, frame_every)))
    frames = frames.clip(0, len(t) - 1)
    pts = path.point(np.linspace(*path.lam_range, 600))
    y = result.true_output()
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.plot(pts[:, 0], pts[:, 1], color="0.15", lw=2)
    span = np.vstack((pts[:, :2], np.c_[result["base_x"], result["base_y"]]))
    pad = 0.6
    ax.set_xlim(span[:, 0].min() - pad, span[:, 0].max() + pad)
    ax.set_ylim(span[:, 1].min() - pad, span[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    (trace,) = ax.plot([], [], color="tab:red", lw=1.2)
    (body,) = ax.plot([], [], color="tab:blue", lw=1.2)
    (arm,) = ax.plot([], [], color="tab:blue", lw=2.0)
    title = ax.set_title("")
    obstacles = draw_obstacles(ax, result, label=False)
    moving = [(patch, o) for patch, o in zip(obstacles, result.obstacles, strict=True)
              if any(o.velocity)]  # fmt: skip

    def draw(k: int):
        for patch, obstacle in moving:
            patch.set_xy(obstacle_outline(obstacle, float(t[k])))
        trace.set_data(y[: k + 1, 0], y[: k + 1, 1])
        fp = footprint(result, k)
        body.set_data(fp[:, 0], fp[:, 1])
        links = arm_in_world(result, k)
        arm.set_data(links[:, 0], links[:, 1])
        title.set_text(f"{result.name}: t = {t[k]:5.1f} s, η1 = {result['eta1'][k]:5.2f} m")
        return trace, body, arm, title

    anim = FuncAnimation(fig, draw, frames=list(frames), blit=False)
    anim.save(str(file), writer=PillowWriter(fps=fps), dpi=dpi)
    plt.close(fig)
    return len(frames)
