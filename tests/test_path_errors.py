"""Bad input raises PathError (a ValueError) naming what is wrong and where."""

import numpy as np
import pytest

from curves import loop3d, s_curve_3d
from pathfollow import Path, PathError


@pytest.mark.parametrize(
    "points,closed,needle",
    [
        (np.zeros(5), False, "(M, p) array, got shape (5,)"),
        (np.zeros((3, 1)), False, "p >= 2"),
        ([[0.0, 0.0]], False, "at least 2"),
        ([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]], True, "at least 4"),
        ([[0.0, 0.0], [1.0, np.nan], [2.0, 0.0]], False, "waypoints[1][1]: got nan"),
        ([[0.0, 0.0], [1.0, np.inf], [2.0, 0.0]], False, "waypoints[1][1]: got inf"),
        ([[0.0, 0.0], [1.0, 1.0], [1.0, 1.0], [2.0, 0.0]], False, "waypoints[1] and waypoints[2]"),
        ([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], True, "must end where it starts"),
        ([["a", "b"], ["c", "d"]], False, "cannot be read"),
        ([[0, 0, 0], [1e308, 0, 0], [2, 1, 0], [0, 0, 0]], True, "waypoints[1][0]: got 1e+308"),
        ([[0.0, 0.0], [0.0, -2e6], [2.0, 0.0]], False, "within ±1e+06 [m]"),
        # out and back: the tangent reverses at the turn (a cusp), on open and closed paths
        (
            [[0.45, 0.1, 0.3], [0.45, -0.1, 0.3], [0.45, 0.1, 0.3]],
            False,
            "turns back on itself at [0.45, -0.1, 0.3] (waypoints[1]",
        ),
        ([[0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 0, 0], [0, 0, 0]], True, "a cusp"),
        ([[0.0, 0.0], [1.0, 0.0], [0.0, 1e-4]], False, "make the turn between two waypoints"),
    ],
)
def test_bad_waypoints(points, closed, needle):
    with pytest.raises(PathError) as info:
        Path.from_waypoints(points, closed=closed)
    assert needle in str(info.value)
    assert isinstance(info.value, ValueError)


def test_unknown_frame_lists_the_valid_ones():
    with pytest.raises(PathError, match="frenet, rotation-minimizing"):
        Path.from_waypoints(loop3d(), closed=True, frame="bishop")


def test_frenet_on_an_unframed_curve_says_where_and_what_to_use():
    with pytest.raises(PathError) as info:
        Path.from_waypoints(s_curve_3d(), frame="frenet")
    msg = str(info.value)
    assert "Assumption 3.1" in msg and "near waypoint" in msg and "λ =" in msg
    assert "rotation-minimizing" in msg
    Path.from_waypoints(s_curve_3d(), frame="rotation-minimizing")  # the suggestion works


def test_frenet_on_a_straight_line_in_3d():
    with pytest.raises(PathError, match="rotation-minimizing"):
        Path.from_waypoints([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], frame="frenet")


def test_wrong_output_shape_and_order():
    path = Path.from_waypoints(loop3d(), closed=True)
    with pytest.raises(PathError, match=r"y: expected shape \(3,\), got \(2,\)"):
        path.chart([0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(PathError, match=r"valid orders are 0\.\.5"):
        path.point(0.0, order=6)


def test_turns_that_do_not_reverse_are_paths():
    """A hairpin (the turn between two waypoints 2 mm apart) and a zigzag with 2 mm between
    its passes stay paths; the cusp check refuses only a tangent that reverses."""
    xs = np.linspace(0.0, 1.0, 11)
    hairpin = [[x, 0.0, 0.0] for x in xs] + [[x, 0.002, 0.0] for x in xs[::-1]]
    zigzag = [[0, 0, 0], [1, 0.002, 0], [0, 0.004, 0], [1, 0.006, 0], [0, 0.008, 0]]
    for points in (hairpin, zigzag):
        path = Path.from_waypoints(points)
        assert path.length > 2.0
