"""Finite-difference checks of the chart: Dφ, the drift D²φ[ẏ, ẏ], and η2, ξ2 = Dφ ẏ."""

import zlib

import numpy as np
import pytest

from curves import helix_open, loop2d, loop3d, loop4d, s_curve_2d, s_curve_3d
from pathfollow import Path

CASES = {
    "2d-closed-frenet": (loop2d(), True, "frenet"),
    "2d-open-inflection-straight-rmf": (s_curve_2d(), False, "rotation-minimizing"),
    "2d-open-frenet": (s_curve_2d(), False, "frenet"),
    "2d-closed-rmf": (loop2d(), True, "rotation-minimizing"),
    "3d-closed-torsion-sign-frenet": (loop3d(), True, "frenet"),
    "3d-closed-rmf": (loop3d(), True, "rotation-minimizing"),
    "3d-open-frenet": (helix_open(3), False, "frenet"),
    "3d-open-planar-s-rmf": (s_curve_3d(), False, "rotation-minimizing"),
    "4d-closed-frenet": (loop4d(), True, "frenet"),
    "4d-closed-rmf": (loop4d(), True, "rotation-minimizing"),
    "4d-open-rmf": (helix_open(4), False, "rotation-minimizing"),
}
POINTS_PER_CASE = 1000
H = 5e-4  # finite-difference step [m]; fourth-order stencils below


def phi(path, y, lam):
    out = path.chart_array(y, np.zeros(path.dim), lam)
    return np.concatenate(([out[1]], out[3 : 3 + path.dim - 1]))


def first(f):
    """Fourth-order central difference of f at 0."""
    return (f(-2 * H) - 8 * f(-H) + 8 * f(H) - f(2 * H)) / (12 * H)


def random_states(path, rng, count):
    """Points well inside the tube (1 − κξ > 0.3), away from open ends, with velocities."""
    lo, hi = path.lam_range
    margin = 0.05 * (hi - lo) if not path.closed else 0.0
    knots = path.spline.x
    states = []
    while len(states) < count:
        lam = rng.uniform(lo + margin, hi - margin)
        if path.frame_name == "frenet" and path.dim == 4:
            # σ^(5) is piecewise constant: keep finite differences off the knots.
            if np.min(np.abs(knots - lam)) < 1e-2:
                continue
        E = path.frame(lam)
        offset = E[1:].T @ rng.normal(scale=0.15, size=path.dim - 1)
        y = path.point(lam) + offset
        c = path.chart(y, np.zeros(path.dim), guess=lam)
        if c.tube_margin < 0.3 or abs(c.lam - lam) > 0.5:
            continue
        states.append((y, rng.normal(size=path.dim), c.lam))
    return states


@pytest.mark.parametrize("name", list(CASES))
def test_jacobian_drift_and_rates_match_finite_differences(name):
    points, closed, frame = CASES[name]
    path = Path.from_waypoints(points, closed=closed, frame=frame)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    p = path.dim
    worst_jac = worst_drift = worst_rate = 0.0
    for y, ydot, lam in random_states(path, rng, POINTS_PER_CASE):
        c = path.chart(y, ydot, guess=lam)
        fd_jac = np.empty((p, p))
        for k in range(p):
            dy = np.zeros(p)
            dy[k] = 1.0
            fd_jac[:, k] = first(lambda s, dy=dy, y=y, lam=lam: phi(path, y + s * dy, lam))
        h = H / np.linalg.norm(ydot)  # a step of H metres along ẏ
        along = [phi(path, y + s * h * ydot, lam) for s in (-2, -1, 0, 1, 2)]
        fd_rate = (along[0] - 8 * along[1] + 8 * along[3] - along[4]) / (12 * h)
        fd_drift = (-along[0] + 16 * along[1] - 30 * along[2] + 16 * along[3] - along[4]) / (
            12 * h**2
        )
        rate = np.concatenate(([c.eta2], c.xi2))
        scale = 1.0 + np.abs(fd_jac).max()
        worst_jac = max(worst_jac, np.abs(c.jacobian - fd_jac).max() / scale)
        worst_rate = max(worst_rate, np.abs(rate - fd_rate).max() / (1.0 + np.abs(fd_rate).max()))
        worst_drift = max(
            worst_drift, np.abs(c.drift - fd_drift).max() / (1.0 + np.abs(fd_drift).max())
        )
    assert worst_jac < 1e-6
    assert worst_rate < 1e-6
    assert worst_drift < 1e-5


OPEN = [name for name, (_, closed, _) in CASES.items() if not closed]


@pytest.mark.parametrize("name", OPEN)
def test_past_an_open_paths_ends_the_chart_is_its_tangent_lines(name):
    """Past an open path's end (or before its start) λ* stays at the end; the chart is then
    the tangent line's there: η1 = the end's arc length + the signed distance along the
    tangent, ξ1 the offsets across it, Dφ the frame, no drift; each checked against finite
    differences. Before, η1 stayed at the end, so that a tool that started past the end of
    an open path never came back to it (0.45 m off, a Panda on its omni base)."""
    points, closed, frame = CASES[name]
    path = Path.from_waypoints(points, closed=closed, frame=frame)
    rng = np.random.default_rng(zlib.crc32(name.encode()) + 1)
    p = path.dim
    lo, hi = path.lam_range
    for lam_end, outward, eta_end in ((lo, -1.0, 0.0), (hi, 1.0, path.length)):
        E = path.frame(lam_end)
        for _ in range(50):
            along = rng.uniform(0.01, 0.5)
            across = rng.normal(scale=0.1, size=p - 1)
            y = path.point(lam_end) + outward * along * E[0] + E[1:].T @ across
            ydot = rng.normal(size=p)
            c = path.chart(y, ydot, guess=lam_end)
            assert c.lam == lam_end and c.in_tube
            assert c.eta1 == pytest.approx(eta_end + outward * along, abs=1e-12)
            np.testing.assert_allclose(c.xi1, across, atol=1e-12)
            fd_jac = np.empty((p, p))
            for k in range(p):
                dy = np.zeros(p)
                dy[k] = 1.0
                fd_jac[:, k] = first(lambda s, dy=dy, y=y, at=lam_end: phi(path, y + s * dy, at))
            np.testing.assert_allclose(c.jacobian, fd_jac, atol=1e-9)
            np.testing.assert_allclose(np.concatenate(([c.eta2], c.xi2)), fd_jac @ ydot,
                                       atol=1e-9)  # fmt: skip
            h = H / np.linalg.norm(ydot)
            line = [phi(path, y + s * h * ydot, lam_end) for s in (-2, -1, 0, 1, 2)]
            fd_drift = (-line[0] + 16 * line[1] - 30 * line[2] + 16 * line[3] - line[4]) / (
                12 * h**2
            )
            np.testing.assert_allclose(c.drift, fd_drift, atol=1e-6)
            np.testing.assert_allclose(c.drift, 0.0, atol=0.0)


def test_second_derivative_along_an_accelerating_curve():
    """(η̈1, ξ̈1) = Dφ ÿ + D²φ[ẏ, ẏ] along y(t) = y0 + ẏ t + ÿ t²/2."""
    path = Path.from_waypoints(loop3d(), closed=True)
    rng = np.random.default_rng(3)
    for y0, ydot, lam in random_states(path, rng, 50):
        yddot = rng.normal(size=3)
        c = path.chart(y0, ydot, guess=lam)
        h = 1e-4
        vals = [phi(path, y0 + ydot * t + 0.5 * yddot * t * t, lam) for t in (-h, 0.0, h)]
        fd = (vals[2] - 2 * vals[1] + vals[0]) / h**2
        np.testing.assert_allclose(c.jacobian @ yddot + c.drift, fd, rtol=1e-4, atol=1e-4)


def test_jacobian_carries_the_factor_eq25_drops():
    """Off the path, dη1/dy = e_1ᵀ/(1 − κξ¹) (Frenet), not the paper's e_1ᵀ."""
    path = Path.from_waypoints(loop2d(), closed=True)
    lam = 1.3
    E = path.frame(lam)
    y = path.point(lam) + 0.2 * E[1]
    c = path.chart(y, np.zeros(2), guess=lam)
    speed = np.linalg.norm(path.point(c.lam, 1))
    expected = E[0] / (speed * c.tube_margin) * speed
    np.testing.assert_allclose(c.jacobian[0], expected, rtol=1e-9)
    assert abs(c.tube_margin - 1.0) > 0.05  # the factor is really there
