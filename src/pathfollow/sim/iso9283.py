"""Path characteristics the way ISO 9283 (manipulating industrial robots: performance criteria
and test methods, section 8 on path characteristics) defines them, on a simulated run of
n >= 2 cycles of a closed path after settling.

Following the standard's definitions, with the cycles taken as the laps of η1 after settling
and m stations along the path (every :data:`STATION_SPACING_M`):

* the attained point X_ij of cycle i at station j is where the attained path crosses the
  path's normal plane at that station, i.e. where the true end-effector's η1 equals the
  station's arc length; G_j is the barycentre of the n points;
* path accuracy AT_p = max_j ‖G_j − C_j‖ [m], C_j the commanded point (the path point
  closest to G_j, so ‖G_j − C_j‖ is the barycentre's cross-track distance);
* path repeatability RT_p = max_j (l̄_j + 3 S_l,j) [m], l_ij = ‖X_ij − G_j‖ and S_l,j their
  standard deviation over the cycles;
* path velocity accuracy AV = (v̄ − v_c) / v_c [%], v̄ the mean attained speed along the
  path over all cycles, v_c the commanded speed η2ref; path velocity repeatability
  RV = 3 S_v / v_c [%], S_v the standard deviation of the cycles' mean speeds; path velocity
  fluctuation FV = the largest (v_max − v_min) within one cycle / v_c [%].

This computes the standard's quantities on simulated runs; it is no certification.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

STATION_SPACING_M = 0.01  # [m] between stations along the path


class Stations(NamedTuple):
    """The attained paths at every station, for :func:`iso9283` and its figure."""

    eta: np.ndarray  # (m,) arc length of each station [m]
    attained: np.ndarray  # (n, m, d) X_ij [m]
    centre: np.ndarray  # (m, d) G_j [m]
    command: np.ndarray  # (m, d) C_j, the path point closest to G_j [m]
    accuracy: np.ndarray  # (m,) ‖G_j − C_j‖ [m]
    repeatability: np.ndarray  # (m,) l̄_j + 3 S_l,j [m]
    mean_speed: np.ndarray  # (n,) each cycle's mean speed [m/s]
    speed_span: np.ndarray  # (n,) each cycle's v_max − v_min [m/s]


def stations(
    t: np.ndarray,
    eta: np.ndarray,
    y: np.ndarray,
    speed: np.ndarray,
    commanded_speed: float | None,
    path,
    settle_s: float,
) -> Stations | None:
    """The attained paths of the whole cycles after ``settle_s`` at every station, from the
    true end-effector's η1 [m], position ``y`` (T, ≥ p) [m] and speed along the path [m/s];
    None when fewer than two whole cycles follow settling, the path is open or p = 4, η1
    does not increase, or the speed is not a constant command."""
    if not path.closed or path.dim > 3 or commanded_speed is None or commanded_speed <= 0.0:
        return None  # (p = 4: the standard's paths are positions)
    after = t >= settle_s
    eta, points, speed = eta[after], y[after][:, : path.dim], speed[after]
    if len(eta) < 4 or np.any(np.diff(eta) <= 0.0):
        return None
    length = path.length
    cycles = int((eta[-1] - eta[0]) // length)
    if cycles < 2:
        return None
    at_stations = eta[0] + np.arange(0.0, length, STATION_SPACING_M)
    attained = np.empty((cycles, len(at_stations), points.shape[1]))
    means, spans = np.empty(cycles), np.empty(cycles)
    for i in range(cycles):
        at = at_stations + i * length
        for d in range(points.shape[1]):
            attained[i, :, d] = np.interp(at, eta, points[:, d])
        lap = (eta >= at[0]) & (eta < at[0] + length)
        means[i] = speed[lap].mean()
        spans[i] = speed[lap].max() - speed[lap].min()
    centre = attained.mean(axis=0)
    zero = np.zeros(path.dim)
    command = np.empty_like(centre)
    accuracy = np.empty(len(at_stations))
    guess = None
    for j in range(len(at_stations)):
        chart = path.chart(centre[j], zero, guess)
        guess = chart.lam
        command[j] = path.point(chart.lam)
        accuracy[j] = float(np.linalg.norm(chart.xi1))
    spread = np.linalg.norm(attained - centre[None], axis=2)  # l_ij
    repeatability = spread.mean(axis=0) + 3.0 * spread.std(axis=0, ddof=1)
    return Stations(at_stations, attained, centre, command, accuracy, repeatability, means,
                    spans)  # fmt: skip


def iso9283(st: Stations | None, commanded_speed: float) -> dict[str, float | int] | None:
    """``{cycles, AT_p, RT_p, AV, RV, FV}`` of the stations of :func:`stations` (None when
    they do not apply)."""
    if st is None:
        return None
    v_c = float(commanded_speed)
    return {
        "cycles": len(st.mean_speed),
        "AT_p": float(st.accuracy.max()),
        "RT_p": float(st.repeatability.max()),
        "AV": float(100.0 * (st.mean_speed.mean() - v_c) / v_c),
        "RV": float(100.0 * 3.0 * st.mean_speed.std(ddof=1) / v_c),
        "FV": float(100.0 * st.speed_span.max() / v_c),
    }
