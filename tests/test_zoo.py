"""A subset of the robot zoo (scripts/robot_zoo.py, docs/robots.md) in CI: robots the project
was never tuned for, from default settings, at least 0.2 m off their paths."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import robot_zoo

CELLS = [
    # the example: an xArm7 on a car-like base diverged at t = 13.3 s; from its
    # best-conditioned posture (its ±360° limits give none) the loop asks the steering for more
    # than its rate allows: the output stops on the path, held by the steering rate
    ("xarm7", "car-like", "loop", "stops on the path"),
    # Kinova (continuous joints) from its reference posture; a singular start before
    ("kinova", "omni", "loop", "follows"),
    # SO-100's tool frame shares its name with a joint (a traceback before)
    ("so100", "diff-drive", "loop", "follows"),
    # the Unitree Z1 ("Several frames match" before) on a path out of its reach: it stops
    ("z1", "fixed", "out-of-reach", "stops on the path"),
    ("panda", "fixed", "out-of-reach", "stops on the path"),
]


@pytest.mark.parametrize(
    "arm,base,path,outcome", CELLS, ids=[f"{c[0]}-{c[1]}-{c[2]}" for c in CELLS]
)
def test_a_zoo_cell(tmp_path, arm, base, path, outcome):
    cell = robot_zoo.run_cell(arm, base, path, tmp_path)
    assert cell is not None
    assert cell.outcome == outcome, cell
    assert cell.violation == 0.0, cell  # no limit passed, on the nominal plant
    assert cell.cross_mm is not None and cell.cross_mm <= 1.0, cell
