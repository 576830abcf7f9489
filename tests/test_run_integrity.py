"""Runs that are never silently wrong and never lost: simulated time is the clock's, η1 is
continuous across a closed path's seam, the final state is always logged, a run that stops
early keeps its folder (exit 3), a signal leaves nothing behind, ``--force`` replaces only
a previous run."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pathfollow import Path as SplinePath
from pathfollow.robot import RobotState
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario
from pathfollow.sim import simulate

PATHFOLLOW = str(Path(sys.executable).parent / "pathfollow")


def run(name, *overrides):
    return run_scenario(load_scenario(name, list(overrides)))


def cli(*args, cwd=None):
    return subprocess.run([PATHFOLLOW, *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)  # fmt: skip


# ------------------------------------------------------------------ simulated time


@pytest.mark.parametrize("timestep", [0.0007, 0.0003, 0.0005, 0.001, 0.0009, 0.00045])
def test_mujoco_advances_exactly_the_held_period_whatever_its_timestep(timestep):
    from pathfollow.sim.mujoco_plant import MujocoPlant, PlantConfig

    robot = load_scenario("experiment-90-mujoco").build_robot()
    plant = MujocoPlant(robot, PlantConfig(timestep=timestep))
    plant.reset(RobotState(np.radians([90.0, 45.0, -80.0, 0.0]), np.zeros(4), np.zeros(3)))
    start = plant.data.time
    for _ in range(7):
        plant.advance(1e-3, np.zeros(4), np.array([0.1, 0.0]), np.zeros(0))
    assert plant.data.time - start == pytest.approx(7e-3, abs=1e-12)
    assert plant.model.opt.timestep <= timestep * (1 + 1e-12)


def test_a_mujoco_timestep_that_does_not_divide_the_period_changes_nothing_that_matters():
    """Before: 0.7 ms steps held a 1 ms period for 0.7 ms, η1 ended at 0.197 m for 0.299 m
    and the cross-track error was 67.9 mm instead of 6.1 mm."""
    default = run("experiment-90-mujoco", "duration=3.0").summary()
    odd = run("experiment-90-mujoco", "duration=3.0", "plant.timestep=0.0007").summary()
    assert odd["simulated_s"] == default["simulated_s"] == pytest.approx(3.0)
    assert odd["eta1_final"] == pytest.approx(default["eta1_final"], rel=0.01)
    assert odd["cross_track_max_ss"] < 1.5 * default["cross_track_max_ss"]


def test_the_final_state_is_logged_whatever_the_log_rate():
    result = run("example1", "duration=1.0", "log_rate=0.5")
    np.testing.assert_allclose(result.t, [0.0, 1.0])
    assert result.summary()["simulated_s"] == pytest.approx(1.0)
    result = run("example1", "duration=0.3", "log_rate=4.0")  # not a multiple of its period
    np.testing.assert_allclose(result.t, [0.0, 0.25, 0.3])


# ------------------------------------------------------------------ the seam


def test_a_start_just_before_the_seam_has_a_slightly_negative_eta():
    """Before: η1 started at 7.89 m (one lap) and the summary said 1.03 laps after 0.3 m."""
    result = run("example1", "duration=3.0", "initial.ee_xy=[1.7, -0.12]")
    eta = result["eta1"]
    length = result.path.length
    assert -0.3 < eta[0] < 0.0
    assert np.abs(np.diff(eta)).max() < 0.01  # continuous through the seam
    assert eta[-1] > 0.0  # and it was crossed
    s = result.summary()
    assert s["laps"] == pytest.approx((eta[-1] - eta[0]) / length)
    assert 0.0 < s["laps"] < 0.1


def test_position_mode_takes_the_short_way_round_forward():
    """Before: with target_eta = 1.0 the robot drove 6.9 m backwards round the loop."""
    result = run("example1", "duration=25.0", "initial.ee_xy=[1.7, -0.12]",
                 "controller.target_eta=1.0")  # fmt: skip
    eta = result["eta1"]
    assert eta.min() > eta[0] - 0.02  # never backwards
    assert eta[-1] == pytest.approx(1.0, abs=2e-3)


def test_position_mode_takes_the_short_way_round_backward():
    """A target 1.5 m behind on a 8 m loop is reached backwards, not 6.5 m forwards."""
    length = load_scenario("example1").build_path().length
    result = run("example1", "duration=40.0", f"controller.target_eta={length - 1.5}")
    eta = result["eta1"]
    assert eta.max() < eta[0] + 0.05  # never forwards (beyond the approach)
    assert eta[-1] == pytest.approx(-1.5, abs=3e-3)  # the same place as length − 1.5


def test_the_closest_point_of_a_dense_loop_is_continuous_at_the_seam():
    t = np.linspace(0.0, 2.0 * np.pi, 2001)
    pts = np.c_[1.5 * np.cos(t), np.sin(t), 0.65 + 0.05 * np.sin(3 * t)]
    pts[-1] = pts[0]
    path = SplinePath.from_waypoints(pts, closed=True)
    before = path.point(-0.01)  # 1 cm before the seam
    after = path.point(0.01)
    assert path.project(before) == pytest.approx(-0.01, abs=1e-6)
    assert path.project(after) == pytest.approx(0.01, abs=1e-6)
    zero = np.zeros(3)
    assert path.chart(before, zero).eta1 == pytest.approx(-0.01, abs=1e-6)


# ------------------------------------------------------------------ runs that stop early


def test_a_divergence_before_the_second_row_still_leaves_its_folder(tmp_path):
    """A waist started at 1e12 rad/s (1e200 is refused now, past any number a setting takes):
    the state is not finite at the second period, before the log's second row."""
    out = tmp_path / "run"
    proc = cli("simulate", "example1", "--out", str(out), "--quiet", "--set", "duration=1",
               "--set", "initial.dq=[1e12, 0, 0, 0]")  # fmt: skip
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr
    text = (out / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text  # strict JSON, whatever diverged
    summary = json.loads(text)
    assert summary["termination"].startswith("state not finite at t = 0.002 s")
    assert summary["simulated_s"] == 0.0 and summary["laps"] == 0.0
    assert (out / "trajectory.csv").read_text().splitlines()[0].startswith("t,")
    assert "stopped early" in proc.stdout


def test_a_speed_the_robot_cannot_make_is_slowed_to_on_the_path_not_run_away(tmp_path):
    """η2ref = 1e9 m/s on the paper robot (its ideal base unbounded). Before the speed governor
    (docs/limits.md) the state ran away while staying finite and the run ended "diverged" at
    0.01 s; now the limits slow the output on its path, and the run says by how much.
    (A run that does run away still ends as diverged: the test below.)"""
    out = tmp_path / "run"
    proc = cli("simulate", "example1", "--out", str(out), "--quiet", "--set", "duration=2",
               "--set", "controller.speed=1e9")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    text = (out / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    summary = json.loads(text)
    assert summary["termination"] == "completed"
    assert summary["cross_track_max_ss"] <= 1e-3
    assert all(summary[k] == 0.0 for k in ("joint_limit_violation_max",
                                           "joint_velocity_violation_max",
                                           "input_violation_max"))  # fmt: skip
    assert summary["speed_limited_fraction"] == 1.0
    slowed = [line for line in summary["diagnosis"] if line.startswith("a limit slowed")]
    assert slowed and "m/s on average, of the 1e+09 m/s asked" in slowed[0]


def _example1_on_a_plant_where(event, at: int):
    """example1 for 2 s on the nominal plant, ``event(plant, X)`` called with the plant's own
    state after its ``at``-th hold (it may change X, or raise)."""
    from pathfollow.sim.plant import NominalPlant

    scenario = load_scenario("example1", ["duration=2.0"])
    robot = scenario.build_robot()
    controller = scenario.build_controller(robot, scenario.build_path())

    class Plant(NominalPlant):
        calls = 0

        def advance(self, dt, u_m, gamma_b, gamma_s):
            X = super().advance(dt, u_m, gamma_b, gamma_s)
            self.calls += 1
            if self.calls == at:
                event(self, X)
            return X

    return simulate(controller, scenario.initial_state(robot, controller), 2.0,
                    plant=Plant(robot))  # fmt: skip


def test_an_output_that_runs_off_its_path_while_finite_ends_the_run_as_diverged():
    """The plant's base is carried 1 km away at t = 0.5 s (finite, but no following gets
    there): the run stops at the next logged row, which it keeps, and says how far."""

    def carry(plant, X):
        X[plant.layout.base.start] += 1000.0

    result = _example1_on_a_plant_where(carry, at=500)
    assert result.termination.startswith("diverged at t = 0.500 s (the output 1e+03 m")
    assert result.t[-1] == pytest.approx(0.5)
    assert np.linalg.norm(result.block("xi1")[-1]) > 999.0
    assert result.summary()["diagnosis"][0].startswith("stopped early: diverged")


def test_an_error_of_many_lines_ends_the_run_with_its_first_line():
    """numba's typing errors run to 90 lines; the termination (and the CLI's line) keeps one."""

    def fail(plant, X):
        raise RuntimeError("Failed in nopython mode pipeline\n" + "detail\n" * 90)

    result = _example1_on_a_plant_where(fail, at=501)
    assert result.termination == ("stopped by an error at t = 0.500 s (RuntimeError: Failed in "
                                  "nopython mode pipeline)")  # fmt: skip


def test_an_error_inside_the_loop_ends_the_run_with_its_log_and_reason():
    """Whatever goes wrong after the run started (here the plant raises at t = 0.5 s),
    what was logged is kept and the termination says why."""

    def pull(plant, X):
        raise RuntimeError("encoder cable pulled")

    result = _example1_on_a_plant_where(pull, at=501)
    assert result.termination.startswith("stopped by an error at t = 0.500 s (RuntimeError")
    assert result.t[-1] == pytest.approx(0.5)
    assert result.summary()["diagnosis"][0].startswith("stopped early")


# ------------------------------------------------------------------ signals and --force


@pytest.mark.parametrize(
    "sig,code,word,times",
    [(signal.SIGTERM, 143, "terminated", 1), (signal.SIGINT, 130, "interrupted", 1),
     (signal.SIGINT, 130, "interrupted", 3)],
    ids=["SIGTERM", "SIGINT", "SIGINT-thrice"],
)  # fmt: skip
def test_a_signal_mid_run_leaves_the_log_so_far(tmp_path, sig, code, word, times):
    """A run stopped from outside keeps what it logged: its summary says when it stopped,
    trajectory.csv holds every row up to there; the figures, which take long, are left out.
    Further signals while the log is written are only kept (they cut it short before: a
    Ctrl-C left nothing of a run of any length)."""
    run = tmp_path / "run"
    proc = subprocess.Popen(
        [PATHFOLLOW, "simulate", "example1", "--out", str(run), "--quiet",
         "--set", "duration=600", "--set", "log_rate=10"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not any(tmp_path.iterdir()) and time.monotonic() < deadline:  # the run has started
        time.sleep(0.05)
    time.sleep(3.0)
    for _ in range(times):  # an impatient user presses Ctrl-C again
        proc.send_signal(sig)
        time.sleep(0.002)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"pathfollow: {word} at t = ") and f"wrote {run}/" in last, err
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no hidden staging folder
    summary = json.loads((run / "summary.json").read_text())
    assert summary["termination"].startswith(f"{word} at t = "), summary["termination"]
    stopped_at = float(summary["termination"].split("t = ")[1].split(" s")[0])
    assert 0.0 < stopped_at < 600.0
    t = np.loadtxt(run / "trajectory.csv", delimiter=",", skiprows=1, usecols=0, ndmin=1)
    assert len(t) > 1 and t[-1] <= stopped_at < t[-1] + 0.1 + 1e-9, (t[-1], stopped_at)
    assert np.allclose(np.diff(t), 0.1)  # every row up to there, none torn
    assert (run / "scenario.json").is_file() and not list(run.glob("*.png"))
    assert f"{word} at t = " in out  # the run's report, as for a run that stopped early


def test_a_demo_stopped_mid_run_keeps_the_scenarios_so_far(tmp_path):
    """`pathfollow demo` stopped by Ctrl-C as soon as its first scenario is done, whatever it
    is doing then (drawing that scenario's figures, building the next, running it): each
    scenario it finished, as written, and the one it was in, its log; none after it, no
    comparison figure, no staging folder left. (It waited a fixed 4 s before, and on a busy
    machine the signal came before the first run's loop: nothing to keep, and the test
    failed; a signal while a finished scenario's figures were drawn lost every scenario.)"""
    from pathfollow.cli import DEMO_SCENARIOS

    demo = tmp_path / "demo"
    proc = subprocess.Popen([PATHFOLLOW, "demo", "--out", str(demo), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path)  # fmt: skip
    deadline = time.monotonic() + 300
    first = DEMO_SCENARIOS[0]
    while not list(tmp_path.glob(f".demo.*/{first}")) and time.monotonic() < deadline:
        time.sleep(0.02)  # until the first scenario is done (its folder made)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert f"wrote {demo}/" in err.strip().splitlines()[-1], err
    assert [p.name for p in tmp_path.iterdir()] == ["demo"]  # no hidden staging folder
    written = [name for name in DEMO_SCENARIOS if (demo / name).is_dir()]
    assert written == list(DEMO_SCENARIOS[: len(written)]) and written, written
    summaries = [json.loads((demo / n / "summary.json").read_text()) for n in written]
    for name, summary in zip(written[:-1], summaries[:-1], strict=True):
        assert summary["termination"] == "completed", summary["termination"]
        assert (demo / name / "top_view.png").is_file()
    last = summaries[-1]
    notes = "\n".join(last["diagnosis"])
    assert (last["termination"].startswith("interrupted at t = ")
            or "interrupted while the figures" in notes
            or (last["termination"] == "completed" and len(written) > 1)), last  # fmt: skip
    for name in written:
        assert (demo / name / "trajectory.csv").is_file()
    assert not (demo / "path-vs-trajectory.png").exists()


def test_a_signal_while_the_figures_are_drawn_keeps_the_whole_log(tmp_path, monkeypatch):
    """Ctrl-C after the run, while its figures are drawn: the log (summary.json,
    trajectory.csv, scenario.json) is all there and says so; the signal is raised again with
    the run and where it was written, and the command line says what it kept. Before, the
    staging folder went with the signal: a run that had finished left nothing."""
    import pathfollow.plots.run_figures as run_figures
    from pathfollow import cli
    from pathfollow.errors import run_so_far
    from pathfollow.run import write_run

    def drawing(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(run_figures, "write_figures", drawing)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt) as stopped:
        write_run(load_scenario("example1", ["duration=1.0"]), out)
    assert stopped.value.written == out and stopped.value.drawing
    assert run_so_far(stopped.value).termination == "completed"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["termination"] == "completed" and summary["simulated_s"] == 1.0
    assert any("interrupted while the figures" in line for line in summary["diagnosis"])
    rows = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1, usecols=0)
    assert rows[-1] == pytest.approx(1.0)
    assert (out / "scenario.json").is_file() and not list(out.glob("*.png"))
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    again = tmp_path / "again"
    code = cli.main(["simulate", "example1", "--set", "duration=1.0", "--out", str(again),
                     "--quiet"])  # fmt: skip
    assert code == 130 and (again / "summary.json").is_file()


def test_a_run_stopped_from_outside_raises_again_with_the_run_so_far():
    """The library's side: simulate (and run_scenario) re-raise Ctrl-C with the run so far
    as the exception's ``result``; a signal before the run starts carries none."""
    from pathfollow.errors import Terminated, run_so_far

    scenario = load_scenario("example1", ["duration=2", "log_rate=100"])

    def stop_halfway(fraction: float) -> None:
        if fraction >= 0.5:
            raise Terminated

    with pytest.raises(Terminated) as stopped:
        run_scenario(scenario, stop_halfway)
    result = run_so_far(stopped.value)
    assert result.termination.startswith("terminated at t = 1.0")
    assert 0.99 <= result.t[-1] <= 1.01 and len(result.t) == round(100 * result.t[-1]) + 1
    assert result.summary()["simulated_s"] == pytest.approx(result.t[-1])
    assert result.wall_s > 0.0 and result.settle_s == scenario.top("settle_s")
    assert run_so_far(KeyboardInterrupt()) is None


def test_force_replaces_a_previous_run_and_an_old_one_without_marker(tmp_path):
    out = tmp_path / "run"
    args = ("simulate", "example1", "--out", str(out), "--quiet", "--set", "duration=0.5")
    assert cli(*args).returncode == 0
    assert (out / ".pathfollow-run").is_file()
    assert cli(*args, "--force").returncode == 0
    (out / ".pathfollow-run").unlink()  # a run written before the marker existed
    assert cli(*args, "--force").returncode == 0
    assert (out / "summary.json").is_file()
    (out / "my-notes.txt").write_text("mine")  # now it holds a user's file: never deleted
    proc = cli(*args, "--force")
    assert proc.returncode == 2 and "is not a pathfollow run" in proc.stderr
    assert (out / "my-notes.txt").read_text() == "mine" and (out / "summary.json").is_file()


def test_a_signal_that_native_code_swallowed_is_raised_at_the_next_report(monkeypatch):
    """A signal landing while numba compiles (a ctypes callback, which swallows exceptions)
    must still end the run: it is kept and raised at the next progress report."""
    from pathfollow import cli

    monkeypatch.setattr(cli, "_PENDING", [])
    try:
        cli._on_signal(signal.SIGTERM, None)
    except BaseException:  # swallowed, as the callback does
        pass
    report = cli._progress("run", quiet=True)
    with pytest.raises(cli.Terminated):
        report(0.5)


def test_a_run_that_stops_at_its_first_row_still_has_a_summary():
    """With sensing the true speed is a rate of the logged true η1, which one row does not
    have: the summary used to end in an IndexError from numpy's gradient (a MuJoCo start far
    outside the joints' stops did this); now the run's own figures and its reason stand."""
    from pathfollow.sim.plant import NominalPlant

    scenario = load_scenario("experiment-90-mujoco", ["duration=1.0", "plant.engine='model'"])
    robot = scenario.build_robot()
    controller = scenario.build_controller(robot, scenario.build_path())
    _, sensing = scenario.build_plant(robot)

    class Plant(NominalPlant):
        def advance(self, dt, u_m, gamma_b, gamma_s):
            X = super().advance(dt, u_m, gamma_b, gamma_s)
            X[:] = np.nan
            return X

    result = simulate(controller, scenario.initial_state(robot, controller), 1.0,
                      plant=Plant(robot), sensing=sensing,
                      estimation=scenario.build_estimation())  # fmt: skip
    assert len(result.t) == 1 and not result.truth_is_logged
    summary = result.summary()
    assert summary["termination"].startswith("state not finite at t = 0.001 s")


def test_a_run_with_no_row_at_all_still_writes_its_folder(tmp_path):
    """A plant whose state is not finite from its reset: the first step is refused, the log
    has no row, and the folder still holds a strict-JSON summary that says why."""
    from pathfollow.run import write_result
    from pathfollow.sim.plant import NominalPlant

    scenario = load_scenario("example1", ["duration=1.0"])
    robot = scenario.build_robot()
    controller = scenario.build_controller(robot, scenario.build_path())

    class Plant(NominalPlant):
        def reset(self, state):
            return np.full_like(super().reset(state), np.nan)

    result = simulate(controller, scenario.initial_state(robot, controller), 1.0,
                      plant=Plant(robot))  # fmt: skip
    assert len(result.t) == 0
    write_result(result, scenario, tmp_path, figures=False)
    text = (tmp_path / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text)["termination"].startswith("state not finite at t = 0.000 s")
