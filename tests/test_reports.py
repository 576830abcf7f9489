"""What a run reports: a failing run says when and why; the animation of a run."""

import json
import math

import numpy as np
import pytest

from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario
from test_cli import cli


@pytest.mark.parametrize(
    "name,overrides,cause",
    [
        # the car-like Panda reaches its workspace edge on a tight loop (without hard limits:
        # with them it is held at the edge instead; without the base's carry, a car-like
        # base's default, which keeps the arm from stretching there and the run completed)
        (
            "panda-omni",
            [
                "robot.base='car-like'",
                "duration=20.0",
                "limits.enabled=false",
                "controller.carry_rate=0",
            ],
            "stopped early",
        ),
        # without the approach speed, from 0.25 m the real base's transient lays the chassis
        # on its side at 0.7 s (the engine's plant says so; the run used to go on until the
        # arm's inputs passed their limits and the physics blew up)
        (
            "experiment-160-mujoco",
            ["controller.approach_speed=0.0", "duration=5.0", "limits.enabled=false"],
            "the base tipped over at t = ",
        ),
    ],
    ids=["nominal", "mujoco"],
)
def test_a_run_that_fails_says_when_and_why_and_keeps_its_log(tmp_path, name, overrides, cause):
    out = tmp_path / "run"
    sets = [arg for key in overrides for arg in ("--set", key)]
    code, stdout, err = cli("simulate", name, "--out", str(out), "--quiet", *sets)
    assert code == 3, err  # stopped early: its own exit code, its folder written
    summary = json.loads((out / "summary.json").read_text())
    assert summary["termination"].startswith("state not finite at t = ")
    assert any("stopped early" in line for line in summary["diagnosis"])
    assert any(cause in line for line in summary["diagnosis"])
    assert "stopped early" in stdout
    rows = (out / "trajectory.csv").read_text().splitlines()
    failed_at = float(summary["termination"].split("t = ")[1].split(" s")[0])
    last = float(rows[-1].split(",")[0])  # everything logged until then
    assert len(rows) > 50 and failed_at - 0.02 <= last <= failed_at
    assert (out / "top_view.png").exists()


def test_animation_of_a_run(tmp_path):
    from PIL import Image

    out = tmp_path / "run"
    code, _, err = cli("simulate", "experiment-90", "--out", str(out), "--quiet", "--animate",
                       "--set", "duration=5.0")  # fmt: skip
    assert code == 0, err
    with Image.open(out / "animation.gif") as gif:
        assert gif.n_frames == 6  # one a second, both ends


def test_every_signal_says_what_it_is_and_its_unit():
    result = run_scenario(load_scenario("ur5-car", ["duration=0.05"]))
    described = {c: result.describe(c) for c in result.columns}  # every column, no KeyError
    assert described["xi1_1"][1] == "m" and "cross-track" in described["xi1_1"][0]
    assert described["eta2"][1] == "m/s" and described["t"] == ("time", "s")
    assert described["psi_1"][1] == "rad" and described["u_1"][1] == "N·m"
    assert result.label("xi2_1") == "xi2_1 [m/s]"
    with pytest.raises(KeyError, match="no signal 'nope'"):
        result.describe("nope")


def test_a_figure_that_cannot_be_drawn_does_not_lose_the_run(tmp_path, monkeypatch):
    from pathfollow.plots import run_figures
    from pathfollow.run import write_run

    def broken(*args, **kwargs):
        raise ValueError("cannot convert float NaN to integer")

    monkeypatch.setattr(run_figures, "write_figures", broken)
    out = tmp_path / "run"
    result = write_run(load_scenario("example1", ["duration=0.5"]), out)
    summary = json.loads((out / "summary.json").read_text())
    note = "the figures could not be drawn (ValueError: cannot convert float NaN to integer)"
    assert note in summary["diagnosis"] and note in result.summary()["diagnosis"]
    assert summary["termination"] == "completed"
    assert len((out / "trajectory.csv").read_text().splitlines()) == 52  # header, 0 … 0.5 s


def test_a_slowdown_of_a_few_instants_is_not_reported_as_zero_percent():
    result = run_scenario(load_scenario("example1", ["duration=2"]))
    slowed = result.columns.index("speed_limited")
    binding = result.columns.index("binding_limit")
    result.data[:, slowed] = 0.0
    result.data[3, slowed], result.data[3, binding] = 1.0, 0.0  # one logged instant
    rows = len(result.t)
    assert rows > 200  # so that one is less than half a percent
    line = next(d for d in result.diagnosis() if "slowed the output" in d)
    assert f"in {100 / rows:.2g} % (a few instants) of the logged instants" in line, line
    assert result.limit_names[0] in line
    result.data[3:60, slowed] = 1.0  # 57 of them: a share that rounds as it is
    line = next(d for d in result.diagnosis() if "slowed the output" in d)
    assert f"in {5700 / rows:.0f} % of the logged instants" in line, line


def test_a_diff_drive_base_that_waits_with_its_tool_on_the_axle_says_so():
    result = run_scenario(load_scenario("example1", ["duration=2"]))
    assert result.robot.base.kind == "diff-drive"
    col = {name: result.columns.index(name) for name in
           ("speed_limited", "binding_limit", "eta2", "sigma_min_base")}  # fmt: skip
    result.data[:, col["speed_limited"]] = 0.0
    result.data[-50:, col["speed_limited"]] = 1.0  # the output waits for the last 50 rows
    result.data[-50:, col["binding_limit"]] = 0.0
    result.data[-1, col["eta2"]] = 0.0
    result.data[-50:, col["sigma_min_base"]] = 3e-4  # (the gantry on its axle's figure)

    def line():
        return next(d for d in result.diagnosis() if "slowed the output" in d)

    assert "at the end the output waits on the path" in line()
    assert "σ_min of β's base columns 0.0003: the tool near the line of its axle" in line()
    assert "mount the arm ahead of the axle" in line()
    result.data[-50:-20, col["sigma_min_base"]] = 0.2  # most of the wait away from the axle
    assert "axle" not in line()


def test_a_run_that_breaks_before_reaching_its_path_names_the_approach_speed():
    # the paper robot, its base unbounded, 4.5 m off: the transversal law asks for 4.5 m at
    # once, the arm stretches into rank loss and the output runs away within 0.2 s
    far = ["initial.ee_xy=[6.0, 0.0]", "duration=2.0"]
    summary = run_scenario(load_scenario("example1", far)).summary()
    assert summary["termination"].startswith("diverged at t = ")
    line = summary["diagnosis"][1]  # right after how it stopped
    assert line.startswith("it stopped before its output came near its path: it started 4.5 m ")
    assert "controller.approach_speed = 0 (off)" in line
    # with an approach speed the same start closes in at that speed, and says so
    summary = run_scenario(
        load_scenario("example1", [*far, "controller.approach_speed=0.2"])
    ).summary()
    assert summary["termination"] == "completed"
    line = next(d for d in summary["diagnosis"] if "came near its path" in d)
    assert line.startswith("its output never came near its path: it started 4.5 m off it")
    assert line.endswith(
        "still closing in when the run ended (at controller.approach_speed = 0.2 m/s)"
    )


def test_a_run_whose_path_is_below_the_reach_says_it_never_came_near_and_waits_off_it():
    # TIAGo's loop 0.3 m under the floor: the chain's length reaches it, the limits do not
    # (its tool goes no lower than 0.044 m), so the run starts, and its output waits off it
    angle = [2 * math.pi * k / 12 for k in range(13)]
    low = [[round(1.5 * math.cos(a), 6), round(math.sin(a), 6), -0.3] for a in angle]
    result = run_scenario(load_scenario("tiago", [
        f"path.waypoints={low}", "duration=12.0", "limits.wait_out_of_reach=true",
    ]))  # fmt: skip
    summary = result.summary()
    assert summary["termination"] == "completed"
    near = next(d for d in summary["diagnosis"] if "never came near its path" in d)
    assert near.startswith("its output never came near its path: it started 0.925 m off it")
    slowed = next(d for d in summary["diagnosis"] if "slowed the output" in d)
    assert " m off its path at η1 = " in slowed and "waits on the path" not in slowed


def test_the_distance_from_an_open_path_counts_the_way_past_its_ends():
    """ξ1 is taken across the end's tangent, so an output on the tangent's extension behind
    an open path's start has ξ1 = 0 yet is off the path: the distance to the end point."""
    from pathfollow import Path
    from pathfollow.sim.metrics import off_path

    path = Path.from_waypoints([[0.0, 0.0, 0.5], [1.0, 0.0, 0.5]])
    y = np.array([[-0.3, 0.0, 0.5], [-0.3, 0.04, 0.5], [0.5, 0.02, 0.5], [1.2, 0.0, 0.5]])
    charts = [path.chart(v, np.zeros(3)) for v in y]
    lam = np.array([c.lam for c in charts])
    cross = np.array([np.linalg.norm(c.xi1) for c in charts])
    np.testing.assert_allclose(cross, [0.0, 0.04, 0.02, 0.0], atol=1e-9)  # ξ1 alone
    np.testing.assert_allclose(off_path(path, y, lam, cross), [0.3, 0.3 * np.hypot(1.0, 0.04 / 0.3),
                               0.02, 0.2], atol=1e-9)  # fmt: skip
    loop = Path.from_waypoints([[1, 0, 0.5], [0, 1, 0.5], [-1, 0, 0.5], [0, -1, 0.5], [1, 0, 0.5]],
                               closed=True)  # fmt: skip
    assert off_path(loop, y, lam, cross) is cross  # a loop has no end


def test_an_output_behind_an_open_paths_start_is_reported_off_it_until_it_is_on_it(tmp_path):
    """A fixed finger whose tool starts behind a short open path's start: the chart there is
    the start's tangent line (η1 < 0 says how far behind), so the controller brings it onto
    that line (ξ1 -> 0) and along it onto the path, braking onto its end. While it is on the
    line, ξ1 is 0 and the distance from the path is not: the summary's cross-track is that
    distance. (Before the line's chart, η1 stayed at 0 behind the start, the brake onto the
    14 mm path's end asked 7 mm/s, and at 8 s the tool was still 5 cm and more behind it.)"""
    from pathfollow.sim.metrics import off_path

    scenario = tmp_path / "finger.toml"
    scenario.write_text('name = "finger"\nduration = 8.0\n[robot]\narm = "finger_edu"\n'
                        'ee_frame = "finger_tip_link"\nbase = "fixed"\n[path]\n'
                        "waypoints = [[0, 0, 0], [0.01, 0.01, 0]]\n")  # fmt: skip
    result = run_scenario(load_scenario(str(scenario)))
    s = result.summary()
    eta1 = result["eta1"]
    assert eta1[0] < -0.1  # behind the start, by the line's arc length
    assert 0.005 < eta1[-1] < result.path.length  # on the path, braking onto its end
    xi = np.linalg.norm(result.block("xi1"), axis=1)
    start = result.path.point(result.path.lam_range[0])
    behind = np.linalg.norm(result.block("y_true") - start, axis=1)
    on_line = (xi < 1e-3) & (eta1 < -0.02)  # on the tangent line, 2 cm or more behind
    assert on_line.any()
    distance = off_path(result.path, result.block("y_true"), result["lam"], xi)
    np.testing.assert_allclose(distance[on_line], behind[on_line], rtol=1e-9)
    assert distance[on_line].min() > 0.02 > xi[on_line].max()
    ss = result.t >= s["settle_s"]
    assert s["cross_track_max_ss"] == pytest.approx(distance[ss].max(), rel=1e-6, abs=1e-9)
    assert distance[result.t >= 5.5].max() < 1e-4  # on the path from 5.5 s on


def test_a_vertical_stroke_above_a_fixed_base_is_drawn_without_a_warning():
    """Its path and base have no y extent: the 3-D view's box had a side of 0, and matplotlib
    divided by it (a RuntimeWarning on the run's stderr); a flat path's frame figure too."""
    import warnings

    from pathfollow.plots.path_figure import path_figure
    from pathfollow.plots.run_figures import view_3d

    stroke = "path.waypoints=[[0.45, 0, 0.25], [0.45, 0, 0.3], [0.45, 0, 0.35]]"
    scenario = load_scenario("panda-fixed", [stroke, "path.closed=false", "duration=0.5"])
    result = run_scenario(scenario)
    flat = load_scenario("panda-omni", []).build_path()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for figure in (view_3d(result), path_figure(flat)):
            figure.canvas.draw()
            aspect = figure.axes[0].get_box_aspect()
            assert np.all(np.isfinite(aspect)) and aspect.min() >= 0.09 * aspect.max()
