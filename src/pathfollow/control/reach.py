"""How close the tool can come to a path inside the joints' hard position limits.

The controller refuses a path no point of which the tool can reach (:meth:`Controller.
_check_reach`). A first test, :meth:`~pathfollow.robot.arm.Arm.reach`, bounds the tool's
distance from the first joint by the chain's length at every posture: it never refuses a
path the arm might reach, but it passes paths the joint limits keep out of reach (TIAGo's
loop 0.3 m under the floor: within the chain's 1.37 m of its torso, but its tool goes no lower
than 0.044 m with the torso at its lower bound; the output wandered 0.34-0.96 m off that
path for the whole run). This module searches the postures inside the limits (less their
margins, where the barriers keep the joints):

* on a wheeled base, the tool's height: the base moves in the plane and turns, so a path is
  in reach wherever its height is one the tool takes at some posture (the range of z(q)
  over the box of limits, from local searches);
* on a fixed base, the distance itself: min over (q, λ) of |y(q) − σ(λ)|.

The search is local (L-BFGS-B from several starts: the start posture first, then the middle
of the limits and seeded random postures), so what it finds is a distance some posture
attains: the path is refused only when no start found one within :data:`TOLERANCE`. On a
wheeled base a start already at a height of the path needs no search; on a fixed one the
search from the start posture, the first, ends there when the start is near the path. Gravity and
the input bounds are not counted (an arm that cannot hold itself where it reaches waits at
the nearest point it can hold: ``limits.wait_out_of_reach``)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..path.spline import arc_length

#: a path's nearest point must be farther than this [m] from every posture found to be
#: refused
TOLERANCE = 2e-3
#: random starts besides the start posture and the middle of the limits (seeded)
RANDOM_STARTS = 12
#: path samples the distance is measured on before each local search refines λ
SAMPLES = 400
#: on a wheeled base the output stops where its path leaves the heights the tool reaches,
#: this far [m] inside them (:func:`height_stops`): at the ends of that range the arm is often
#: straight (a UR arm, limits ±2π, reaches its highest pointing up), where β loses rank and
#: eq. (33)'s damping lets the path's rows go (the UR5 left its path by 9.5-18.9 mm there)
HEIGHT_MARGIN = 0.01
#: path samples the heights are compared on, each crossing then refined (brentq)
STOP_SAMPLES = 4001
#: random postures whose heights are looked at before any local search (:func:`_height_extreme`)
HEIGHT_SAMPLES = 64


class HeightStops(NamedTuple):
    """Where a path leaves the heights the tool reaches on a wheeled base (:func:`height_stops`):
    arc lengths η1 [m] at which the output stops moving forward (``exits``) and backward
    (``entries``), and where the path goes: "above 1.41 m" (over the ground, HEIGHT_MARGIN
    below the highest found), "below …", or both."""

    exits: np.ndarray
    entries: np.ndarray
    edges: str


class Reach(NamedTuple):
    """The nearest the tool was found to come to the path: the distance [m], the path's
    parameter λ [m] there and that point, the posture q, and the tool's height range [m]
    (wheeled bases; NaN on a fixed one)."""

    distance: float
    lam: float
    point: np.ndarray
    q: np.ndarray
    lowest: float
    highest: float


def nearest_reach(robot, path, base: np.ndarray, q_start: np.ndarray, lower: np.ndarray,
                  upper: np.ndarray) -> Reach:  # fmt: skip
    """The nearest the tool of ``robot`` (its base at ``base``, (x, y, θ), on a fixed base)
    was found to come to ``path`` with every joint in [lower, upper] [rad or m]: stops
    searching once within :data:`TOLERANCE`."""
    lo_lam, hi_lam = path.lam_range
    lam = np.linspace(lo_lam, hi_lam, SAMPLES)
    points = np.asarray(path.point(lam))[:, :3]
    bounds, starts = _starts(q_start, lower, upper)
    if robot.base.kind == "fixed":
        return _nearest_fixed(robot, path, base, lam, points, bounds, starts)
    return _nearest_height(robot, lam, points, bounds, starts)


def height_stops(robot, path, q_start: np.ndarray, lower: np.ndarray,
                 upper: np.ndarray) -> HeightStops | None:  # fmt: skip
    """Where a path leaves the heights the tool of ``robot`` (on a wheeled base) reaches with
    every joint in [lower, upper], less :data:`HEIGHT_MARGIN`: the arc lengths η1 [m] at which
    the output, moving forward, passes from heights it reaches to heights it does not
    (``exits``), and those at which it does so moving backward (``entries``); None where the
    whole path is in reach. The search (:func:`_height_extreme`) stops as soon as it finds a
    posture past the path's highest (and lowest) point by the margin, so a path well inside
    costs a few kinematics calls."""
    lo_lam, hi_lam = path.lam_range
    lam = np.linspace(lo_lam, hi_lam, STOP_SAMPLES)
    z = np.asarray(path.point(lam))[:, 2]
    bounds, starts = _starts(q_start, lower, upper)
    box = _box(starts[0], lower, upper)
    top = _height_extreme(robot, bounds, starts, box, float(z.max()) + HEIGHT_MARGIN, 1.0)
    bottom = _height_extreme(robot, bounds, starts, box, float(z.min()) - HEIGHT_MARGIN, -1.0)
    high, low = top - HEIGHT_MARGIN, bottom + HEIGHT_MARGIN
    inside = (z <= high) & (z >= low)
    if inside.all() or not inside.any():  # (nowhere in reach: the reach check's to refuse)
        return None
    from scipy.optimize import brentq

    def height_off(at: float, edge: float) -> float:
        return float(np.asarray(path.point(at))[2]) - edge

    exits: list[float] = []
    entries: list[float] = []
    for i in np.flatnonzero(inside[:-1] != inside[1:]):  # (a loop's ends are one point)
        out = i + 1 if inside[i] else i  # the sample past the edge
        edge = high if z[out] > high else low
        crossing = brentq(height_off, lam[i], lam[i + 1], args=(edge,), xtol=1e-9)
        eta = float(arc_length(path.spline.x, path.spline.coeffs, path.spline.arc,
                               path.spline.period, crossing))  # fmt: skip
        (exits if inside[i] else entries).append(eta)
    edges = [f"above {high:.3g} m" if np.any(z > high) else "",
             f"below {low:.3g} m" if np.any(z < low) else ""]  # fmt: skip
    return HeightStops(np.array(exits), np.array(entries), " and ".join(e for e in edges if e))


def _height_extreme(robot, bounds, starts, box, enough: float, sign: float) -> float:
    """The highest (``sign`` 1) or lowest (−1) height [m] of the tool found over the postures
    inside ``bounds``: from random postures in ``box`` first (:data:`HEIGHT_SAMPLES`), then
    :func:`_search_height` from ``starts``; as soon as one is past ``enough`` it is returned."""
    rng = np.random.default_rng(1)
    best, q_best = -np.inf, starts[0]
    for q in [*starts, *(rng.uniform(*box) for _ in range(HEIGHT_SAMPLES))]:
        value = sign * float(robot.ee_in_base(q)[2])
        if value > best:
            best, q_best = value, q
        if best >= sign * enough:
            return sign * best
    return _search_height(robot, bounds, starts, sign, enough, sign * best, q_best)[0]


def _search_height(robot, bounds, starts, sign: float, enough: float, extreme: float,
                   q_best: np.ndarray) -> tuple[float, np.ndarray]:  # fmt: skip
    """Local searches (L-BFGS-B) from each of ``starts`` for the tool's highest height
    (``sign`` 1) or lowest (−1) inside ``bounds``, until one is past ``enough`` [m]: the
    extreme found and its posture, or ``extreme`` and ``q_best`` where none passes them."""
    from scipy.optimize import minimize

    def signed(q: np.ndarray) -> tuple[float, np.ndarray]:
        position, jacobian = tool_in_base(robot, q)
        return -sign * float(position[2]), -sign * jacobian[2]

    for q0 in starts:
        found = minimize(signed, q0, jac=True, method="L-BFGS-B", bounds=bounds)
        value = -sign * float(found.fun)  # the height at found.x (signed back)
        if sign * value > sign * extreme:
            extreme, q_best = value, found.x
        if sign * extreme >= sign * enough:
            break
    return extreme, q_best


def _starts(q_start, lower, upper):
    """L-BFGS-B's bounds (None where a joint has none) and the start postures: the start,
    the middle of the limits, and :data:`RANDOM_STARTS` seeded draws (±π about the start
    where a joint is unbounded)."""
    q_start = np.clip(np.asarray(q_start, float), lower, upper)
    bounds = [(a if np.isfinite(a) else None, b if np.isfinite(b) else None)
              for a, b in zip(lower, upper, strict=True)]  # fmt: skip
    lo, hi = _box(q_start, lower, upper)
    rng = np.random.default_rng(0)
    starts = [q_start, 0.5 * (lo + hi), *(rng.uniform(lo, hi) for _ in range(RANDOM_STARTS))]
    return bounds, starts


def _box(
    q_start: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The box random postures are drawn from: the limits, ±π about ``q_start`` where a
    joint has none."""
    return (np.where(np.isfinite(lower), lower, q_start - np.pi),
            np.where(np.isfinite(upper), upper, q_start + np.pi))  # fmt: skip


def _nearest_height(robot, lam, points, bounds, starts) -> Reach:
    """A wheeled base: the tool's height, searched downward when the start's tool is above
    every point of the path, upward when below, until it reaches the path's heights."""

    def height(q: np.ndarray) -> float:
        return float(robot.ee_in_base(q)[2])

    z = points[:, 2]
    bottom, top = float(z.min()), float(z.max())
    z0 = height(starts[0])
    if bottom - TOLERANCE <= z0 <= top + TOLERANCE:  # some point of the path is at its height
        k = int(np.argmin(np.abs(z - z0)))
        return Reach(0.0, float(lam[k]), points[k], starts[0], z0, z0)
    down = z0 > top  # the tool must come down to the path's top, or up to its bottom
    enough = top + TOLERANCE if down else bottom - TOLERANCE
    extreme, q_best = _search_height(robot, bounds, starts, -1.0 if down else 1.0, enough, z0,
                                     starts[0])  # fmt: skip
    gap = max(0.0, extreme - top if down else bottom - extreme)
    k = int(np.argmax(z)) if down else int(np.argmin(z))
    lowest, highest = (extreme, z0) if down else (z0, extreme)
    return Reach(gap if gap > TOLERANCE else 0.0, float(lam[k]), points[k], q_best, lowest,
                 highest)  # fmt: skip


def _nearest_fixed(robot, path, base, lam, points, bounds, starts) -> Reach:
    """A fixed base: min over (q, λ) of |y(q) − σ(λ)|, each search from the path sample
    nearest its start posture's tool."""
    from scipy.optimize import minimize

    from ..robot.model import world_from_base

    lo_lam, hi_lam = path.lam_range

    def squared_and_gradient(x: np.ndarray) -> tuple[float, np.ndarray]:  # minimize's order
        return squared_distance(robot, path, base, x)

    best = Reach(np.inf, float(lam[0]), points[0], starts[0], np.nan, np.nan)
    for q0 in starts:
        y0 = world_from_base(base, robot.ee_in_base(q0))
        k = int(np.argmin(np.linalg.norm(points - y0, axis=1)))
        found = minimize(squared_and_gradient, np.r_[q0, lam[k]], jac=True, method="L-BFGS-B",
                         bounds=[*bounds, (lo_lam, hi_lam)])  # fmt: skip
        x = found.x
        distance = float(np.sqrt(max(float(found.fun), 0.0)))  # |y − σ| at found.x
        if distance < best.distance:
            best = Reach(distance, float(x[-1]), np.asarray(path.point(x[-1]))[:3], x[:-1],
                         np.nan, np.nan)  # fmt: skip
        if best.distance <= TOLERANCE:
            return best._replace(distance=0.0)
    return best


def squared_distance(robot, path, base: np.ndarray, x: np.ndarray) -> tuple[float, np.ndarray]:
    """|y(q) − σ(λ)|² [m²] for x = (q, λ) on a fixed base at ``base``, and its gradient:
    2 eᵀ R(θ) ∂h/∂q for q, −2 eᵀ σ'(λ) for λ (e = y − σ)."""
    from ..robot.model import world_from_base

    position, jacobian = tool_in_base(robot, x[:-1])
    error = world_from_base(base, position) - np.asarray(path.point(x[-1]))[:3]
    tangent = np.asarray(path.point(x[-1], order=1))[:3]
    c, s = np.cos(base[2]), np.sin(base[2])
    yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    gradient = np.r_[2.0 * error @ (yaw @ jacobian), -2.0 * error @ tangent]
    return float(error @ error), gradient


def tool_in_base(robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """h(q), the tool's position in the base frame [m], and ∂h/∂q (3 × n): the arm's own
    kinematics (:meth:`~pathfollow.robot.arm.Arm.kinematics`) turned by the mount."""
    terms = robot.arm.kinematics(q, np.zeros_like(q), rotation=False)
    return robot.mount.to_base(terms.position), robot.mount.rotation() @ terms.jacobian[:3]
