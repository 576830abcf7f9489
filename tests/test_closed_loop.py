"""Closed-loop claims of the paper, on the nominal plant: exact linearization, PF1, PF2, PF3."""

import itertools

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid
from scipy.linalg import expm

from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario


def run(name, *overrides):
    return run_scenario(load_scenario(name, list(overrides)))


def linear_deviation(result):
    """Largest distance of the logged ξ1 and η2 from the linear closed loops they must obey,
    relative to their largest values: ξ̈ + k2 ξ̇ + k1 ξ (+ k0 ∫ξ) = 0 and the PI loop on
    η2 − η2ref."""
    ctrl = result
    t = result.t
    xi, xi_dot = result.block("xi1"), result.block("xi2")
    # (∫ξ, ξ, ξ̇): with two poles k0 = 0 and ∫ξ does not act
    A = np.array(
        [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-ctrl.gains.k0, -ctrl.gains.k1, -ctrl.gains.k2]]
    )
    worst = 0.0
    for j in range(xi.shape[1]):
        x0 = np.array([0.0, xi[0, j], xi_dot[0, j]])
        model = np.array([expm(A * tk) @ x0 for tk in t])[:, 1]
        worst = max(worst, np.abs(xi[:, j] - model).max() / np.abs(xi[:, j]).max())
    err = result["speed_error"]
    P = np.array([[-ctrl.gains.kp, -ctrl.gains.ki], [1.0, 0.0]])  # (e, ∫e), constant reference
    model = np.array([expm(P * tk) @ np.array([err[0], 0.0]) for tk in t])[:, 0]
    return max(worst, np.abs(err - model).max() / np.abs(err).max())


@pytest.mark.parametrize("poles", ["[-4.0, -5.0]", "[-2.0, -4.0, -5.0]"], ids=["PD", "PID"])
def test_linearization_is_exact_with_continuous_control(poles):
    """ξ and η obey their linear closed loops to integration accuracy, from 0.25 m off the path,
    with or without integral action on ξ."""
    result = run("example1", "continuous_control=true", "duration=6.0", "log_rate=1000.0",
                 f"controller.transversal_poles={poles}")  # fmt: skip
    assert np.abs(result.block("xi1")[0]).max() > 0.2  # the transient is really far out
    assert linear_deviation(result) < 1e-6
    if result.gains.k0:
        np.testing.assert_allclose(result.block("xi_integral"),
                                   cumulative_trapezoid(result.block("xi1"), result.t, axis=0,
                                                        initial=0.0), atol=1e-6)  # fmt: skip


@pytest.mark.parametrize("approach", ["0.0", "0.1"], ids=["linear", "approach-speed"])
def test_integral_action_removes_the_steady_error_of_a_mass_error(approach):
    """The arm 20 % heavier than the model: the PD loop keeps an error, the PID does not, also
    when the approach speed clips the loop on the way in (the mismatch, about 1.5 m/s², is more than
    k2 × 0.1 m/s: ∫ξ must build while the output cannot close in)."""
    errors = []
    for poles in ("[-4.0, -5.0]", "[-2.0, -4.0, -5.0]"):
        result = run("experiment-90", "duration=40.0", "plant.mass_scale=1.2",
                     f"controller.transversal_poles={poles}",
                     f"controller.approach_speed={approach}")  # fmt: skip
        cross = result.true_cross_track()
        errors.append(cross[result.t > 30.0].max())
    assert errors[0] > 2e-3, errors  # the mismatch is felt
    assert errors[1] < 0.2 * errors[0], errors


def test_hold_error_shrinks_in_proportion_to_the_control_period():
    devs = []
    for rate in (250.0, 500.0, 1000.0):
        result = run("example1", f"control_rate={rate}", "duration=6.0", f"log_rate={rate}")
        devs.append(linear_deviation(result))
    for coarse, fine in itertools.pairwise(devs):
        assert 1.8 < coarse / fine < 2.3, devs  # first order in the period


def test_a_slow_control_rate_is_a_slower_loop_not_a_wrong_plant():
    # at 20 Hz the nominal plant integrates each 50 ms hold in 1 ms steps; in one RK4 step of
    # 50 ms (as it did) the plant's own error drove example1 off its path in 0.4 s
    result = run("example1", "control_rate=20", "log_rate=20", "duration=12.0")
    summary = result.summary()
    assert summary["termination"] == "completed"
    assert summary["cross_track_max_ss"] < 0.01  # the hold's error: 6.6 mm (0.04 at 1 kHz)


@pytest.fixture(scope="module")
def example1():
    return run("example1")


@pytest.fixture(scope="module")
def example1_undamped():
    return run("example1-undamped")


def test_example1_pf1_pf2_and_the_preferred_waist(example1):
    s = example1.summary()
    assert s["termination"] == "completed"
    assert s["cross_track_max_ss"] <= 1e-3
    assert s["speed_error_rms_ss"] <= 1e-3
    assert s["joint_limit_violation_max"] == 0.0
    ss = example1.t >= s["settle_s"]
    waist = np.degrees(example1["q_1"][ss])
    assert np.abs(waist - 10.0).max() < 2.0


def test_example1_undamped_keeps_pf1_pf2_but_the_base_orbits(example1, example1_undamped):
    s0, s1 = example1.summary(), example1_undamped.summary()
    assert s1["termination"] == "completed"
    assert s1["cross_track_max_ss"] <= 1e-3
    assert s1["speed_error_rms_ss"] <= 1e-3
    assert s1["base_yaw_total_variation"] >= 3.0 * s0["base_yaw_total_variation"]


def test_pf3_internal_dynamics_stay_bounded_with_damping(example1):
    """ρ < 0: the base stays near the end-effector and its velocity inputs stay bounded."""
    y = example1.block("y")
    base = np.c_[example1["base_x"], example1["base_y"]]
    assert np.linalg.norm(y[:, :2] - base, axis=1).max() < 1.2
    late = example1.t > 0.5 * example1.t[-1]
    assert np.abs(example1.block("gamma")[late]).max() < 0.5


def _lateral_side(result):
    """Signed planar distance of the base origin from the path (left of the path positive)."""
    path = result.path
    out = []
    for x, y, lam in zip(result["base_x"], result["base_y"], result["lam"], strict=True):
        point, tangent = path.point(lam)[:2], path.point(lam, 1)[:2]
        left = np.array([-tangent[1], tangent[0]]) / np.linalg.norm(tangent)
        out.append(left @ (np.array([x, y]) - point))
    return np.array(out)


@pytest.mark.parametrize("name,preferred", [("experiment-90", 90.0), ("experiment-160", 160.0)])
def test_experiments_settle_at_the_preferred_waist_angle(name, preferred):
    result = run(name, "duration=60.0")
    s = result.summary()
    assert s["cross_track_max_ss"] <= 1e-3 and s["speed_error_rms_ss"] <= 1e-3
    assert s["joint_limit_violation_max"] == 0.0
    ss = result.t >= s["settle_s"]
    assert np.abs(np.degrees(result["q_1"][ss]) - preferred).max() < 5.0
    if preferred == 160.0:
        # the arm reaches to the vehicle's left, so the base keeps to the right of the path
        assert np.all(_lateral_side(result)[ss] < -0.3)


def test_experiments_take_different_routes():
    a, b = run("experiment-90", "duration=40.0"), run("experiment-160", "duration=40.0")
    ss = a.t > 10.0
    gap = np.hypot(a["base_x"] - b["base_x"], a["base_y"] - b["base_y"])[ss]
    assert gap.mean() > 0.5


def test_speed_profile_is_tracked():
    profile = "[[0.0, 0.05], [10.0, 0.05], [20.0, 0.15], [30.0, 0.15]]"
    result = run("example1", f"controller.speed={profile}", "duration=30.0")
    ss = result.t > 5.0
    assert np.abs(result["speed_error"][ss]).max() < 1e-3
    assert result["eta2"][-1] == pytest.approx(0.15, abs=1e-3)


def test_position_mode_stops_at_the_target():
    result = run("example1", "controller.target_eta=1.2", "duration=40.0")
    assert result["eta1"][-1] == pytest.approx(1.2, abs=1e-3)
    assert abs(result["eta2"][-1]) < 1e-3
    assert result["eta1"].max() < 1.2 + 1e-3


def test_open_path_end_is_reached_gracefully():
    waypoints = "[[1.5, 0.0, 0.65], [1.3, 0.5, 0.7], [0.75, 0.87, 0.7], [0.0, 1.0, 0.65]]"
    result = run("example1", f"path.waypoints={waypoints}", "path.closed=false",
                 "duration=40.0")  # fmt: skip
    length = result.path.length
    assert result["eta1"][-1] == pytest.approx(length, abs=2e-3)
    assert result["eta1"].max() < length + 1e-3
    assert abs(result["eta2"][-1]) < 2e-3


@pytest.mark.parametrize(
    "waypoints,end",
    [("[[0.5, 0.0, 0.5], [1.0, 0.0, 0.5]]", [1.0, 0.0, 0.5]),
     ("[[1.0, 0.0, 0.5], [2.0, 0.0, 0.5]]", [2.0, 0.0, 0.5]),
     ("[[2.0, 0.0, 0.5], [1.0, 0.0, 0.5]]", [1.0, 0.0, 0.5])],
    ids=["past-the-end", "before-the-start", "before-a-reversed-start"],
)  # fmt: skip
def test_a_tool_off_an_open_paths_ends_comes_back_to_its_end(waypoints, end):
    """A Panda's tool starts at x = 1.45 m on the line of an open path: 0.45 m past its end,
    0.45 m before its start, 0.55 m before it with the line the other way round. It closes
    in along the line's continuation and stops at the end point. Before, past the end the
    chart held η1 at the end, and the tool stayed where it started, 0.45 m off (a run ends
    2 mm from the end point at worst: an omnidirectional base still moving under a tool at
    rest, 0.4 m over 30 s, disturbs it by about a millimetre)."""
    result = run("panda-omni", f"path.waypoints={waypoints}", "path.closed=false",
                 "path.frame='rotation-minimizing'", "duration=30.0")  # fmt: skip
    assert result.termination == "completed"
    length = result.path.length
    y_true = result.block("y_true")
    off_end = np.linalg.norm(y_true[-1] - np.array(end))
    assert off_end < 2e-3, off_end
    assert result["eta1"][-1] == pytest.approx(length, abs=2e-3)
    assert abs(result["eta2"][-1]) < 5e-3


def test_an_open_path_run_backwards_stops_at_its_start():
    """A negative speed runs an open path backwards, and the brake is then onto its start:
    the tool, 0.95 m along a 1 m line, stops at η1 = 0. Before, only the end braked, and the
    tool ran on past the start along the line's continuation, 2.05 m past it at 30 s."""
    result = run("panda-omni", "path.waypoints=[[0.5, 0.0, 0.5], [1.5, 0.0, 0.5]]",
                 "path.closed=false", "controller.speed=-0.1", "duration=30.0")  # fmt: skip
    assert result.termination == "completed"
    assert result["eta1"][0] == pytest.approx(0.95, abs=1e-3)
    off_start = np.linalg.norm(result.block("y_true")[-1] - np.array([0.5, 0.0, 0.5]))
    assert off_start < 2e-3, off_start
    assert result["eta1"].min() > -2e-3
    assert result["eta2_ref"].min() >= -0.1 - 1e-12
