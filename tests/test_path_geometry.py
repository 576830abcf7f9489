"""The spline, its arc length, its frames and the closest point."""

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import minimize_scalar

from curves import helix_open, loop2d, loop3d, loop4d, s_curve_2d, s_curve_3d
from pathfollow import Path


@pytest.mark.parametrize("points,closed", [(loop3d(), True), (helix_open(3), False)])
def test_spline_interpolates_and_is_c4_at_the_knots(points, closed):
    path = Path.from_waypoints(points, closed=closed)
    knots = path.spline.x
    np.testing.assert_allclose(path.point(knots), points, atol=1e-9)
    inner = knots[1:-1]
    for order in range(5):
        left = path.point(inner - 1e-9, order)
        right = path.point(inner + 1e-9, order)
        scale = 1.0 + np.abs(path.point(inner, order)).max()
        assert np.abs(left - right).max() < 1e-5 * scale, f"order {order} jumps at a knot"
    # the fifth derivative is allowed to jump, and does: the spline is quintic, not smoother
    assert np.abs(path.point(inner - 1e-9, 5) - path.point(inner + 1e-9, 5)).max() > 1e-6


def test_closed_spline_is_periodic_to_fourth_order():
    path = Path.from_waypoints(loop3d(), closed=True)
    lo, hi = path.lam_range
    for order in range(5):
        np.testing.assert_allclose(
            path.point(lo + 1e-9, order), path.point(hi - 1e-9, order), atol=1e-5
        )


@pytest.mark.parametrize("points,closed", [(loop3d(), True), (s_curve_2d(), False)])
def test_arc_length_matches_dense_quadrature(points, closed):
    path = Path.from_waypoints(points, closed=closed)
    lo, hi = path.lam_range

    def speed(lam):
        return np.linalg.norm(path.point(lam, 1))

    breaks = list(path.spline.x[1:-1])
    exact = quad(speed, lo, hi, points=breaks, limit=500, epsabs=1e-13, epsrel=1e-13)[0]
    assert abs(path.length - exact) < 1e-9 * exact
    for lam in np.linspace(lo, hi, 17)[1:-1]:
        y = path.point(lam)
        eta = path.chart(y, np.zeros(path.dim), guess=lam).eta1
        part = quad(speed, lo, lam, points=[b for b in breaks if b < lam], limit=500)[0]
        assert abs(eta - part) < 1e-9 * exact
    # near-arc-length parametrization: λ reads in metres
    speeds = np.linalg.norm(path.point(np.linspace(lo, hi, 400), 1), axis=1)
    assert np.all(np.abs(speeds - 1.0) < 0.15)


def test_two_waypoints_give_a_straight_line():
    path = Path.from_waypoints([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0]], frame="rotation-minimizing")
    lam = np.linspace(*path.lam_range, 9)
    assert np.abs(path.point(lam, 2)).max() < 1e-9
    assert path.length == pytest.approx(5.0, rel=1e-12)
    E = path.frame(2.0)
    np.testing.assert_allclose(E[0], [0.6, 0.8, 0.0], atol=1e-12)


def test_three_waypoints_give_a_sensible_curve():
    path = Path.from_waypoints([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    lam = np.linspace(*path.lam_range, 50)
    assert np.abs(path.point(lam, 3)).max() < 1e-9  # the parabola through the three points
    apex = path.spline.x[1]
    np.testing.assert_allclose(path.point(apex), [1.0, 1.0], atol=1e-12)
    assert path.point(apex, 1)[1] == pytest.approx(0.0, abs=1e-9)


FRAME_CASES = [
    (loop2d(), True, "frenet"),
    (s_curve_2d(), False, "rotation-minimizing"),
    (loop3d(), True, "frenet"),
    (loop3d(), True, "rotation-minimizing"),
    (s_curve_3d(), False, "rotation-minimizing"),
    (loop4d(), True, "frenet"),
    (loop4d(), True, "rotation-minimizing"),
]


@pytest.mark.parametrize("points,closed,frame", FRAME_CASES)
def test_frames_are_oriented_orthonormal_and_continuous(points, closed, frame):
    path = Path.from_waypoints(points, closed=closed, frame=frame)
    lam = np.linspace(*path.lam_range, 2001)
    frames = np.array([path.frame(v) for v in lam])
    eye = np.eye(path.dim)
    for E, v in zip(frames, lam, strict=True):
        np.testing.assert_allclose(E @ E.T, eye, atol=1e-12)
        tangent = path.point(v, 1)
        np.testing.assert_allclose(E[0], tangent / np.linalg.norm(tangent), atol=1e-12)
        assert np.linalg.det(E) == pytest.approx(1.0, abs=1e-12)
    step = np.abs(np.diff(frames, axis=0)).max()
    assert step < 0.05, "the frame jumps (a flip) somewhere"
    if closed:
        lo, hi = path.lam_range
        np.testing.assert_allclose(path.frame(lo + 1e-7), path.frame(hi - 1e-7), atol=1e-5)


@pytest.mark.parametrize(
    "points,closed,chosen",
    [(loop3d(), True, "frenet"), (loop2d(), True, "frenet"), (s_curve_2d(), False, "frenet"),
     (s_curve_3d(), False, "rotation-minimizing"), ([[0, 0, 0], [1, 0, 0]], False,
     "rotation-minimizing"), (np.c_[helix_open(4), np.linspace(0.0, 1.0, 12)], False,
     "rotation-minimizing")],
)  # fmt: skip
def test_the_default_frame_is_frenet_where_the_curve_is_framed(points, closed, chosen):
    """frame="auto" (the default): the paper's Frenet frame on a framed curve, the very same
    frame as asking for it; the rotation-minimizing one where Frenet's does not exist (an
    inflection in 3-D, a straight line) or cannot (p = 5)."""
    path = Path.from_waypoints(points, closed=closed)
    assert path.frame_name == chosen
    named = Path.from_waypoints(points, closed=closed, frame=chosen)
    for lam in np.linspace(*path.lam_range, 7):
        np.testing.assert_array_equal(path.frame_jet(lam), named.frame_jet(lam))
    if chosen == "rotation-minimizing" and len(points[0]) <= 4:  # Frenet's was refused
        with pytest.raises(ValueError, match=r"Assumption 3\.1"):
            Path.from_waypoints(points, closed=closed, frame="frenet")


def test_frenet_frame_does_not_flip_where_torsion_changes_sign():
    path = Path.from_waypoints(loop3d(), closed=True)
    lam = np.linspace(*path.lam_range, 4001)
    d1, d2, d3 = (path.point(lam, k) for k in (1, 2, 3))
    torsion_sign = np.sign(np.einsum("ij,ij->i", np.cross(d1, d2), d3))
    assert np.count_nonzero(np.diff(torsion_sign)) >= 2
    binormal = np.array([path.frame(v)[2] for v in lam])
    assert np.min(np.einsum("ij,ij->i", binormal[1:], binormal[:-1])) > 0.99


def test_frame_derivatives_match_finite_differences():
    for points, closed, frame in FRAME_CASES:
        path = Path.from_waypoints(points, closed=closed, frame=frame)
        lo, hi = path.lam_range
        for lam in np.linspace(lo, hi, 23)[1:-1] + 0.0123:
            jet = path.frame_jet(lam)
            h = 1e-4
            fd1 = (path.frame(lam + h) - path.frame(lam - h)) / (2 * h)
            fd2 = (path.frame(lam + h) - 2 * path.frame(lam) + path.frame(lam - h)) / h**2
            np.testing.assert_allclose(jet[:, 1], fd1, atol=1e-6 * (1 + np.abs(fd1).max()))
            np.testing.assert_allclose(jet[:, 2], fd2, atol=1e-4 * (1 + np.abs(fd2).max()))


@pytest.mark.parametrize("closed", [False, True])
def test_rotation_minimizing_frame_does_not_twist(closed):
    """Normals turn only toward the tangent: ⟨e_2', e_3⟩ is zero on open paths and a constant
    (the spread holonomy) on closed ones, up to the normals' interpolation error."""
    points = loop3d() if closed else helix_open(3)
    path = Path.from_waypoints(points, closed=closed, frame="rotation-minimizing")
    lo, hi = path.lam_range
    twist = []
    for lam in np.linspace(lo, hi, 301)[1:-1]:
        jet = path.frame_jet(lam)
        twist.append(jet[1, 1] @ jet[2, 0])
    twist = np.array(twist)
    if closed:
        assert np.ptp(twist) < 1e-3
    else:
        assert np.abs(twist).max() < 1e-3


def test_project_matches_brute_force_where_unique():
    rng = np.random.default_rng(7)
    for points, closed in [(loop3d(), True), (helix_open(3), False), (s_curve_2d(), False)]:
        path = Path.from_waypoints(points, closed=closed)
        lo, hi = path.lam_range
        grid = np.linspace(lo, hi, 20001)
        pts = path.point(grid)
        checked = 0
        while checked < 200:
            y = path.point(rng.uniform(lo, hi)) + rng.normal(scale=0.3, size=path.dim)
            d = np.linalg.norm(pts - y, axis=1)
            best = int(np.argmin(d))
            far = np.abs(grid - grid[best]) > 0.5
            if closed:
                far &= np.abs(grid - grid[best]) < (hi - lo) - 0.5
            if far.any() and d[far].min() < d[best] + 0.05:
                continue  # not unique enough to compare
            res = minimize_scalar(
                lambda v, path=path, y=y: np.sum((path.point(v) - y) ** 2),
                bounds=(grid[max(best - 2, 0)], grid[min(best + 2, len(grid) - 1)]),
                method="bounded",
                options={"xatol": 1e-12},
            )
            lam = path.project(y)
            if closed:
                lam = lo + (lam - lo) % (hi - lo)
            assert abs(lam - res.x) < 1e-6
            checked += 1


def test_warm_start_counts_laps_on_closed_paths():
    path = Path.from_waypoints(loop3d(), closed=True)
    lo, hi = path.lam_range
    lam = path.project(path.point(lo))
    etas = []
    for s in np.linspace(lo, lo + 2.5 * (hi - lo), 2000)[1:]:
        c = path.chart(path.point(s) + 0.01, np.zeros(3), guess=lam)
        lam = c.lam
        etas.append(c.eta1)
    assert np.all(np.diff(etas) > 0)
    assert etas[-1] == pytest.approx(2.5 * path.length, rel=2e-2)


def test_warm_start_stays_local_on_a_self_intersecting_path():
    """A figure eight: at the crossing the warm start keeps the branch it is on."""
    t = np.linspace(0.0, 2.0 * np.pi, 17)
    pts = np.c_[np.sin(t), np.sin(t) * np.cos(t)]
    pts[-1] = pts[0]
    path = Path.from_waypoints(pts, closed=True)
    lo, hi = path.lam_range
    lam = lo
    for s in np.linspace(lo, hi, 500)[1:]:
        lam = path.project(path.point(s), guess=lam)
        assert abs(lam - s) < 1e-6


def test_open_paths_clamp_at_their_ends():
    path = Path.from_waypoints(helix_open(3))
    lo, hi = path.lam_range
    end = path.point(hi)
    tangent = path.point(hi, 1)
    assert path.project(end + 2.0 * tangent, guess=hi - 0.1) == pytest.approx(hi)
    start = path.point(lo)
    assert path.project(start - 2.0 * path.point(lo, 1), guess=lo + 0.1) == pytest.approx(lo)


def test_chart_reports_leaving_the_tube():
    path = Path.from_waypoints(loop2d(), closed=True)
    lam = 0.0
    E = path.frame(lam)
    kappa = abs(path.frame_jet(lam)[0, 1] @ E[1])
    inside = path.chart(
        path.point(lam) + 0.5 / kappa * np.sign(path.frame_jet(lam)[0, 1] @ E[1]) * E[1],
        np.zeros(2),
        guess=lam,
    )
    assert inside.in_tube
    beyond = path.chart(
        path.point(lam) + 1.2 / kappa * np.sign(path.frame_jet(lam)[0, 1] @ E[1]) * E[1],
        np.zeros(2),
        guess=lam,
    )
    assert not beyond.in_tube


def test_path_figure_draws_the_path_and_its_frames(tmp_path):
    from pathfollow.plots import path_figure

    for path in (Path.from_waypoints(loop3d(), closed=True), Path.from_waypoints(s_curve_2d())):
        fig = path_figure(path, frames=10)
        fig.savefig(tmp_path / "path.png")
        lines = fig.axes[0].get_lines()
        assert len(lines) >= 2 + 10 * min(path.dim, 3)  # path, waypoints, a line per frame axis
        assert (tmp_path / "path.png").stat().st_size > 5_000


def test_a_run_on_an_open_path_starts_on_its_first_pass():
    """An open path that runs out and back beside itself (a hairpin 2 mm wide): a start
    0.5 m away is 2 mm nearer the way back, where the closest point is; a run starts on the
    first pass, the earliest closest point within START_SLACK of the nearest distance.
    project() stays the nearest, and a closed path's start too."""
    from pathfollow.path.path import START_SLACK

    xs = np.linspace(0.0, 1.0, 11)
    path = Path.from_waypoints([[x, 0.0, 0.0] for x in xs] + [[x, 0.002, 0.0] for x in xs[::-1]])
    y = np.array([0.5, 0.5, 0.0])
    back = path.project(y)
    assert back > path.length / 2  # the nearest: the way back
    first = path.start_parameter(y)
    assert first < path.length / 2 and abs(path.point(first)[1]) < 1e-3  # the first pass
    assert np.linalg.norm(path.point(first) - y) <= (1 + START_SLACK) * np.linalg.norm(
        path.point(back) - y
    )
    # a start clearly nearer the way back still starts there
    near = np.array([0.5, 0.0025, 0.001])
    assert path.start_parameter(near) > path.length / 2
    loop = Path.from_waypoints(loop3d(), closed=True)
    y = loop.point(1.0) + np.array([0.0, 0.0, 0.3])
    assert loop.start_parameter(y) == pytest.approx(loop.project(y), abs=1e-9)


def test_overshoot_names_a_spline_that_strays_from_its_waypoints():
    """A quintic through few waypoints overshoots at sharp turns: six waypoints of a raster
    (1 m passes, 5 cm apart) make a curve far off its straight passes; a loop through a
    dozen waypoints strays by a tenth of a segment, a square through its four corners by a
    fifth."""
    raster = Path.from_waypoints([[0, 0, 0], [1, 0, 0], [1, 0.05, 0], [0, 0.05, 0],
                                  [0, 0.1, 0], [1, 0.1, 0]])  # fmt: skip
    share, away, i = raster.overshoot()
    assert share > 1.0 and away > 0.5
    lam = np.linspace(*raster.spline.x[i : i + 2], 2001)
    a, b = raster.waypoints[i], raster.waypoints[i + 1]
    chord = (b - a) / np.linalg.norm(b - a)
    rel = raster.point(lam) - a
    off = np.linalg.norm(rel - np.outer(np.clip(rel @ chord, 0, np.linalg.norm(b - a)), chord),
                         axis=1)  # fmt: skip
    assert away == pytest.approx(off.max(), rel=0.02)  # the sampled figure is the curve's
    assert Path.from_waypoints(loop3d(), closed=True).overshoot()[0] < 0.15
    square = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0]]
    assert Path.from_waypoints(square, closed=True).overshoot()[0] < 0.25
