"""The numbers of a run, from its :class:`~pathfollow.sim.result.Result`: the summary
(summary.json), the diagnosis, and the true end-effector against what the controller measured.

What the controller logged (``xi1_*``, ``y_*``, ``speed_error``) is what it computed from its
measurements. The "true" figures come from the plant's own tool (``y_true_*``: MuJoCo's tool
site on the MuJoCo plant), so that a mismatch between the controller's model and the physics
shows as error; only with exact sensing on the controller's own model are the two the same
(then the logged values are used as they are).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..control.constrained import LIMITS_SOFT
from ..control.controller import speed_profile
from .result import Result

#: a steady cross-track error above this is reported in the diagnosis [m]
CROSS_TRACK_LARGE = 0.015
#: a steady rms speed error above this is reported in the diagnosis [m/s]
SPEED_ERROR_LARGE = 0.01
#: a diff-drive base whose output waits on the path with σ_min of β's base columns below this
#: (the tool near the line of its axle) can move the tool only along its heading: the
#: diagnosis says so (a gantry mounted on the axle waited at 0.0003; 0.2 m ahead, 0.20)
AXLE_LINE_SIGMA = 0.01


class _Truth(NamedTuple):
    """The true end-effector at every logged instant, against the path and the estimate."""

    cross: np.ndarray  # ‖ξ1‖ [m]
    eta: np.ndarray  # η1 [m]
    estimate: np.ndarray  # ‖y − ŷ‖, position only [m]
    y: np.ndarray  # (T, p)


def summary(result: Result) -> dict[str, Any]:
    """The numbers of the run (see docs/scenarios.md for each field)."""
    path = result.path
    t = result.t
    settle = result.steady_start()
    ss = t >= settle
    cross = true_cross_track(result)
    speed_err = result["speed_error"]
    true_speed = true_speed_error(result)
    violations = limit_violations(result)
    logged = len(t) > 0
    eta = result["eta1"]
    eta_end = float(eta[-1]) if logged else None
    eta_start = float(eta[0]) if logged else None
    ref = result.config.speed
    return {
        "scenario": result.name,
        "termination": result.termination,
        "duration_s": result.duration,
        "simulated_s": float(t[-1]) if len(t) else 0.0,
        "control_rate_hz": result.control_rate,
        "continuous_control": result.continuous,
        "settle_s": settle,
        "cross_track_max_ss": float(cross[ss].max()) if ss.any() else None,
        "cross_track_rms_ss": float(np.sqrt(np.mean(cross[ss] ** 2))) if ss.any() else None,
        "cross_track_max_ss_measured": float(measured_cross_track(result)[ss].max())
        if ss.any()
        else None,
        "estimate_error_max_ss": float(estimate_error(result)[ss].max()) if ss.any() else None,
        "speed_ref": ref if isinstance(ref, int | float) else [[float(v) for v in r] for r in ref],
        "speed_error_rms_ss": float(np.sqrt(np.mean(true_speed[ss] ** 2))) if ss.any() else None,
        "speed_error_rms_ss_measured": float(np.sqrt(np.mean(speed_err[ss] ** 2)))
        if ss.any()
        else None,
        "base_yaw_total_variation": float(result.base_yaw_total_variation),
        **violations,
        "speed_limited_fraction": float(np.mean(speed_limited(result)[ss])) if ss.any() else 0.0,
        "speed_cap": result.speed_cap if math.isfinite(result.speed_cap) else None,
        "path_deviation_max": path_deviation_max(result, cross),
        "obstacle_clearance_min": float(obstacle_clearance(result).min())
        if result.obstacles and logged
        else None,
        "sigma_min_beta_min": float(result["sigma_min_beta"].min()) if logged else None,
        "left_tube": bool(np.any(result["in_tube"] < 0.5)) or "left the tube" in result.termination,
        # laps travelled, whatever the start: η1 is continuous across the seam
        "laps": float((eta_end - eta_start) / path.length)
        if path.closed and eta_end is not None and eta_start is not None
        else 0.0,
        "eta1_initial": eta_start,
        "eta1_final": eta_end,
        "path_length": path.length,
        "path_frame": path.frame_name,
        "wall_s": float(result.wall_s),
        "controller_step_us_median": float(np.median(result.step_seconds) * 1e6)
        if len(result.step_seconds)
        else None,
        "input_saturation_fraction": _saturation(result)[0],
        "iso9283": iso9283_summary(result),
        "diagnosis": diagnosis(result),
    }


def path_deviation_max(result: Result, cross: np.ndarray) -> float | None:
    """The largest true distance of the end-effector from the path [m] from the first
    disturbance's start to the end of the run (the disturbance and the recovery after it,
    not only steady state); None for a run without a disturbance."""
    from .disturbance import within

    window = within(result.t, result.disturbance)
    return float(cross[window].max()) if window.any() else None


def obstacle_clearance(result: Result) -> np.ndarray:
    """The robot's smallest distance to any obstacle at each logged instant [m] (negative:
    overlapping), from the plant's logged state: the base's prism and the arm's capsules of
    :mod:`pathfollow.control.obstacles` (on MuJoCo, the engine's joints and base pose)."""
    from ..control.obstacles import robot_distances

    cached = result.__dict__.get("_clearance")
    if cached is not None and len(cached) == len(result.t):
        return cached
    data, robot = result.obstacle_data, result.robot
    assert data is not None, "a result with obstacles carries their record"
    q, t = result.block("q"), result.t
    base = np.column_stack((result["base_x"], result["base_y"], result["base_theta"]))
    out = np.array([robot_distances(data, robot, t[k], q[k], base[k]).min()
                    for k in range(len(t))])  # fmt: skip
    result.__dict__["_clearance"] = out
    return out


def true_cross_track(result: Result) -> np.ndarray:
    """The true end-effector's distance from the path [m], from the plant's logged state:
    ‖ξ1‖, or past an open path's end the distance to that end (:func:`off_path`). The logged
    ``xi1_*`` are what the controller computed from its measurements; without [sensing]
    the two agree."""
    if result.truth_is_logged:
        return measured_cross_track(result)
    return _truth(result).cross


def measured_cross_track(result: Result) -> np.ndarray:
    """The distance from the path [m] of the end-effector the controller measured (``y_*``,
    ``xi1_*``, ``lam``), as :func:`true_cross_track` takes the true one's."""
    cross = np.linalg.norm(result.block("xi1"), axis=1)
    return off_path(result.path, result.block("y"), result["lam"], cross)


def off_path(path, y: np.ndarray, lam: np.ndarray, cross: np.ndarray) -> np.ndarray:
    """The distance of the outputs ``y`` (N, p) from the path [m], from their charts' λ* and
    ‖ξ1‖ (``cross``): ‖ξ1‖ where λ* is inside the path (there ξ1 is y − σ(λ*)); where an
    open path's projection stopped at an end (the output before its start or past its
    end), the distance to that end point, ‖y − σ(λ*)‖, which also counts the distance along
    the end's tangent that ξ1 leaves out. (An output the controller brings onto an open
    path from behind its start slides along that tangent: its ξ1 is 0 long before it is
    on the path.)"""
    if path.closed or not len(lam):
        return cross
    lo, hi = path.lam_range
    beyond = (lam <= lo) | (lam >= hi)
    if not beyond.any():
        return cross
    out = cross.copy()
    out[beyond] = np.linalg.norm(y[beyond] - path.point(lam[beyond]), axis=1)
    return out


def true_speed_error(result: Result) -> np.ndarray:
    """η2 − η2ref of the true end-effector [m/s]: η2 is the central difference of the true η1
    at the log rate (the logged value when that is the truth)."""
    if result.truth_is_logged:
        return result["speed_error"]
    eta = _truth(result).eta
    if len(eta) < 2:  # a run that stopped at its first row has no rate to take
        return np.full(len(eta), np.nan)
    return np.gradient(eta, result.t) - result["eta2_ref"]


def iso9283_summary(result: Result) -> dict[str, float | int] | None:
    """ISO 9283 path characteristics of the true end-effector after settling, over the
    whole laps that follow (:mod:`pathfollow.sim.iso9283`); None when they do not apply."""
    from .iso9283 import iso9283

    st, speed = iso9283_stations(result), result.config.speed
    return iso9283(st, speed) if st is not None and isinstance(speed, int | float) else None


def iso9283_stations(result: Result) -> Any:
    """The attained paths at every station behind :meth:`iso9283`, or None."""
    from .iso9283 import stations

    args = _iso9283_args(result)
    return None if args is None else stations(*args)


def _iso9283_args(result: Result) -> tuple | None:
    cfg = result.config
    if not len(result.t) or not isinstance(cfg.speed, int | float) or cfg.target_eta is not None:
        return None  # no rows, a speed profile or position mode: no constant command
    eta = result["eta1"] if result.truth_is_logged else _truth(result).eta
    speed = true_speed_error(result) + result["eta2_ref"]
    return (result.t, eta, true_output(result), speed, float(cfg.speed), result.path,
            result.steady_start())  # fmt: skip


def true_output(result: Result) -> np.ndarray:
    """y of the true end-effector, (T, p): the plant's own tool (``y_true_*``); the logged
    ``y_*`` are where the controller put it from its measurements."""
    if result.truth_is_logged:
        return result.block("y")
    return _truth(result).y


def estimate_error(result: Result) -> np.ndarray:
    """‖y − ŷ‖ [m]: how far the true end-effector is from where the controller, from its
    measurements, put it (odometry drift, encoder resolution, latency, and on another engine
    than the model any kinematic difference). The true cross-track error is at most the
    measured one plus this."""
    if result.truth_is_logged:
        return np.zeros(len(result.t))
    return _truth(result).estimate


def _truth(result: Result) -> _Truth:
    """The true end-effector from the plant's own tool, logged as ``y_true_*`` (computed
    once)."""
    cached = result.__dict__.get("_truth_values")
    if cached is not None and len(cached.cross) == len(result.t):
        return cached
    path, y_true, lam = result.path, result.block("y_true"), result["lam"]
    zero = np.zeros(result.robot.p)
    cross, eta = np.empty(len(y_true)), np.empty(len(y_true))
    at = np.empty(len(y_true))  # each true output's λ*
    for k in range(len(y_true)):
        chart = path.chart(y_true[k], zero, guess=float(lam[k]))
        cross[k], eta[k], at[k] = np.linalg.norm(chart.xi1), chart.eta1, chart.lam
    cross = off_path(path, y_true, at, cross)
    estimate = np.linalg.norm((y_true - result.block("y"))[:, :3], axis=1)
    truth = _Truth(cross, eta, estimate, y_true)
    result.__dict__["_truth_values"] = truth
    return truth


def limit_violations(result: Result) -> dict[str, float]:
    """How far the run went past each kind of hard limit, at most (0 when they held), each
    in its own unit: joint positions [rad or m], velocities [rad/s or m/s], the arm's inputs
    [V or N·m], and the base's (γ_b [m/s, rad/s], γ̇_b [m/s², rad/s²], ψ [rad], γ_s [rad/s])
    together. Position limits are the model's (or ``[limits] joint_position_deg``).

    Each figure is the larger of the logged rows' and every control period's
    (``result.period_excess``, :mod:`pathfollow.sim.violations`): an excess between two
    logged rows counts too."""
    robot, hard = result.robot, result.hard_limits
    n, db, ds = robot.n, robot.base.delta_b, robot.base.delta_s
    out = {"joint_limit_violation_max": 0.0, "joint_velocity_violation_max": 0.0,
           "input_violation_max": 0.0, "base_limit_violation_max": 0.0}  # fmt: skip
    if not len(result.t):
        return out
    for key, (_, excess) in joint_excess(result).items():
        out[key] = _over(excess)
    if hard is None:
        return out
    u = result.block("u")
    base = [0.0]
    if db:
        gamma = result.block("gamma")
        base.append(_over(np.abs(gamma) - hard.gamma_limit))
        rate = result.gains.rho * gamma + u[:, n : n + db]
        base.append(_over(np.abs(rate) - hard.gamma_dot_max))
    if ds:
        base.append(_over(np.abs(result.block("psi")) - hard.psi_limit))
        base.append(_over(np.abs(u[:, n + db :]) - hard.gamma_s_max))
    out["base_limit_violation_max"] = max(base)
    if result.period_excess is not None:
        from .violations import KINDS

        for key, value in zip(KINDS, result.period_excess, strict=True):
            out[key] = max(out[key], float(value))
    return out


def joint_excess(result: Result) -> dict[str, tuple[str, np.ndarray]]:
    """Each logged row's excess over each joint's limits, (T, n), by summary key: the kind
    ("position", "velocity", "input") and the array (positive past the limit). Position
    limits are the model's without hard limits, and then the only kind."""
    robot, hard = result.robot, result.hard_limits
    arm = robot.arm
    q = result.block("q")
    upper = arm.upper if hard is None else hard.q_upper_limit
    lower = arm.lower if hard is None else hard.q_lower_limit
    out = {"joint_limit_violation_max": ("position", np.maximum(q - upper, lower - q))}
    if hard is None:
        return out
    u_m = result.block("u")[:, : robot.n]
    out["joint_velocity_violation_max"] = ("velocity", np.abs(result.block("dq")) - hard.dq_limit)
    out["input_violation_max"] = ("input", np.maximum(u_m - hard.u_upper, hard.u_lower - u_m))
    return out


def _over(excess: np.ndarray) -> float:
    """The largest positive entry (0 if none; an infinite limit gives −inf, not counted)."""
    finite = excess[np.isfinite(excess)]
    return float(max(finite.max(), 0.0)) if finite.size else 0.0


def speed_limited(result: Result) -> np.ndarray:
    """Where a limit held η2 back: the limits' QP relaxed η's row, or η2ref was held to the
    speed the base can carry (:attr:`Result.speed_cap`) below the speed asked."""
    slowed = result["speed_limited"] > 0.5
    cap = result.speed_cap
    if math.isfinite(cap):
        times, speeds = speed_profile(result.config.speed)
        asked = np.interp(result.t, times, speeds)  # (held past its ends, as the step does)
        slowed |= (np.abs(asked) > cap) & (np.abs(result["eta2_ref"]) >= cap * (1 - 1e-9))
    return slowed


def _slowdown(result: Result) -> str | None:
    """Which limit slowed the output along the path, where (η1) and for how long."""
    slowed = result["speed_limited"] > 0.5
    if not slowed.any() or not result.limit_names:
        return None
    t, eta = result.t, result["eta1"]
    rows = result["binding_limit"][slowed].astype(int)
    rows = rows[rows >= 0]
    first = int(np.argmax(slowed))
    if len(rows):
        name = result.limit_names[int(np.bincount(rows).argmax())]
    elif np.any(result["limit_stage"][slowed] >= LIMITS_SOFT):
        name = "none by name: the barriers themselves gave way (limit_stage 4 or 5)"
    else:
        name = "none by name"
    share = 100 * np.mean(slowed)
    shown = f"{share:.0f} %" if share >= 0.5 else f"{share:.2g} % (a few instants)"
    line = (f"a limit slowed the output along the path in {shown} of the "
            f"logged instants, first at η1 = {eta[first]:.3f} m (t = {t[first]:.2f} s); the "
            f"binding limit most of that time: {name}")  # fmt: skip
    line += _speed_held(result, slowed)
    if slowed[-1] and abs(result["eta2"][-1]) < 1e-3 <= abs(result["eta2_ref"][-1]):
        off = float(true_cross_track(result)[-1])
        where = "on the path" if off <= CROSS_TRACK_LARGE else f"{off:.3g} m off its path"
        line += (f"; at the end the output waits {where} at η1 = {eta[-1]:.3f} m, held by "
                 "that limit")  # fmt: skip
        line += _on_the_axle(result, slowed)
    return line


def _speed_held(result: Result, slowed: np.ndarray) -> str:
    """How fast the output went where a limit slowed it, against the speed asked there, when
    that is under nine tenths of it (a speed the limits cannot give: the speed governor,
    docs/limits.md); else nothing."""
    went = float(np.mean(np.abs(result["eta2"][slowed])))
    asked = float(np.mean(np.abs(result["eta2_ref"][slowed])))
    if not asked > 0.0 or went >= 0.9 * asked or went < 1e-3:
        return ""
    return f"; where slowed it went at {went:.3g} m/s on average, of the {asked:.3g} m/s asked"


def _pushed(result: Result) -> str | None:
    """For a run that stopped early while the disturbance's push acted (or within a second
    of its end): the push, which the controller was not told of."""
    dist = result.disturbance
    if dist is None or dist.push is None or dist.push_interval is None or not len(result.t):
        return None
    t0, t1 = dist.push_interval
    end = float(result.t[-1])
    if not t0 <= end <= t1 + 1.0:
        return None
    force = float(np.linalg.norm(dist.push))
    return (
        f"it stopped {'during' if end <= t1 else 'after'} the push of {force:.3g} N on the "
        f"end-effector over [{t0:g}, {t1:g}] s (disturbance.push), which the controller is "
        "not told of"
    )


def _far_start(result: Result) -> str | None:
    """For a run whose output never came near its path (within :data:`CROSS_TRACK_LARGE`):
    how far off it started and how close it came. A run that stopped early so, with no
    approach speed, also hears that the transversal law asked for that whole distance at
    once (eq. 26's poles on ξ1: the paper robot, its base unbounded, stretched its arm into
    rank loss from 4.5 m off); a run still closing in at its approach speed hears that."""
    if not len(result.t):
        return None
    cross = true_cross_track(result)
    finite = np.isfinite(cross)
    if not finite.any() or cross[finite].min() <= CROSS_TRACK_LARGE:
        return None
    k = int(np.argmin(np.where(finite, cross, np.inf)))
    came = (f"it started {cross[finite][0]:.3g} m off it and came no closer than "
            f"{cross[k]:.3g} m")  # fmt: skip
    speed = result.config.approach_speed
    if result.termination != "completed":
        line = "it stopped before its output came near its path: " + came
        if speed > 0.0:
            return line + f", closing in at controller.approach_speed = {speed:g} m/s"
        return line + (
            "; with controller.approach_speed = 0 (off) the transversal law asks for that "
            "whole distance at once: set it (e.g. 0.1 m/s) to close in at that speed, or "
            "start nearer"
        )
    line = (f"its output never came near its path: {came} (at t = {result.t[k]:.2f} s, "
            f"η1 = {result['eta1'][k]:.3f} m)")  # fmt: skip
    if k >= len(cross) - max(2, len(cross) // 100):  # its closest at the end
        line += ", still closing in when the run ended"
        if speed > 0.0:
            line += f" (at controller.approach_speed = {speed:g} m/s)"
    return line


def _on_the_axle(result: Result, slowed: np.ndarray) -> str:
    """Why a diff-drive base does not carry the tool on: over the stretch at the end where the
    output waits, the base's columns of β are all but one direction (σ_min, median), the tool
    near the line of the axle, where turning moves it along the heading only."""
    if result.robot.base.kind != "diff-drive":
        return ""
    start = len(slowed) - int(np.argmin(slowed[::-1])) if not slowed.all() else 0
    sigma = float(np.median(result["sigma_min_base"][start:]))
    if not sigma < AXLE_LINE_SIGMA:
        return ""
    return (
        f"; there the base moves the tool along its heading only (σ_min of β's base "
        f"columns {sigma:.2g}: the tool near the line of its axle), and the arm alone "
        "cannot take it on: mount the arm ahead of the axle (robot.mount; docs/robots.md)"
    )


def _passed_limits(result: Result) -> list[str]:
    """One line for each kind of joint limit the run passed (position, velocity, input):
    the joint that went farthest past it, by how much, where it first did (t, η1), and
    whether its barriers gave way (limit_stage 4 or 5: the inputs could not hold them, such
    as a joint moving toward its bound faster than its torque can brake). An excess seen
    only between logged rows is said as such, with the run's largest figure."""
    hard, arm = result.hard_limits, result.robot.arm
    if not len(result.t):
        return []
    totals = limit_violations(result)
    stage = result["limit_stage"] if hard is not None else np.zeros(len(result.t))
    out = []
    for key, (kind, excess) in joint_excess(result).items():
        if not totals[key] > 0.0:
            continue
        excess = np.where(np.isfinite(excess), excess, 0.0)
        worst = float(excess.max()) if excess.size else 0.0
        if not worst > 0.0:
            out.append(
                f"a joint passed its {kind} limit by {totals[key]:.3g} between logged "
                "rows (every control period is checked; log_rate higher shows it)"
            )
            continue
        j = int(np.argmax(excess.max(axis=0)))
        first = int(np.argmax(excess[:, j] > 0.0))
        unit = {"position": "m" if arm.prismatic[j] else "rad",
                "velocity": "m/s" if arm.prismatic[j] else "rad/s",
                "input": "N" if arm.prismatic[j] and arm.actuator.unit == "N·m"
                else arm.actuator.unit}[kind]  # fmt: skip
        shown = f"{worst:.3g} {unit}"
        if kind == "position" and not arm.prismatic[j]:
            shown += f" ({math.degrees(worst):.3g}°)"
        line = (
            f"{arm.joint_names[j]} passed its {kind} limit by {shown} at most, first at "
            f"t = {result.t[first]:.3f} s (η1 = {result['eta1'][first]:.3f} m)"
        )
        if hard is None:
            line += "; hard limits are off ([limits] enabled = false)"
        elif np.any(stage[: first + 1] >= LIMITS_SOFT):
            line += "; the barriers gave way (limit_stage 4 or 5): " + (
                _too_heavy(result, int(np.argmax(stage >= LIMITS_SOFT)))
                or "the inputs could not hold them, as for a joint moving toward its bound "
                "faster than its input can brake"
            )  # fmt: skip
        out.append(line)
    return out


def _too_heavy(result: Result, row: int) -> str:
    """Words for a posture the inputs cannot hold against gravity where the barriers first
    gave way (logged row ``row``; Bravo 7, an underwater arm, in air): the joint whose
    |G_i(q)| exceeds its input's bound by the largest share, or "" when every joint's bound
    holds the arm there."""
    arm, hard = result.robot.arm, result.hard_limits
    assert hard is not None  # (the barriers gave way: hard limits are on)
    effort = np.abs(arm.actuator.gain) * np.maximum(np.abs(hard.u_lower), np.abs(hard.u_upper))
    gravity = np.abs(arm.gravity_torque(result.block("q")[row]))
    j = int(np.argmax(gravity / effort))
    if not gravity[j] > effort[j]:
        return ""
    unit = "N" if arm.prismatic[j] else "N·m"
    return (
        f"the arm's weight alone needs {gravity[j]:.3g} {unit} at {arm.joint_names[j]} "
        f"there, more than its input's {effort[j]:.3g} {unit}: no input holds that posture "
        "against gravity"
    )


def _saturation(result: Result) -> tuple[float, float | None]:
    """Fraction of logged instants where an arm input exceeds its limit, and the first."""
    n = result.robot.n
    if not len(result.t):
        return 0.0, None
    u_m = result.block("u")[:, :n]
    over = np.any(np.abs(u_m) > result.robot.arm.actuator.limit * (1 + 1e-9), axis=1)
    first = float(result.t[np.argmax(over)]) if over.any() else None
    return float(np.mean(over)), first


def diagnosis(result: Result) -> list[str]:
    """What went wrong, with when: leaving the tube, a non-finite state, rank loss of β,
    arm inputs beyond their limits, a cross-track error that never settled."""
    out = []
    if result.termination != "completed":
        out.append(f"stopped early: {result.termination}")
        pushed = _pushed(result)
        if pushed:
            out.append(pushed)
    far = _far_start(result)
    if far:
        out.append(far)
    out.extend(result.notes)
    if not len(result.t):
        return out
    sigma = result["sigma_min_beta"]
    low = sigma < result.config.damping_threshold
    if low.any():
        out.append(f"rank loss of β (σ_min < damping threshold) from t = "
                   f"{result.t[np.argmax(low)]:.3f} s")  # fmt: skip
    fraction, first = _saturation(result)
    if first is not None:
        out.append(f"arm inputs beyond their limits in {100 * fraction:.0f} % of the logged "
                   f"instants, first at t = {first:.3f} s (the nominal plant does not clip "
                   "them; MuJoCo's actuators do)")  # fmt: skip
    out.extend(_passed_limits(result))
    slowdown = _slowdown(result)
    if slowdown:
        out.append(slowdown)
    if result.obstacles:
        clearance = obstacle_clearance(result)
        kept = result.config.clearance
        if clearance.min() < kept - 1e-4:
            k = int(np.argmin(clearance))
            came = (f"came within {1e3 * clearance[k]:.1f} mm of an obstacle"
                    if clearance[k] >= 0.0 else f"(its base's prism or an arm capsule) and an "
                    f"obstacle overlapped by {-1e3 * clearance[k]:.1f} mm")  # fmt: skip
            out.append(f"the robot {came} at t = {result.t[k]:.2f} s (η1 = "
                       f"{result['eta1'][k]:.3f} m); the clearance to keep is "
                       f"{1e3 * kept:.0f} mm")  # fmt: skip
    cross = true_cross_track(result)
    ss = result.t >= result.steady_start()
    if ss.any() and cross[ss].max() > CROSS_TRACK_LARGE:
        line = (f"the cross-track error stays large: {1e3 * cross[ss].max():.1f} mm at "
                f"most after {result.steady_start():g} s")  # fmt: skip
        measured = measured_cross_track(result)[ss].max()
        if not result.sensing_exact and measured <= CROSS_TRACK_LARGE:
            off = 1e3 * estimate_error(result)[ss].max()
            line += (f"; as measured, {1e3 * measured:.1f} mm: the rest is the estimate of "
                     f"the end-effector, off by up to {off:.1f} mm (odometry drift, "
                     "encoders, latency)")  # fmt: skip
        out.append(line)
    speed = true_speed_error(result)
    if ss.any() and np.sqrt(np.mean(speed[ss] ** 2)) > SPEED_ERROR_LARGE:
        out.append(f"the speed error stays large: {1e3 * np.sqrt(np.mean(speed[ss] ** 2)):.1f}"
                   f" mm/s rms after {result.steady_start():g} s")  # fmt: skip
    return out
