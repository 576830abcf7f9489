"""Helpers for robot tests: random states and the exact state flow of eqs. (1), (3), (4), (8)."""

import numpy as np

from pathfollow.robot import Base, MobileManipulator, RobotState, paper_robot
from pathfollow.robot.paper import MOUNT


def robot_on(kind: str, p: int = 3) -> MobileManipulator:
    robot = paper_robot(output_dim=p)
    if kind == "diff-drive":
        return robot
    base = Base(kind, wheelbase=0.6 if kind == "car-like" else 0.0)
    return MobileManipulator(robot.arm, base, MOUNT, p, name=f"paper-{kind}")


def random_state(robot: MobileManipulator, rng) -> tuple[RobotState, np.ndarray]:
    arm = robot.arm
    lo, hi = np.maximum(arm.lower, -3.0), np.minimum(arm.upper, 3.0)
    q = rng.uniform(lo + 0.2 * (hi - lo), hi - 0.2 * (hi - lo))
    dq = rng.normal(scale=0.5, size=robot.n)
    base = np.array([rng.normal(), rng.normal(), rng.uniform(-np.pi, np.pi)])
    psi = rng.uniform(-0.4, 0.4, size=robot.base.delta_s)
    gamma_b = rng.normal(scale=0.5, size=robot.base.delta_b)
    return RobotState(q, dq, base, psi), gamma_b


def flow(robot: MobileManipulator, state: RobotState, gamma_b, u, rho: float):
    """Time derivative of (q, q̇, base, γ_b, ψ) under input u = (u_m, u_b, γ_s)."""
    n, db = robot.n, robot.base.delta_b
    u_m, u_b, g_s = u[:n], u[n : n + db], u[n + db :]
    ddq = robot.arm.accel(state.q, state.dq, u_m)
    S, _ = robot.base.sigma(state.psi)
    c, s = np.cos(state.base[2]), np.sin(state.base[2])
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return (state.dq, ddq, R @ S @ gamma_b, rho * gamma_b + u_b, g_s)


def moved(state: RobotState, gamma_b, rates, h: float):
    dq_, ddq, dbase, dgamma, dpsi = rates
    return (
        RobotState(state.q + h * dq_, state.dq + h * ddq, state.base + h * dbase,
                   state.psi + h * dpsi),
        gamma_b + h * dgamma,
    )  # fmt: skip


def along(f, state, gamma_b, rates, h: float):
    """Fourth-order central difference of f(state, gamma_b) along the flow."""
    vals = [f(*moved(state, gamma_b, rates, k * h)) for k in (-2, -1, 1, 2)]
    return (vals[0] - 8 * vals[1] + 8 * vals[2] - vals[3]) / (12 * h)
