"""Every control period's excess over the hard limits counts in the summary
(pathfollow.sim.violations), not only the logged rows'."""

import dataclasses
import sys
from pathlib import Path

import pytest

from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario
from pathfollow.sim.metrics import limit_violations
from pathfollow.sim.violations import KINDS

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import robot_zoo


def _rows_only(result):
    return limit_violations(dataclasses.replace(result, period_excess=None))


@pytest.fixture(scope="module")
def so100_on_mujoco(tmp_path_factory):
    """SO-100 on MuJoCo's diff-drive chassis, the zoo's loop: its elbow passes its velocity
    limit for a few milliseconds at t = 0.35 s, between two rows of a 10-Hz log."""
    folder = tmp_path_factory.mktemp("zoo")
    h0, reach = robot_zoo.geometry("so100", "diff-drive")
    points, closed = robot_zoo.waypoints("loop", "diff-drive", h0, reach)
    file = folder / "so100.toml"
    file.write_text(robot_zoo.scenario_text("so100", "diff-drive", "loop", points, closed,
                                            plant="mujoco"))  # fmt: skip
    return {rate: run_scenario(load_scenario(str(file), [f"log_rate={rate}", "duration=1.0",
                                                         "settle_s=0.5"]))
            for rate in (1000.0, 10.0)}  # fmt: skip


def test_logged_at_every_period_the_rows_and_the_tracker_agree_exactly(so100_on_mujoco):
    full = so100_on_mujoco[1000.0]
    rows = _rows_only(full)
    assert rows["joint_velocity_violation_max"] > 0.05  # the case is one that passes
    assert [rows[k] for k in KINDS] == list(full.period_excess)  # the same definitions


def test_an_excess_between_logged_rows_is_in_the_summary(so100_on_mujoco):
    full, sparse = so100_on_mujoco[1000.0], so100_on_mujoco[10.0]
    key = "joint_velocity_violation_max"
    assert _rows_only(sparse)[key] < 0.5 * _rows_only(full)[key]  # the rows miss the peak
    assert sparse.summary()[key] == full.summary()[key]  # the summary does not


def test_limits_not_enforced_are_still_measured_at_every_period():
    """limits.enabled = false: nothing holds the base, and the summary says by how much."""
    result = run_scenario(load_scenario("panda-omni", ["duration=0.5", "limits.enabled=false"]))
    assert result.period_excess[KINDS.index("base_limit_violation_max")] > 0.5
    summary = result.summary()
    assert summary["base_limit_violation_max"] == result.period_excess[3]
