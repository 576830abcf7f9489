"""The paper's claims (Example 1, Sec. 5), each measured on a built-in run; for the one our
estimated path does not reproduce (the base driving backwards in lap 2), its mechanism.
docs/paper-reproduction.md has the table; scripts/paper_claims.py prints its numbers."""

from __future__ import annotations

import numpy as np
import pytest

from pathfollow.reproduction import (
    base_side,
    base_speed,
    forward_speed,
    heading_turns,
    path_curvature,
    reversals,
    speed_at_curvature,
)
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario

_RUNS: dict[str, object] = {}


def run(name, *overrides):
    key = (name, *overrides)
    if key not in _RUNS:
        _RUNS[key] = run_scenario(load_scenario(name, list(overrides)))
    return _RUNS[key]


def settled(result):
    return result.t >= result.steady_start()


@pytest.mark.parametrize(
    "name,waist", [("example1", 10.0), ("experiment-90", 90.0), ("experiment-160", 160.0)]
)
def test_the_waist_converges_to_its_preferred_angle(name, waist):
    result = run(name)
    q1 = np.degrees(result["q_1"][settled(result)])
    assert np.abs(q1 - waist).max() < 0.5


def test_example1_keeps_the_base_left_of_the_path_and_bounded():
    result = run("example1")
    assert np.all(base_side(result)[settled(result)] > 0.0)  # waist right, base left
    laps = result.summary()["laps"]
    assert abs(heading_turns(result) - laps) < 0.05  # the base turns once a lap, no more


def test_example1_starts_by_rotating_and_reversing_then_drives_forward():
    result = run("example1")
    first = reversals(result, after_s=0.0)[0]
    assert first.start_s < 1.0 and first.end_s < 3.0  # backwards at the very start
    start = result.t < first.end_s
    assert np.ptp(np.unwrap(result["base_theta"][start])) > 0.2  # while it turns [rad]
    after = (result.t > first.end_s + 0.2) & (result.t < 5.0)
    assert np.all(forward_speed(result)[after] > 0.0)  # then forwards


def test_without_damping_the_base_orbits_and_with_it_it_does_not():
    damped, undamped = run("example1"), run("example1-undamped")
    laps = damped.summary()["laps"]
    assert heading_turns(undamped) > laps + 0.5  # θ keeps growing: the base orbits
    assert (undamped.summary()["base_yaw_total_variation"]
            > 3.0 * damped.summary()["base_yaw_total_variation"])  # fmt: skip


def test_experiment_160_keeps_the_base_right_of_the_path_and_speeds_it_up_in_the_bends():
    result = run("experiment-160")
    ss = settled(result)
    assert np.all(base_side(result)[ss] < 0.0)
    high, low, corr = speed_at_curvature(result, ss)
    assert high > 1.2 * low and corr > 0.5


@pytest.mark.parametrize("name", ["experiment-90", "experiment-160"])
def test_the_experiments_run_just_over_two_laps_at_constant_speed_on_the_path(name):
    s = run(name).summary()
    assert 2.0 < s["laps"] < 2.3  # Fig. 9: "just over 2 laps"
    assert s["speed_error_rms_ss"] < 1e-3 and s["cross_track_max_ss"] < 15e-3


def test_on_the_estimated_path_the_experiment_never_reverses_after_its_start():
    """Not reproduced: the paper's base reverses in lap 2; ours, with the path as estimated
    from Figs. 4 and 7 (ends of radius 0.65 m), never does after the first 5 s."""
    assert reversals(run("experiment-90"), after_s=5.0) == []


def _offset_over_radius(result, when: float) -> float:
    """κ d at time ``when``: the base's offset from the path over the path's radius."""
    k = int(np.searchsorted(result.t, when))
    return float(path_curvature(result)[k] * base_side(result)[k])


def test_the_base_reverses_where_it_is_beyond_the_path_s_centre_of_curvature():
    """The mechanism: the base keeps an offset d to the inside of the path; where the path's
    radius 1/κ falls below d, the base is beyond the centre of curvature and moves against
    the path: its velocity scales with 1 − κd < 0. On a loop half as wide the experiment's
    base reverses at each tight end, in lap 2 at the upper left as in the paper."""
    narrow = run("experiment-90-narrow")
    back = reversals(narrow, after_s=5.0)
    assert back and all(_offset_over_radius(narrow, r.start_s + 1.0) > 1.0 for r in back)
    lap2_left = [r for r in back if r.lap == 2 and r.start_xy[0] < 0.0]
    assert len(lap2_left) == 1
    x, y = lap2_left[0].end_xy
    assert -1.0 < x < -0.6 and 0.2 < y < 0.5  # the paper: until x_b ≈ (−1.0, 0.5) m
    end = lap2_left[0].end_s
    after = (narrow.t > end + 0.5) & (narrow.t < end + 10.0)
    assert np.all(forward_speed(narrow)[after] > 0.0)  # then it turns and drives forward
    example = run("example1")  # Example 1's base (0.85 m inside) reverses at the far end too
    far = reversals(example, after_s=20.0)
    assert far and _offset_over_radius(example, far[0].start_s + 1.0) > 1.0


def test_a_base_started_backwards_turns_round_within_seconds():
    """Facing against the path with the arm ahead, the base leads and reverses; that mode
    is unstable (the controlled point trails the motion), so it turns round by itself."""
    result = run("experiment-90", "initial.ee_xy=[1.5, 0.0]", "initial.heading_deg=-90.0",
                 "duration=40.0")  # fmt: skip
    back = reversals(result, after_s=0.5)
    assert len(back) == 1 and back[0].start_s < 1.0 and back[0].end_s < 15.0


@pytest.mark.parametrize("name", ["example1", "experiment-90", "experiment-160"])
def test_the_base_s_speed_follows_its_offset_and_the_curvature(name):
    """Why the base slows in the bends when it is inside them (Example 1, 90°) and speeds up
    when it is outside (160°): its speed is close to η2ref |1 − κd|."""
    result = run(name)
    ss = settled(result)
    model = 0.1 * np.abs(1.0 - path_curvature(result) * base_side(result))
    assert np.corrcoef(model[ss], base_speed(result)[ss])[0, 1] > 0.8
