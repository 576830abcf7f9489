"""Obstacles as barrier rows of the limits' QP: the base and the arm route round them while
the end-effector stays on its path (docs/limits.md, "Obstacles").

The robot's geometry is simple on purpose, so that every distance and its derivatives are
computed inside the compiled step (the step's budget is tens of microseconds; a mesh distance
query through a library costs that per pair):

* the base: a prism from the ground to ``base_height`` over its footprint's rectangle (the
  robot's ``footprint``, length × width about the base's origin);
* the arm: a capsule of radius ``link_radius`` round each segment from one joint's origin to
  the next (the last one to the end-effector), as Pinocchio places them. The links' collision
  meshes are not read: example-robot-data ships them for some robots only, and a capsule per
  link is what the distance rows can afford.

Obstacles are vertical cylinders (flat ends), spheres and boxes turned by a yaw, standing or
moving at a constant velocity in the plane. For each (part, obstacle) pair the distance d is
the smallest over the part's segment of the signed distance to the obstacle (a convex function
along the segment, minimized by golden-section search), less the part's radius; the base's is
its footprint's, taken in the plane, for obstacles that reach into its height. With
h = d − clearance − :data:`CLEARANCE_MARGIN`, the row is the barrier of relative degree two
the joints' position limits use,

    ḧ + 2k ḣ + k² h >= 0,   ḣ = nᵀ(ṗ − v_obstacle),   ḧ ≈ nᵀ p̈,

n the distance's gradient at the closest points and p the part's point there, p̈ affine in
u = (u_m, u_b, γ_s) through q̈ = M⁻¹(A u_m − Cq̇ − G − Dq̇), γ̇_b = ργ_b + u_b and ψ̇ = γ_s. The
term of n's own rate, ṅᵀ(ṗ − v), is left out: for a convex obstacle it is >= 0, so the row is
the stricter for it.

The base's own rows are of the first order in its velocity inputs instead, ḣ + k h >= 0 with
ḣ at γ_b after the period (γ_b(t + dt) = e^{ρdt}γ_b + (e^{ρdt} − 1)/ρ u_b, eq. 8, as the base's
speed limits take it). A second-order row asks the base for an acceleration along n, which a
differential drive's axle cannot give sideways (its lateral acceleration is ω v, a state's, not
an input's): such a row asks an unbounded yaw acceleration for a small gain, and an early
version spun the base at 20 rad/s that way. At first order the sideways direction asks
nothing (the wheels do not slide toward the obstacle), and a heading that turns the wheels
toward it is met by slowing them.

A row never asks more than the inputs inside their bounds can do along it (:func:`obstacle_rows`:
it then brakes as hard as they allow); where the rows still cannot all be held, the QP's stage 4
gives way on an obstacle's clearance before the path's cross-track, and slows the output first
(:func:`pathfollow.control.constrained._soften`). With obstacles the base's speeds and
accelerations are bounded by default (``controller.OBSTACLE_BASE_SPEED``, ``..._ACCELERATION``):
unbounded, a barrier can ask the cheap base for any acceleration, and the QP grants it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
import numpy as np

from ..errors import ConfigError
from ..settings import finite_vector, is_number

SHAPES = ("cylinder", "box", "sphere")
CYLINDER, BOX, SPHERE = 0, 1, 2
#: a pair farther apart than this [m] (beyond the clearance) gives no row: C = 0, d = +inf
ACTIVATION_DISTANCE = 0.5
#: a row asks at most what the inputs inside their bounds can do along it, an unbounded input
#: counted at this size (in u's units: V or N·m, m/s² or rad/s²): where the inputs barely
#: reach the distance the row would otherwise ask an unbounded input for a small gain
ROW_EFFORT = 5.0
#: the barriers keep the clearance and this much more [m]: what a held period, the rows'
#: first-order geometry and stage 4 (which gives way on a clearance before the path) take
#: back, as the joints' position limits keep a margin
CLEARANCE_MARGIN = 0.005
_GOLDEN = 0.5 * (math.sqrt(5.0) - 1.0)
_SEARCH_STEPS = 32  # golden-section steps: the segment's parameter to 2e-7 of its length


@dataclass(frozen=True)
class Obstacle:
    """One obstacle (scenario ``[[obstacles]]``). Lengths [m], the yaw [rad].

    Attributes:
        shape: "cylinder" (vertical axis), "box" or "sphere".
        center: [x, y, z] of its middle.
        radius: cylinder and sphere.
        height: cylinder.
        size: box, [lx, ly, lz].
        yaw: box, about the vertical.
        velocity: [vx, vy] [m/s] for one that moves (its center at time t is center + v t).
    """

    shape: str
    center: tuple[float, float, float]
    radius: float | None = None
    height: float | None = None
    size: tuple[float, float, float] | None = None
    yaw: float = 0.0
    velocity: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ConfigError("shape", self.shape, f"valid shapes are {', '.join(SHAPES)}")
        object.__setattr__(
            self, "center", finite_vector(self.center, "center", 3, "3 finite numbers")
        )
        object.__setattr__(
            self, "velocity", finite_vector(self.velocity, "velocity", 2, "2 finite numbers")
        )
        needs = {"cylinder": ("radius", "height"), "sphere": ("radius",), "box": ("size",)}
        for key in needs[self.shape]:
            if getattr(self, key) is None:
                what = " and ".join(needs[self.shape])
                raise ConfigError(key, detail=f"missing; a {self.shape} needs {what} [m]")
        for key in ("radius", "height", "size"):  # one its shape does not read: refused
            value = getattr(self, key)
            if value is not None and key not in needs[self.shape]:
                takes = " and ".join(needs[self.shape])
                raise ConfigError(key, value, f"a {self.shape} takes {takes} [m], not {key}: "
                                  "remove it, or give the shape that has it")  # fmt: skip
        for key in ("radius", "height"):
            value = getattr(self, key)
            if key in needs[self.shape]:
                if not (is_number(value) and value > 0):
                    raise ConfigError(key, value, "expected a positive size [m]")
                object.__setattr__(self, key, float(value))
        if self.size is not None and "size" in needs[self.shape]:
            size = finite_vector(self.size, "size", 3, "3 finite numbers")
            if min(size) <= 0.0:
                raise ConfigError("size", list(self.size), "expected three positive sizes [m]")
            object.__setattr__(self, "size", size)
        if not is_number(self.yaw):
            raise ConfigError("yaw", self.yaw, "expected a finite angle")

    @property
    def half_extents(self) -> tuple[float, float, float]:
        """Half its size along its own axes [m] (a cylinder's and a sphere's radius in x, y)."""
        if self.shape == "box":
            assert self.size is not None
            return (0.5 * self.size[0], 0.5 * self.size[1], 0.5 * self.size[2])
        assert self.radius is not None
        half_height = 0.5 * self.height if self.shape == "cylinder" and self.height else self.radius
        return (self.radius, self.radius, half_height)


class ObstacleData(NamedTuple):
    """The obstacles and the robot's parts as the compiled step reads them."""

    kind: np.ndarray  # (k,) int: CYLINDER, BOX, SPHERE
    center: np.ndarray  # (k, 3) [m] at t = 0
    half: np.ndarray  # (k, 3) half extents [m]
    yaw: np.ndarray  # (k,) [rad]
    velocity: np.ndarray  # (k, 2) [m/s]
    clearance: float  # [m]
    rate: float  # k of the barriers [1/s]
    base_length: float  # [m] (0: no base part, a fixed base)
    base_width: float
    base_height: float
    link_radius: float  # [m]
    # the arm's chain, for its capsules' ends (:func:`chain_points`)
    chain_rotation: np.ndarray  # (n, 3, 3) each joint's placement in its parent
    chain_translation: np.ndarray  # (n, 3) [m]
    chain_axis: np.ndarray  # (n, 3) each joint's axis in its own frame
    chain_prismatic: np.ndarray  # (n,) bool
    tool: np.ndarray  # (3,) the end-effector in the last joint's frame [m]


class ObstacleWork(NamedTuple):
    """Each (part, obstacle) pair's terms at the step (pair = part · k + obstacle; part 0 the
    base, part i + 1 the arm's segment i), the points the arm's segments run between, and the
    closest points for the log."""

    points: np.ndarray  # (n + 1, 3): the joints' origins and the end-effector, arm root [m]
    jacobian: np.ndarray  # (6, n) Pinocchio's joint Jacobians (a view of its data.J)
    jacobian_rate: np.ndarray  # (6, n) their rate (data.dJ)
    h: np.ndarray  # (P,) distance − clearance [m]; +inf for an inactive pair
    hdot: np.ndarray  # (P,) [m/s]
    drift: np.ndarray  # (P,) nᵀp̈ with u = 0 [m/s²]
    g_q: np.ndarray  # (P, n): nᵀp̈ = g_q q̈ + g_b u_b + g_s γ_s + drift
    g_b: np.ndarray  # (P, δb)
    g_s: np.ndarray  # (P, δs)
    distance: np.ndarray  # (1,): the smallest distance this step (all pairs, active or not)


def obstacle_data(obstacles: list[Obstacle], clearance: float, rate: float,
                  footprint: tuple[float, float] | None, base_height: float,
                  link_radius: float, arm) -> ObstacleData:  # fmt: skip
    """The step's record of ``obstacles`` for a robot whose base has ``footprint`` (None: a
    fixed base, no base part) and whose ``arm`` (a serial :class:`~pathfollow.robot.Arm`)
    gives the capsules."""
    import pinocchio as pin

    k = len(obstacles)
    length, width = footprint if footprint is not None else (0.0, 0.0)
    model = arm.model
    n = model.njoints - 1
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    rotation, translation = np.zeros((n, 3, 3)), np.zeros((n, 3))
    axis, prismatic = np.zeros((n, 3)), np.zeros(n, bool)
    for i in range(1, n + 1):
        placement = model.jointPlacements[i]
        rotation[i - 1], translation[i - 1] = placement.rotation, placement.translation
        S = np.array(data.joints[i].S).ravel()
        prismatic[i - 1] = bool(arm.prismatic[i - 1])
        axis[i - 1] = S[:3] if prismatic[i - 1] else S[3:]
    tool = np.array(model.frames[arm.frame_id].placement.translation, float)
    return ObstacleData(
        np.array([SHAPES.index(o.shape) for o in obstacles], np.int64),
        np.array([o.center for o in obstacles], float).reshape(k, 3),
        np.array([o.half_extents for o in obstacles], float).reshape(k, 3),
        np.array([o.yaw for o in obstacles], float),
        np.array([o.velocity for o in obstacles], float).reshape(k, 2),
        float(clearance), float(rate), float(length), float(width), float(base_height),
        float(link_radius), rotation, translation, axis, prismatic, tool,
    )  # fmt: skip


def obstacle_work(k: int, n: int, db: int, ds: int, jacobian: np.ndarray,
                  jacobian_rate: np.ndarray) -> ObstacleWork:  # fmt: skip
    pairs = (n + 1) * k
    return ObstacleWork(
        np.zeros((n + 1, 3)), jacobian, jacobian_rate, np.full(pairs, np.inf), np.zeros(pairs),
        np.zeros(pairs), np.zeros((pairs, n)), np.zeros((pairs, db)), np.zeros((pairs, ds)),
        np.full(1, np.inf),
    )  # fmt: skip


def pair_names(obstacles: list[Obstacle], n: int) -> list[str]:
    """Each pair's name, in the pairs' order: ``"obstacle 1 (cylinder) and the base"``."""
    parts = ["the base"] + [f"arm segment {i + 1}" for i in range(n)]
    return [f"obstacle {j + 1} ({o.shape}) and {part}" for part in parts
            for j, o in enumerate(obstacles)]  # fmt: skip


# ------------------------------------------------------------------ geometry


@nb.njit(cache=True, error_model="numpy")
def chain_points(obs, q, out):
    """Each joint's origin and the end-effector in the arm root [m] at q, into ``out``
    (n + 1, 3): the chain's placements composed with its joints' motions, as Pinocchio's
    forward kinematics does (a test holds the two to 1e-12). Pinocchio has these after its
    pass, but hands them to Python one joint at a time (0.7 µs each: 6 µs a step for
    TIAGo's arm)."""
    n = q.shape[0]
    R = np.eye(3)
    o = np.zeros(3)
    step = np.empty((3, 3))
    for i in range(n):
        P, t, w = obs.chain_rotation[i], obs.chain_translation[i], obs.chain_axis[i]
        for r in range(3):  # o_i = o_parent + R_parent t
            o[r] += R[r, 0] * t[0] + R[r, 1] * t[1] + R[r, 2] * t[2]
        if obs.chain_prismatic[i]:  # and the slide along its axis
            for r in range(3):
                shift = 0.0
                for c in range(3):
                    shift += R[r, c] * (P[c, 0] * w[0] + P[c, 1] * w[1] + P[c, 2] * w[2])
                o[r] += shift * q[i]
            for r in range(3):
                for c in range(3):
                    step[r, c] = P[r, c]
        else:  # R_i = R_parent P Rot(w, q_i) (Rodrigues)
            cq, sq = math.cos(q[i]), math.sin(q[i])
            rot = np.empty((3, 3))
            for r in range(3):
                for c in range(3):
                    rot[r, c] = (1.0 - cq) * w[r] * w[c] + (cq if r == c else 0.0)
            rot[0, 1] -= sq * w[2]
            rot[0, 2] += sq * w[1]
            rot[1, 0] += sq * w[2]
            rot[1, 2] -= sq * w[0]
            rot[2, 0] -= sq * w[1]
            rot[2, 1] += sq * w[0]
            for r in range(3):
                for c in range(3):
                    step[r, c] = P[r, 0] * rot[0, c] + P[r, 1] * rot[1, c] + P[r, 2] * rot[2, c]
        Rn = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                Rn[r, c] = R[r, 0] * step[0, c] + R[r, 1] * step[1, c] + R[r, 2] * step[2, c]
        R = Rn
        for r in range(3):
            out[i, r] = o[r]
    tool = obs.tool
    for r in range(3):
        out[n, r] = o[r] + R[r, 0] * tool[0] + R[r, 1] * tool[1] + R[r, 2] * tool[2]


@nb.njit(cache=True, error_model="numpy")
def point_distance(kind, c, half, yaw, px, py, pz, planar, grad):
    """The signed distance from (px, py, pz) to obstacle (kind, centre c, half extents, yaw),
    in the plane when ``planar``; its gradient into ``grad`` (3,)."""
    grad[0] = 0.0
    grad[1] = 0.0
    grad[2] = 0.0
    dx, dy, dz = px - c[0], py - c[1], pz - c[2]
    if planar:
        dz = 0.0
    if kind == BOX:
        cy, sy = math.cos(yaw), math.sin(yaw)
        lx, ly, lz = cy * dx + sy * dy, -sy * dx + cy * dy, dz
        ex, ey = abs(lx) - half[0], abs(ly) - half[1]
        ez = -1e300 if planar else abs(lz) - half[2]
        ox, oy, oz = max(ex, 0.0), max(ey, 0.0), max(ez, 0.0)
        outside = math.sqrt(ox * ox + oy * oy + oz * oz)
        if outside > 0.0:
            gx, gy, gz = ox / outside, oy / outside, oz / outside
            value = outside
        else:  # inside: the nearest face
            gx, gy, gz = 0.0, 0.0, 0.0
            value = max(ex, ey, ez)
            if value == ex:
                gx = 1.0
            elif value == ey:
                gy = 1.0
            else:
                gz = 1.0
        gx = gx if lx >= 0.0 else -gx
        gy = gy if ly >= 0.0 else -gy
        gz = gz if lz >= 0.0 else -gz
        grad[0] = cy * gx - sy * gy
        grad[1] = sy * gx + cy * gy
        grad[2] = gz
        return value
    if kind == SPHERE or planar:
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if r > 0.0:
            grad[0], grad[1], grad[2] = dx / r, dy / r, dz / r
        else:
            grad[2] = 1.0
        return r - half[0]
    # a vertical cylinder with flat ends
    radial = math.sqrt(dx * dx + dy * dy)
    er, ez = radial - half[0], abs(dz) - half[2]
    ux, uy = (dx / radial, dy / radial) if radial > 0.0 else (1.0, 0.0)
    sz = 1.0 if dz >= 0.0 else -1.0
    if er > 0.0 and ez > 0.0:
        value = math.sqrt(er * er + ez * ez)
        grad[0], grad[1], grad[2] = ux * er / value, uy * er / value, sz * ez / value
        return value
    if er >= ez:
        grad[0], grad[1] = ux, uy
        return er
    grad[2] = sz
    return ez


@nb.njit(cache=True, error_model="numpy")
def segment_distance(kind, c, half, yaw, a, b, planar, grad):
    """The smallest signed distance from the segment a → b to the obstacle: returns (it, the
    segment's parameter t there); the gradient at that point into ``grad``."""
    lo, hi = 0.0, 1.0
    x1 = hi - _GOLDEN * (hi - lo)
    x2 = lo + _GOLDEN * (hi - lo)
    f1 = point_distance(kind, c, half, yaw, a[0] + x1 * (b[0] - a[0]), a[1] + x1 * (b[1] - a[1]),
                        a[2] + x1 * (b[2] - a[2]), planar, grad)  # fmt: skip
    f2 = point_distance(kind, c, half, yaw, a[0] + x2 * (b[0] - a[0]), a[1] + x2 * (b[1] - a[1]),
                        a[2] + x2 * (b[2] - a[2]), planar, grad)  # fmt: skip
    for _ in range(_SEARCH_STEPS):
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - _GOLDEN * (hi - lo)
            f1 = point_distance(kind, c, half, yaw, a[0] + x1 * (b[0] - a[0]),
                                a[1] + x1 * (b[1] - a[1]), a[2] + x1 * (b[2] - a[2]), planar,
                                grad)  # fmt: skip
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + _GOLDEN * (hi - lo)
            f2 = point_distance(kind, c, half, yaw, a[0] + x2 * (b[0] - a[0]),
                                a[1] + x2 * (b[1] - a[1]), a[2] + x2 * (b[2] - a[2]), planar,
                                grad)  # fmt: skip
    best, at = f1, x1
    for t in (0.0, 1.0, x2):  # (the ends: a minimum there is not bracketed inside)
        f = point_distance(kind, c, half, yaw, a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]),
                           a[2] + t * (b[2] - a[2]), planar, grad)  # fmt: skip
        if f < best:
            best, at = f, t
    point_distance(kind, c, half, yaw, a[0] + at * (b[0] - a[0]), a[1] + at * (b[1] - a[1]),
                   a[2] + at * (b[2] - a[2]), planar, grad)  # fmt: skip
    return best, at


@nb.njit(cache=True, error_model="numpy")
def footprint_distance(kind, c, half, yaw, base, length, width, grad, witness):
    """The signed distance in the plane from the base's footprint (a length × width rectangle
    about the base pose (x, y, θ)) to the obstacle's footprint (a circle, or a box's turned
    rectangle); the gradient (pointing from the obstacle to the base) into ``grad`` and the
    base's closest point (world) into ``witness``. Between two rectangles the distance is a
    vertex's (the closest points of two convex polygons apart include a vertex)."""
    ct, st = math.cos(base[2]), math.sin(base[2])
    inner = np.empty(3)
    scratch = np.empty(3)
    box_half = np.array([0.5 * length, 0.5 * width, 1.0])
    base_c = np.array([base[0], base[1], 0.0])
    if kind != BOX:  # the circle's centre against the base's rectangle
        d = point_distance(BOX, base_c, box_half, base[2], c[0], c[1], 0.0, True, inner)
        # the base's closest point: the centre moved back along the gradient
        witness[0] = c[0] - inner[0] * d
        witness[1] = c[1] - inner[1] * d
        witness[2] = 0.0
        grad[0], grad[1], grad[2] = -inner[0], -inner[1], 0.0
        return d - half[0]
    best = np.inf
    for sx in (-1.0, 1.0):  # the base's corners against the box
        for sy in (-1.0, 1.0):
            px = base[0] + ct * sx * 0.5 * length - st * sy * 0.5 * width
            py = base[1] + st * sx * 0.5 * length + ct * sy * 0.5 * width
            d = point_distance(BOX, c, half, yaw, px, py, 0.0, True, scratch)
            if d < best:
                best = d
                witness[0], witness[1], witness[2] = px, py, 0.0
                grad[0], grad[1], grad[2] = scratch[0], scratch[1], 0.0
    cy, sy_ = math.cos(yaw), math.sin(yaw)
    for sx in (-1.0, 1.0):  # the box's corners against the base
        for sy in (-1.0, 1.0):
            px = c[0] + cy * sx * half[0] - sy_ * sy * half[1]
            py = c[1] + sy_ * sx * half[0] + cy * sy * half[1]
            d = point_distance(BOX, base_c, box_half, base[2], px, py, 0.0, True, scratch)
            if d < best:
                best = d
                witness[0], witness[1], witness[2] = px - scratch[0] * d, py - scratch[1] * d, 0.0
                grad[0], grad[1], grad[2] = -scratch[0], -scratch[1], 0.0
    return best


@nb.njit(cache=True, error_model="numpy")
def _surely_far(c, half, a, b, radius, kept):
    """Whether the segment a → b (with ``radius``) is beyond the activation distance of the
    obstacle for certain: their bounding spheres are."""
    mx, my, mz = 0.5 * (a[0] + b[0]) - c[0], 0.5 * (a[1] + b[1]) - c[1], 0.5 * (a[2] + b[2]) - c[2]
    lx, ly, lz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    bound = math.sqrt(half[0] * half[0] + half[1] * half[1] + half[2] * half[2])
    gap = math.sqrt(mx * mx + my * my + mz * mz) - 0.5 * math.sqrt(lx * lx + ly * ly + lz * lz)
    return gap - bound - radius - kept > ACTIVATION_DISTANCE


@nb.njit(cache=True, error_model="numpy")
def _arm_to_world(p, base, ct, st, mount_r, mount_t, out):
    """A point ``p`` of the arm root in the world: through the mount into the base, then by
    the base pose (x, y, θ) (cos θ, sin θ given) into the world."""
    bx = mount_r[0, 0] * p[0] + mount_r[0, 1] * p[1] + mount_r[0, 2] * p[2] + mount_t[0]
    by = mount_r[1, 0] * p[0] + mount_r[1, 1] * p[1] + mount_r[1, 2] * p[2] + mount_t[1]
    out[0] = base[0] + ct * bx - st * by
    out[1] = base[1] + st * bx + ct * by
    out[2] = mount_r[2, 0] * p[0] + mount_r[2, 1] * p[1] + mount_r[2, 2] * p[2] + mount_t[2]


@nb.njit(cache=True, error_model="numpy")
def _barrier_value(obs, work, pair):
    """A pair's barrier with u = 0 and q̈ = 0: drift + k h for the base's (first order),
    drift + 2k ḣ + k² h for the arm's."""
    h, k = work.h[pair], obs.rate
    if pair < obs.kind.shape[0]:  # the base's pairs come first
        return work.drift[pair] + k * h
    return work.drift[pair] + 2.0 * k * work.hdot[pair] + k * k * h


# ------------------------------------------------------------------ the step's terms


@nb.njit(cache=True, error_model="numpy")
def obstacle_terms(obs, work, t, base, psi, gamma_b, rho, dt, S, dS, dq, mount_r, mount_t,
                   arm_parts):  # fmt: skip
    """Every pair's h, ḣ and nᵀp̈ = drift + g_q q̈ + g_b u_b + g_s γ_s (module docstring) at
    time t [s], for the base pose (x, y, θ), steering ψ, γ_b, Σ(ψ) and ∂Σ/∂ψ (``S``, ``dS``),
    q̇, and the arm's points and Jacobians in ``work`` (read only when ``arm_parts``). The
    base's pairs (the first k) hold instead ḣ after the period dt [s] = drift + g_b u_b +
    g_s γ_s (first order)."""
    k = obs.kind.shape[0]
    n = dq.shape[0]
    db = gamma_b.shape[0]
    ds = psi.shape[0]
    th = base[2]
    ct, st = math.cos(th), math.sin(th)
    nu = np.zeros(3)  # (v_x, v_y, ω) of the base, in its frame
    for i in range(3):
        for j in range(db):
            nu[i] += S[i, j] * gamma_b[j]
    nu_dot0 = np.zeros(3)  # ν̇ with u = 0: Σ ρ γ_b
    for i in range(3):
        for j in range(db):
            nu_dot0[i] += S[i, j] * rho * gamma_b[j]
    grad = np.empty(3)
    a = np.empty(3)
    b = np.empty(3)
    c = np.empty(3)
    r = np.empty(3)  # the part's point in the base frame
    witness = np.empty(3)  # the part's closest point (world)
    rd = np.empty(3)  # its rate in the base frame (the arm's motion)
    rdd = np.empty(3)  # its acceleration in the base frame with q̈ = 0 (J̇q̇)
    jp = np.empty((3, n))  # its Jacobian in the arm root
    lowest = np.inf
    for part in range(n + 1):
        if part == 0 and obs.base_length <= 0.0:
            for j in range(k):
                work.h[j] = np.inf
            continue
        if part > 0 and not arm_parts:
            for j in range(k):
                work.h[part * k + j] = np.inf
            continue
        radius = obs.link_radius
        if part > 0:  # the arm's segment in the world (the base's footprint: below)
            i = part - 1
            _arm_to_world(work.points[i], base, ct, st, mount_r, mount_t, a)
            _arm_to_world(work.points[i + 1], base, ct, st, mount_r, mount_t, b)
        for j in range(k):
            pair = part * k + j
            c[0] = obs.center[j, 0] + obs.velocity[j, 0] * t
            c[1] = obs.center[j, 1] + obs.velocity[j, 1] * t
            c[2] = obs.center[j, 2]
            half = obs.half[j]
            planar = part == 0
            if planar and c[2] - half[2] > obs.base_height:  # above the base
                work.h[pair] = np.inf
                continue
            if planar:
                dist = footprint_distance(
                    obs.kind[j],
                    c,
                    half,
                    obs.yaw[j],
                    base,
                    obs.base_length,
                    obs.base_width,
                    grad,
                    witness,
                )
                at = 0.0
            elif _surely_far(c, half, a, b, radius, obs.clearance + CLEARANCE_MARGIN):
                work.h[pair] = np.inf  # (no row: the bounding spheres are far apart)
                continue
            else:
                dist, at = segment_distance(obs.kind[j], c, half, obs.yaw[j], a, b, False, grad)
                dist -= radius
                for m in range(3):
                    witness[m] = a[m] + at * (b[m] - a[m])
            lowest = min(lowest, dist)
            h = dist - obs.clearance - CLEARANCE_MARGIN
            if h > ACTIVATION_DISTANCE:
                work.h[pair] = np.inf
                continue
            # the part's point at the closest place, in the base frame, with its motion
            px = witness[0] - base[0]
            py = witness[1] - base[1]
            r[0], r[1], r[2] = ct * px + st * py, -st * px + ct * py, witness[2]
            for m in range(3):
                rd[m] = 0.0
                rdd[m] = 0.0
            for col in range(n):
                work.g_q[pair, col] = 0.0
            if part > 0:  # a point of the arm's body i: moved by joints 0 … i
                i = part - 1
                p0, p1 = work.points[i], work.points[i + 1]
                proot = np.empty(3)
                for m in range(3):
                    proot[m] = p0[m] + at * (p1[m] - p0[m])
                J, dJ = work.jacobian, work.jacobian_rate
                vroot = np.zeros(3)
                for col in range(n):
                    if col <= i:
                        wx, wy, wz = J[3, col], J[4, col], J[5, col]
                        jp[0, col] = J[0, col] + wy * proot[2] - wz * proot[1]
                        jp[1, col] = J[1, col] + wz * proot[0] - wx * proot[2]
                        jp[2, col] = J[2, col] + wx * proot[1] - wy * proot[0]
                    else:
                        jp[0, col], jp[1, col], jp[2, col] = 0.0, 0.0, 0.0
                    for m in range(3):
                        vroot[m] += jp[m, col] * dq[col]
                aroot = np.zeros(3)  # J̇_P q̇
                for col in range(i + 1):
                    wx, wy, wz = J[3, col], J[4, col], J[5, col]
                    ax, ay, az = dJ[3, col], dJ[4, col], dJ[5, col]
                    aroot[0] += (dJ[0, col] + ay * proot[2] - az * proot[1]
                                 + wy * vroot[2] - wz * vroot[1]) * dq[col]  # fmt: skip
                    aroot[1] += (dJ[1, col] + az * proot[0] - ax * proot[2]
                                 + wz * vroot[0] - wx * vroot[2]) * dq[col]  # fmt: skip
                    aroot[2] += (dJ[2, col] + ax * proot[1] - ay * proot[0]
                                 + wx * vroot[1] - wy * vroot[0]) * dq[col]  # fmt: skip
                for m in range(3):
                    for l in range(3):
                        rd[m] += mount_r[m, l] * vroot[l]
                        rdd[m] += mount_r[m, l] * aroot[l]
            # n in the base frame
            nx, ny, nz = ct * grad[0] + st * grad[1], -st * grad[0] + ct * grad[1], grad[2]
            if planar:
                nz = 0.0
            w = nu[2]
            # ṗ = R(θ)(ν_lin + ω ẑ×r + ṙ), the obstacle's velocity taken off
            vx = nu[0] - w * r[1] + rd[0]
            vy = nu[1] + w * r[0] + rd[1]
            vz = rd[2]
            hdot = nx * vx + ny * vy + nz * vz
            hdot -= grad[0] * obs.velocity[j, 0] + grad[1] * obs.velocity[j, 1]
            # nᵀp̈ = m_ν·ν̇ + nᵀ(r̈ + 2ω ẑ×ṙ + ω ẑ×ν_lin + ω² ẑ×(ẑ×r)), r̈ = R_m(J_P q̈ + J̇_P q̇)
            m0, m1, m2 = nx, ny, -nx * r[1] + ny * r[0]  # G(r)ᵀ n
            drift = nx * (rdd[0] - 2.0 * w * rd[1] - w * nu[1] - w * w * r[0])
            drift += ny * (rdd[1] + 2.0 * w * rd[0] + w * nu[0] - w * w * r[1])
            drift += nz * rdd[2]
            drift += m0 * nu_dot0[0] + m1 * nu_dot0[1] + m2 * nu_dot0[2]
            for col in range(db):
                work.g_b[pair, col] = m0 * S[0, col] + m1 * S[1, col] + m2 * S[2, col]
            for e in range(ds):  # ν̇ gains (∂Σ/∂ψ γ_b) γ_s
                acc = 0.0
                for col in range(db):
                    acc += (m0 * dS[e, 0, col] + m1 * dS[e, 1, col] + m2 * dS[e, 2, col]) * gamma_b[
                        col
                    ]
                work.g_s[pair, e] = acc
            if part == 0:  # first order: ḣ after the period, γ_b by eq. (8) with u_b held
                hold = dt if dt > 0.0 else 1.0 / obs.rate
                decay = math.exp(rho * hold)
                reach = (decay - 1.0) / rho if rho != 0.0 else hold
                drift = -(grad[0] * obs.velocity[j, 0] + grad[1] * obs.velocity[j, 1])
                for col in range(db):
                    drift += work.g_b[pair, col] * decay * gamma_b[col]
                    work.g_b[pair, col] *= reach
                for e in range(ds):  # ψ after the period: ψ + dt γ_s
                    work.g_s[pair, e] *= hold
            if part > 0:
                for col in range(n):
                    g = 0.0
                    for m in range(3):
                        nm = nx if m == 0 else (ny if m == 1 else nz)
                        for l in range(3):
                            g += nm * mount_r[m, l] * jp[l, col]
                    work.g_q[pair, col] = g
            work.h[pair] = h
            work.hdot[pair] = hdot
            work.drift[pair] = drift
    work.distance[0] = lowest


@nb.njit(cache=True, error_model="numpy")
def passes_an_obstacle(obs, work, qdd, u, n, db, tol):
    """Whether u (with its q̈) breaks an obstacle's barrier row (or one that
    :func:`obstacle_rows` relaxes: the QP decides)."""
    for pair in range(work.h.shape[0]):
        if work.h[pair] == np.inf:
            continue
        value = _barrier_value(obs, work, pair)
        for col in range(n):
            value += work.g_q[pair, col] * qdd[col]
        for col in range(db):
            value += work.g_b[pair, col] * u[n + col]
        for e in range(work.g_s.shape[1]):
            value += work.g_s[pair, e] * u[n + db + e]
        if value < -tol:
            return True
    return False


@nb.njit(cache=True, error_model="numpy")
def obstacle_rows(obs, work, minv, fq, gain, n, db, effort, first, C, d):
    """The pairs' rows C u <= d from row ``first`` on: −[g_q M⁻¹A, g_b, g_s] u <=
    drift + g_q fq + 2kḣ + k²h (the base's: −[0, g_b, g_s] u <= drift + k h); an inactive
    pair's row is 0 <= +inf. ``effort`` (ni,) is each input's largest magnitude inside its
    bounds (+inf: unbounded): a row never asks more than all of them together can do along
    it, so that it brakes as hard as the inputs allow instead of making the QP infeasible."""
    ni = C.shape[1]
    ds = work.g_s.shape[1]
    for pair in range(work.h.shape[0]):
        row = first + pair
        for col in range(ni):
            C[row, col] = 0.0
        h = work.h[pair]
        if h == np.inf:
            d[row] = np.inf
            continue
        value = _barrier_value(obs, work, pair)
        for i in range(n):
            value += work.g_q[pair, i] * fq[i]
        d[row] = value
        for col in range(n):
            acc = 0.0
            for i in range(n):
                acc += work.g_q[pair, i] * minv[i, col]
            C[row, col] = -acc * gain[col]
        for col in range(db):
            C[row, n + col] = -work.g_b[pair, col]
        for e in range(ds):
            C[row, n + db + e] = -work.g_s[pair, e]
        reach = 0.0  # the most the bounded inputs can do along the row
        for col in range(ni):
            reach += abs(C[row, col]) * (effort[col] if effort[col] < np.inf else ROW_EFFORT)
        d[row] = max(d[row], -reach)


@nb.njit(cache=True, error_model="numpy")
def _distances(obs, t, base, points, mount_r, mount_t):
    """The smallest distance [m] (negative: overlapping) of each obstacle to the robot at
    base pose (x, y, θ) with the arm's capsule ends ``points`` (arm root)."""
    k = obs.kind.shape[0]
    out = np.full(k, np.inf)
    ct, st = math.cos(base[2]), math.sin(base[2])
    grad = np.empty(3)
    a = np.empty(3)
    c = np.empty(3)
    world = np.empty((points.shape[0], 3))
    for i in range(points.shape[0]):
        _arm_to_world(points[i], base, ct, st, mount_r, mount_t, world[i])
    for j in range(k):
        c[0] = obs.center[j, 0] + obs.velocity[j, 0] * t
        c[1] = obs.center[j, 1] + obs.velocity[j, 1] * t
        c[2] = obs.center[j, 2]
        half = obs.half[j]
        if obs.base_length > 0.0 and c[2] - half[2] <= obs.base_height:
            dist = footprint_distance(obs.kind[j], c, half, obs.yaw[j], base, obs.base_length,
                                      obs.base_width, grad, a)  # fmt: skip
            out[j] = min(out[j], dist)
        for i in range(points.shape[0] - 1):
            dist, _ = segment_distance(obs.kind[j], c, half, obs.yaw[j], world[i], world[i + 1],
                                       False, grad)  # fmt: skip
            out[j] = min(out[j], dist - obs.link_radius)
    return out


def robot_distances(obs: ObstacleData, robot, t: float, q: np.ndarray,
                    base: np.ndarray) -> np.ndarray:  # fmt: skip
    """Each obstacle's distance [m] to the robot's parts (the base's prism, the arm's
    capsules) at time t [s], joints q, base pose (x, y, θ); negative where they overlap."""
    points = robot.arm.link_positions(np.asarray(q, float))
    return _distances(obs, float(t), np.asarray(base, float), points,
                      robot.data.mount_rotation, robot.data.mount_translation)  # fmt: skip


def path_blocked(obs: ObstacleData, path, step: float = 0.005) -> list[tuple[int, float, float]]:
    """The stretches of η1 [m] where the path itself comes closer to an obstacle than the
    clearance and a link's radius (the tool is on the arm's last capsule), at t = 0:
    (obstacle index, η1 from, η1 to)."""
    lo, hi = path.lam_range
    count = max(2, math.ceil(path.length / step) + 1)
    lam = np.linspace(lo, hi, count)
    pts = path.point(lam)
    eta = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))))
    planar = pts.shape[1] < 3  # (a planar output: the distance in the plane)
    if planar:
        pts = np.column_stack((pts, np.zeros(len(pts))))
    keep_out = obs.clearance + obs.link_radius
    grad = np.empty(3)
    out = []
    for j in range(obs.kind.shape[0]):
        inside = np.array([
            point_distance(obs.kind[j], obs.center[j], obs.half[j], obs.yaw[j], p[0], p[1], p[2],
                           planar, grad) < keep_out
            for p in pts
        ])  # fmt: skip
        if not inside.any():
            continue
        edges = np.flatnonzero(np.diff(np.concatenate(([0], inside.astype(int), [0]))))
        for start, stop in zip(edges[::2], edges[1::2], strict=True):
            out.append((j, float(eta[start]), float(eta[stop - 1])))
    return out
