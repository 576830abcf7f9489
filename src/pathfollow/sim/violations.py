"""How far a run passes its hard limits at every control period, not only at the rows it logs.

summary.json's ``*_violation_max`` figures were taken from the logged rows (``log_rate``, 100 Hz
by default; the robot zoo logs at 50 Hz): an excess between two rows went unseen. On MuJoCo,
SO-100's elbow on a diff-drive loop passed its velocity limit by 4.7 % at the zoo's 50 Hz and
by 16.9 % at every period. The simulation loop calls :func:`track_excess` once a period with
the plant's state and the command sent, and the summary takes the larger of these and the
rows' own figures (:func:`pathfollow.sim.metrics.limit_violations`, the same definitions).
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numba.experimental import structref

from ..compiled import StructType
from ..control.limits import HardLimits

#: the kinds of excess, in the order of :class:`ExcessWork`'s ``largest`` (the summary's keys)
KINDS = ("joint_limit_violation_max", "joint_velocity_violation_max", "input_violation_max",
         "base_limit_violation_max")  # fmt: skip


@structref.register
class _ExcessType(StructType):
    pass


class ExcessWork(structref.StructRefProxy):
    """The physical limits (the margins not taken off) and the largest excess of each kind so
    far, ``largest`` (4,) in :data:`KINDS`' order, passed to the kernel as one pointer."""

    @property
    def largest(self) -> np.ndarray:
        return _largest(self)


structref.define_proxy(ExcessWork, _ExcessType, [
    "q_upper", "q_lower", "dq_limit", "u_upper", "u_lower", "gamma_limit", "gamma_dot_max",
    "psi_limit", "gamma_s_max", "rho", "largest",
])  # fmt: skip


@nb.njit(cache=True, error_model="numpy")
def _new_work(q_upper, q_lower, dq_limit, u_upper, u_lower, gamma_limit, gamma_dot_max,
              psi_limit, gamma_s_max, rho, largest):  # fmt: skip
    return ExcessWork(q_upper, q_lower, dq_limit, u_upper, u_lower, gamma_limit, gamma_dot_max,
                      psi_limit, gamma_s_max, rho, largest)  # fmt: skip


@nb.njit(cache=True, error_model="numpy")
def _largest(work):
    return work.largest


def excess_work(hard: HardLimits, rho: float) -> ExcessWork:
    """A fresh tracker of ``hard``'s physical limits (``rho``: eq. 8's damping, for γ̇_b)."""

    def f(a):
        return np.ascontiguousarray(a, dtype=float)

    return _new_work(f(hard.q_upper_limit), f(hard.q_lower_limit), f(hard.dq_limit),
                     f(hard.u_upper), f(hard.u_lower), f(hard.gamma_limit),
                     f(hard.gamma_dot_max), float(hard.psi_limit), float(hard.gamma_s_max),
                     float(rho), np.zeros(len(KINDS)))  # fmt: skip


@nb.njit(cache=True, error_model="numpy")
def _past(excess, bound):
    """``excess`` where ``bound`` is finite (an infinite limit is never passed), else 0."""
    return excess if bound < np.inf and excess > 0.0 else 0.0


@nb.njit(cache=True, error_model="numpy")
def track_excess(work, X, u, gamma_b):
    """Raise ``work.largest`` to this period's excesses: X the plant's state (q, q̇, x_b, y_b,
    θ, ψ), u = (u_m, u_b, γ_s) the command sent, γ_b the base velocities it was sent with.
    The definitions are :func:`pathfollow.sim.metrics.limit_violations`'."""
    n = work.dq_limit.shape[0]
    db = gamma_b.shape[0]
    top = work.largest
    for i in range(n):
        q, dq = X[i], X[n + i]
        top[0] = max(
            top[0],
            _past(q - work.q_upper[i], work.q_upper[i]),
            _past(work.q_lower[i] - q, -work.q_lower[i]),
        )
        top[1] = max(top[1], _past(abs(dq) - work.dq_limit[i], work.dq_limit[i]))
        top[2] = max(
            top[2],
            _past(u[i] - work.u_upper[i], work.u_upper[i]),
            _past(work.u_lower[i] - u[i], -work.u_lower[i]),
        )
    for j in range(db):
        g = gamma_b[j]
        top[3] = max(
            top[3],
            _past(abs(g) - work.gamma_limit[j], work.gamma_limit[j]),
            _past(abs(work.rho * g + u[n + j]) - work.gamma_dot_max[j], work.gamma_dot_max[j]),
        )
    for j in range(u.shape[0] - n - db):
        psi, rate = X[2 * n + 3 + j], u[n + db + j]
        top[3] = max(
            top[3],
            _past(abs(psi) - work.psi_limit, work.psi_limit),
            _past(abs(rate) - work.gamma_s_max, work.gamma_s_max),
        )
