"""The ``Path`` facade: waypoints in, a spline with a moving frame and a chart out."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ..compiled import bind
from ..errors import PathError, shown, shown_point
from ..layout import size, slices
from .chart import CHART_FIELDS, ChartData, chart_kernel, chart_offsets, frame_kernel
from .frames import FRAMES, FRENET, ROTATION_MINIMIZING, transported_normals
from .projection import closest_point, coarse_samples
from .spline import DEGREE, Spline, evaluate, fit_quintic

#: ``Path.from_waypoints``'s frame that picks one: Frenet where the curve is framed, else
#: rotation-minimizing
AUTO = "auto"
CHOICES = (*FRAMES, AUTO)


class UnframedCurveError(PathError):
    """A curve the Frenet frame cannot describe (Assumption 3.1 fails somewhere on it)."""


FRAMING_TOLERANCE = 1e-4  # smallest allowed dimensionless curvature ‖ē_j‖ L^{j−1} / ‖σ'‖^j
_FRAMING_SAMPLES_PER_SEGMENT = 8


@dataclass(slots=True)
class Chart:
    """The path chart at one output point (see :mod:`pathfollow.path.chart`); the fields are
    :data:`pathfollow.path.chart.CHART_FIELDS`, in the paper's names.

    Attributes:
        lam: λ*, the closest-point parameter (unwrapped on closed paths) [m].
        eta1: η1, arc length travelled along the path (eq. 15) [m].
        eta2: η2, tangential speed [m/s].
        xi1: ξ1 (p−1,), transversal positions (eq. 17) [m].
        xi2: ξ2 (p−1,), transversal velocities [m/s].
        jacobian: Dφ(y) (p, p), derivative of (η1, ξ1) with respect to y.
        drift: D²φ(y)[ẏ, ẏ] (p,), so that (η̈1, ξ̈1) = jacobian @ ÿ + drift.
        in_tube: False where |κξ| >= 1 and the chart is singular.
        tube_margin: D / ‖σ'‖², which is 1 − κξ¹ for the Frenet frame.
    """

    lam: float
    eta1: float
    eta2: float
    xi1: np.ndarray
    xi2: np.ndarray
    jacobian: np.ndarray
    drift: np.ndarray
    in_tube: bool
    tube_margin: float


class Path:
    """A C⁴ quintic spline path in R^p with a moving frame and the chart around it.

    Build it with :meth:`from_waypoints`. The parameter λ is (close to) arc length in metres.
    """

    def __init__(self, spline: Spline, frame: str, waypoints: np.ndarray):
        self.spline = spline
        #: the frame the chart uses, ``"frenet"`` or ``"rotation-minimizing"``
        self.frame_name = frame
        self.waypoints = waypoints
        self._mode = FRENET if frame == "frenet" else ROTATION_MINIMIZING
        normals = transported_normals(spline) if self._mode == ROTATION_MINIMIZING else None
        if normals is None:
            self._nx, self._ncoeffs = spline.x, np.zeros((1, DEGREE + 1, 1))
        else:
            self._nx, self._ncoeffs = normals.x, normals.coeffs
        self._offsets = chart_offsets(spline.dim)
        self._chart: Any = None
        self._size = size(CHART_FIELDS, spline.dim)
        self._slices = slices(CHART_FIELDS, spline.dim)
        self._jac_shape = (spline.dim, spline.dim)
        self._samples = coarse_samples(spline)
        self.data = ChartData(spline.x, spline.coeffs, spline.arc, float(spline.period),
                              self._mode, self._nx, self._ncoeffs)  # fmt: skip
        if self._mode == FRENET:
            self._check_framed()

    # ----------------------------------------------------------------- construction

    @classmethod
    def from_waypoints(cls, points: npt.ArrayLike, closed: bool = False, frame: str = AUTO) -> Path:
        """Fit the path through ``points`` (M, p), p >= 2, in metres.

        Args:
            points: waypoints, one per row. A closed path repeats the first one at the end.
            closed: periodic spline (λ wraps, laps are counted).
            frame: ``"frenet"`` (eq. 16, last vector by orientation: the paper's, which needs
                a framed curve, Assumption 3.1), ``"rotation-minimizing"`` (needs only
                σ' ≠ 0: straight strokes and inflections are fine) or ``"auto"`` (the
                default): the Frenet frame where the curve is framed, else the
                rotation-minimizing one. :attr:`frame_name` is the frame chosen.

        Raises:
            PathError: wrong shape, too few or non-finite waypoints, repeated consecutive
                waypoints, a closed path whose ends differ, an unknown frame, or a curve the
                Frenet frame cannot describe (``frame="frenet"``).
        """
        if not isinstance(closed, bool | np.bool_):
            raise PathError("closed", detail=f"got {closed!r}; expected True or False")
        pts = _check_waypoints(points, bool(closed))
        if frame not in CHOICES:
            raise PathError("frame", detail=f"got {frame!r}; valid frames are "
                            f"{', '.join(CHOICES)}")  # fmt: skip
        if frame == "frenet" and pts.shape[1] > 4:
            raise PathError(
                "frame",
                detail=f"'frenet' needs p <= 4 (the quintic has 5 derivatives), got p = "
                f"{pts.shape[1]}; use frame='rotation-minimizing'",
            )
        spline = fit_quintic(pts, closed)
        _check_regular(spline, pts)
        if frame != AUTO:
            return cls(spline, frame, pts)
        if pts.shape[1] <= 4:
            try:
                return cls(spline, "frenet", pts)
            except UnframedCurveError:
                pass
        return cls(spline, "rotation-minimizing", pts)

    def _check_framed(self) -> None:
        """Assumption 3.1, as far as the frame uses it: σ', …, σ^(p−1) independent."""
        p = self.dim
        if p == 2:
            return
        x = self.spline.x
        sub = np.linspace(0.0, 1.0, _FRAMING_SAMPLES_PER_SEGMENT + 1)[:-1]
        lam = (x[:-1, None] + np.diff(x)[:, None] * sub[None, :]).ravel()
        lam = np.concatenate((lam, x[-1:]))
        derivs = [evaluate(self.spline, lam, k) for k in range(1, p)]
        speed = np.linalg.norm(derivs[0], axis=1)
        basis = [derivs[0] / speed[:, None]]
        worst, where = np.inf, 0
        for j in range(1, p - 1):
            w = derivs[j].copy()
            for b in basis:
                w -= np.sum(w * b, axis=1, keepdims=True) * b
            norm = np.linalg.norm(w, axis=1)
            measure = norm * self.length**j / speed ** (j + 1)
            e = w / np.maximum(norm, 1e-300)[:, None]
            # a zero between two samples shows as e_j turning by more than 90° between them
            flips = np.flatnonzero(np.sum(e[1:] * e[:-1], axis=1) < 0.0)
            measure[flips] = 0.0
            k = int(np.argmin(measure))
            if measure[k] < worst:
                worst, where = measure[k], k
            basis.append(e)
        if worst < FRAMING_TOLERANCE:
            at = float(lam[where])
            near = int(np.argmin(np.abs(x - at)))
            raise UnframedCurveError(
                "frame",
                detail=f"'frenet' needs a framed curve (Assumption 3.1), but σ', …, σ^({p - 1})"
                f" are dependent at λ = {at:.4g} m, near waypoint {near} "
                f"{shown_point(self.waypoints[near])} (a straight stretch "
                f"or an inflection); use frame='rotation-minimizing'",
            )

    # ------------------------------------------------------------------- geometry

    @property
    def dim(self) -> int:
        """p, the dimension of the output space."""
        return self.spline.dim

    @property
    def length(self) -> float:
        """Total arc length [m] (one lap for a closed path)."""
        return self.spline.length

    @property
    def closed(self) -> bool:
        return self.spline.period > 0.0

    def overshoot(self) -> tuple[float, float, int]:
        """How far the spline strays from the straight segments between the waypoints:
        (the largest share of a segment's length, that distance [m], the segment's first
        waypoint). An interpolating quintic overshoots where waypoints are few and the path
        turns sharply (six waypoints of a raster, 1 m passes 5 cm apart, made a curve 1.9 m
        off them); a loop through a dozen waypoints strays by a tenth of a segment."""
        sp, pts = self.spline, self.waypoints
        sub = np.linspace(0.0, 1.0, 17)
        lam = sp.x[:-1, None] + np.diff(sp.x)[:, None] * sub[None, :]  # (segments, 17)
        curve = evaluate(sp, lam.ravel(), 0).reshape(*lam.shape, self.dim)
        start, chord = pts[:-1, None, :], np.diff(pts, axis=0)[:, None, :]
        length = np.linalg.norm(chord[:, 0, :], axis=1)
        along = np.clip(np.sum((curve - start) * chord, axis=2) / length[:, None] ** 2, 0.0, 1.0)
        away = np.max(np.linalg.norm(curve - start - along[..., None] * chord, axis=2), axis=1)
        i = int(np.argmax(away / length))
        return float(away[i] / length[i]), float(away[i]), i

    @property
    def lam_range(self) -> tuple[float, float]:
        """The parameter interval [λ_min, λ_max] of one pass (one lap) [m]."""
        return float(self.spline.x[0]), float(self.spline.x[-1])

    def point(self, lam: npt.ArrayLike, order: int = 0) -> np.ndarray:
        """σ^(order)(λ), order 0..5 (the 5th is piecewise constant); λ scalar or array."""
        if (
            isinstance(order, bool)
            or not isinstance(order, int | np.integer)
            or not 0 <= order <= DEGREE
        ):
            raise PathError(
                "order", detail=f"got {order!r}; valid orders are 0..{DEGREE} (an integer)"
            )
        lam_arr = _real_array(lam, "lam")
        if not np.isfinite(lam_arr).all():
            raise PathError(
                "lam", detail=f"got {shown(lam_arr.ravel())}; every λ must be finite [m]"
            )
        return evaluate(self.spline, lam_arr, int(order))

    def frame(self, lam: float) -> np.ndarray:
        """The frame at λ: (p, p), rows e_1 … e_p, orthonormal, e_1 the unit tangent."""
        return self.frame_jet(lam)[:, 0, :].copy()

    def frame_jet(self, lam: float) -> np.ndarray:
        """(p, 3, p): ``[j, d]`` is the d-th λ-derivative of e_{j+1} at λ."""
        lam = _finite(lam, "lam")
        E = np.empty((self.dim, 3, self.dim))
        frame_kernel(self.data, lam, E)
        return E

    def project(self, y: npt.ArrayLike, guess: float | None = None) -> float:
        """λ*, the closest-point parameter of eq. (14).

        Local Newton from ``guess`` (the previous λ*); a global coarse search first when no
        guess is given. On closed paths the result is unwrapped: it stays continuous with the
        guess across the seam, so laps are counted.
        """
        yv = self._vector(y, "y")
        sp = self.spline
        start = self._global_guess(yv) if guess is None else _finite(guess, "guess")
        lam = closest_point(sp.x, sp.coeffs, sp.period, yv, start, np.empty((6, self.dim)))
        if not math.isfinite(lam):
            self._refuse_non_finite(y=yv)
        return float(lam)

    def chart(self, y: npt.ArrayLike, ydot: npt.ArrayLike, guess: float | None = None) -> Chart:
        """The chart φ at output ``y`` [m] moving at ``ydot`` [m/s]; see :class:`Chart`."""
        yv = self._vector(y, "y")
        vv = self._vector(ydot, "ydot")
        start = self._global_guess(yv) if guess is None else _finite(guess, "guess")
        out = self.chart_array(yv, vv, start)
        lay = self._offsets
        if not math.isfinite(out[lay.eta1] + out[lay.eta2]):  # every input reaches one
            self._refuse_non_finite(y=yv, ydot=vv)
        s = self._slices
        return Chart(
            lam=float(out[lay.lam]), eta1=float(out[lay.eta1]), eta2=float(out[lay.eta2]),
            xi1=out[s["xi1"]], xi2=out[s["xi2"]],
            jacobian=out[s["jacobian"]].reshape(self._jac_shape), drift=out[s["drift"]],
            in_tube=bool(out[lay.in_tube] > 0.5), tube_margin=float(out[lay.tube_margin]),
        )  # fmt: skip

    def chart_array(self, y: np.ndarray, ydot: np.ndarray, guess: float) -> np.ndarray:
        """The chart as one flat array (fields: :data:`pathfollow.path.chart.CHART_FIELDS`)."""
        out = np.empty(self._size)
        args = (self.data, self._offsets, y, ydot, float(guess), out)
        if self._chart is None:  # bound once: numba's per-call typing of the records is slow
            self._chart = bind(chart_kernel, *args, loose=(2, 3))
        self._chart(*args)
        return out

    # ------------------------------------------------------------------- helpers

    def start_parameter(self, y: npt.ArrayLike) -> float:
        """λ where a run whose output starts at ``y`` [m] begins. On a closed path
        :meth:`project`'s. On an open path the earliest of the closest points (each local
        minimum of the distance to the coarse samples, refined) within :data:`START_SLACK`
        of the nearest distance, or :data:`TIE_DISTANCE`: an open path is a stroke with a
        beginning, and one that runs out and back beside itself, or a raster whose passes lie
        millimetres apart, is drawn from its first pass, not from whichever a start 0.2 m away
        happens to be a little nearer (the nearest sample started a three-pass raster 5 mm
        apart on its last pass: a seventh of it drawn)."""
        yv = self._vector(y, "y")
        sp = self.spline
        if sp.period > 0.0:
            return self.project(yv)
        lam, pts = self._samples
        d2 = np.sum((pts - yv) ** 2, axis=1)
        before = np.concatenate(([np.inf], d2[:-1]))
        after = np.concatenate((d2[1:], [np.inf]))
        scratch, found = np.empty((6, self.dim)), []
        for i in np.flatnonzero((d2 <= before) & (d2 <= after)):
            at = closest_point(sp.x, sp.coeffs, sp.period, yv, float(lam[i]), scratch)
            if math.isfinite(at):
                gap = float(np.linalg.norm(self.point(at) - yv))
                found.append((gap, at))
        if not found:
            return self.project(yv)  # (it says which input is not finite)
        nearest = min(gap for gap, _ in found)
        within = nearest + max(TIE_DISTANCE, START_SLACK * nearest)
        return float(min(at for gap, at in found if gap <= within))

    def _global_guess(self, y: np.ndarray) -> float:
        """The nearest coarse sample's λ; on a closed path taken into [x0 − L/2, x0 + L/2),
        so that a start just before the seam has a slightly negative η1, not one lap."""
        lam, pts = self._samples
        best = float(lam[int(np.argmin(np.sum((pts - y) ** 2, axis=1)))])
        period = self.spline.period
        if period > 0.0 and best >= self.spline.x[0] + 0.5 * period:
            best -= period
        return best

    def _vector(self, v: npt.ArrayLike, name: str) -> np.ndarray:
        if type(v) is np.ndarray and v.dtype == np.float64 and v.shape == (self.dim,):
            arr = v if v.flags.c_contiguous else np.ascontiguousarray(v)
        else:
            arr = _real_array(v, name)
            if arr.shape != (self.dim,):
                raise PathError(name, detail=f"expected shape ({self.dim},), got {arr.shape}")
            arr = np.ascontiguousarray(arr)
        return arr

    @staticmethod
    def _refuse_non_finite(**inputs: np.ndarray) -> None:
        """Called when a result is not finite: name the input that is not (checking every
        input up front would cost the warm chart a third of its time)."""
        for name, value in inputs.items():
            if not np.isfinite(value).all():
                raise PathError(
                    name, detail=f"got {value.tolist()}; every coordinate must be finite"
                )

    def __repr__(self) -> str:
        kind = "closed" if self.closed else "open"
        return (
            f"Path({kind}, p={self.dim}, {len(self.waypoints)} waypoints, "
            f"length={self.length:.4g} m, frame={self.frame_name!r})"
        )


def _check_regular(spline: Spline, pts: np.ndarray, per_segment: int = 16) -> None:
    """Refuse a curve whose tangent reverses (a cusp: σ' = 0, where the spline through
    waypoints that double back on themselves, a → b → a, turns; no frame is defined there
    and no output passes it at speed: a Panda driven into one left the path by 86 mm). The
    parameter is arc length, so ‖σ'‖ ≈ 1 elsewhere; each local minimum of the sampled
    ‖σ'‖ below a half is refined, and one below :data:`CUSP_SPEED` is refused."""
    sub = np.linspace(0.0, 1.0, per_segment + 1)
    lam = np.unique((spline.x[:-1, None] + np.diff(spline.x)[:, None] * sub[None, :]).ravel())
    v = np.linalg.norm(evaluate(spline, lam, 1), axis=1)
    low = np.flatnonzero((v <= np.roll(v, 1)) & (v <= np.roll(v, -1)) & (v < 0.5))
    if not len(low):
        return
    from scipy.optimize import minimize_scalar

    def speed(at: float) -> float:
        return float(np.linalg.norm(evaluate(spline, np.array([at]), 1)[0]))

    for i in low:
        lo, hi = float(lam[max(int(i) - 1, 0)]), float(lam[min(int(i) + 1, len(lam) - 1)])
        found = minimize_scalar(speed, bounds=(lo, hi), method="bounded",
                                options={"xatol": 1e-10 * max(1.0, spline.length)})  # fmt: skip
        at, least = (float(found.x), float(found.fun)) if found.fun < v[i] else (lam[i], v[i])
        if least < CUSP_SPEED:
            k = int(np.argmin(np.linalg.norm(pts - evaluate(spline, np.array([at]), 0)[0],
                                             axis=1)))  # fmt: skip
            raise PathError(
                "waypoints",
                detail=f"the path turns back on itself at {shown(pts[k])} (waypoints[{k}], "
                f"λ = {at:.4g} m): its tangent reverses there, a cusp, which no output passes "
                "at speed and where no frame is defined; make the turn between two waypoints "
                "a little apart (a hairpin), or end the path there",
            )


def _real_array(value: npt.ArrayLike, name: str) -> np.ndarray:
    """``value`` as a float array; complex numbers, strings and ragged lists refused."""
    try:
        if np.iscomplexobj(value):
            raise TypeError("complex numbers")
        if isinstance(value, str | bytes):
            raise TypeError("a string")
        return np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PathError(name, detail=f"cannot be read as real numbers ({exc})") from None


def _finite(value: object, name: str) -> float:
    if type(value) is float and math.isfinite(value):  # the warm start: a float from λ*
        return value
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise PathError(name, detail=f"got {value!r}; expected a finite λ [m]")
    if not math.isfinite(value):
        raise PathError(name, detail=f"got {float(value)}; expected a finite λ [m]")
    return float(value)


#: the largest |coordinate| of a waypoint [m]: 1000 km is no robot's path, and from about
#: 1e154 m on the segments' squared lengths overflow (the checks below would misreport)
MAX_COORDINATE = 1e6


#: the closest two consecutive waypoints may be [m]: a path scaled down to 1e-9 of a loop ran
#: into a non-finite state (its curvature was 1e9 /m)
MIN_SPACING = 1e-6
#: the least ‖σ'‖ a path may have (λ is arc length: 1 almost everywhere); below it the
#: tangent reverses, a cusp (:func:`_check_regular`; a 2 mm zigzag's turns dip to 0.006)
CUSP_SPEED = 1e-3
#: [m] at a run's start on an open path, closest points nearer the start than this to each
#: other are a tie, which the earliest along the path wins (:meth:`Path.start_parameter`)
TIE_DISTANCE = 1e-6
#: at a run's start on an open path, a closest point this share of the nearest distance
#: farther than it still ties with it (:meth:`Path.start_parameter`)
START_SLACK = 0.1


def _check_waypoints(points: npt.ArrayLike, closed: bool) -> np.ndarray:
    pts = _real_array(points, "waypoints")
    if pts.ndim != 2:
        raise PathError("waypoints", detail=f"expected an (M, p) array, got shape {pts.shape}")
    m, p = pts.shape
    if p < 2:
        raise PathError("waypoints", detail=f"need p >= 2 coordinates per waypoint, got p = {p}")
    need = 4 if closed else 2
    if m < need:
        what = "a closed path needs at least 4 (3 distinct, then the first again)"
        raise PathError(
            "waypoints",
            detail=f"got {m} waypoint(s); " + (what if closed else "an open path needs at least 2"),
        )
    bad = np.argwhere(~np.isfinite(pts))
    if len(bad):
        i, j = (int(v) for v in bad[0])
        raise PathError(
            f"waypoints[{i}][{j}]", detail=f"got {pts[i, j]}; every coordinate must be finite"
        )
    far = np.argwhere(np.abs(pts) > MAX_COORDINATE)
    if len(far):
        i, j = (int(v) for v in far[0])
        raise PathError(
            f"waypoints[{i}][{j}]",
            detail=f"got {pts[i, j]:g}; expected a coordinate within ±{MAX_COORDINATE:g} [m]",
        )
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    scale = max(float(np.max(np.abs(pts))), 1.0)
    if closed and np.linalg.norm(pts[-1] - pts[0]) > 1e-9 * scale:
        raise PathError(
            "waypoints",
            detail=f"a closed path must end where it starts, but waypoints[0] = "
            f"{pts[0].tolist()} and waypoints[{m - 1}] = {pts[-1].tolist()}",
        )
    if closed:
        pts[-1] = pts[0]
    rep = np.flatnonzero(step <= 1e-12 * scale)
    if len(rep):
        i = int(rep[0])
        raise PathError(
            f"waypoints[{i}] and waypoints[{i + 1}]",
            detail=f"repeated consecutive waypoint {pts[i].tolist()}; remove one",
        )
    near = np.flatnonzero(step < MIN_SPACING)
    if len(near):
        i = int(near[0])
        raise PathError(
            f"waypoints[{i}] and waypoints[{i + 1}]",
            detail=f"{step[i]:.3g} m apart; expected at least {MIN_SPACING:g} m (no robot "
            "resolves less, and the spline through them bends by 1/µm and more)",
        )
    if closed and m - 1 < 3:
        raise PathError("waypoints", detail="a closed path needs at least 3 distinct waypoints")
    return pts
