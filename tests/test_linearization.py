"""α and β (eqs. 23-24) against finite differences of the virtual outputs along the flow."""

import numpy as np
import pytest

from curves import loop3d
from pathfollow import Path
from pathfollow.control import Controller, ControllerConfig, ControllerState
from pathfollow.control.limits import LimitsConfig
from pathfollow.control.linearization import linearize
from robots import along, flow, random_state, robot_on

H = 1e-5


def virtual_rates(robot, path, state, gamma_b, rho, guess):
    _, yd, _, _ = robot.kinematics(state, gamma_b, rho)
    c = path.chart(robot.output(state), yd, guess=guess)
    return np.concatenate(([c.eta2], c.xi2))


def test_alpha_beta_match_finite_differences_off_the_path():
    robot = robot_on("diff-drive")
    path = Path.from_waypoints(loop3d() * [1.0, 1.0, 0.3] + [0.0, 0.0, 0.6], closed=True)
    rng = np.random.default_rng(21)
    rho = -10.0
    checked = 0
    while checked < 40:
        state, gamma_b = random_state(robot, rng)
        y = robot.output(state)
        lam = path.project(y)
        E = path.frame(lam)
        # move the base so the end-effector sits 0.05-0.3 m off the path
        offset = E[1:].T @ rng.uniform(-0.3, 0.3, size=2)
        state.base[:2] += (path.point(lam) + offset - y)[:2]
        y = robot.output(state)
        _, yd, a, B = robot.kinematics(state, gamma_b, rho)
        c = path.chart(y, yd, guess=lam)
        if not c.tube_margin > 0.3:
            continue
        alpha, beta = linearize(c.jacobian, c.drift, a, B)
        u = rng.normal(size=robot.n_inputs) * 2.0
        rates = flow(robot, state, gamma_b, u, rho)
        fd = along(
            lambda s, g, c=c: virtual_rates(robot, path, s, g, rho, c.lam),
            state, gamma_b, rates, H,
        )  # fmt: skip
        np.testing.assert_allclose(alpha + beta @ u, fd, atol=2e-6 * (1 + np.abs(fd).max()))
        checked += 1


def test_controller_kernel_reports_the_same_alpha():
    robot = robot_on("diff-drive")
    path = Path.from_waypoints(loop3d() * [1.0, 1.0, 0.3] + [0.0, 0.0, 0.6], closed=True)
    free = Controller(robot, path, ControllerConfig(rho=-10.0, limits=LimitsConfig(enabled=False)))
    held = Controller(robot, path, ControllerConfig(rho=-10.0))  # the hard limits on
    rng = np.random.default_rng(4)
    undamped, slowed = 0, 0
    for _ in range(10):
        state, gamma_b = random_state(robot, rng)
        y = robot.output(state)
        lam = path.project(y)
        _, yd, a, B = robot.kinematics(state, gamma_b, -10.0)
        c = path.chart(y, yd, guess=lam)
        alpha, beta = linearize(c.jacobian, c.drift, a, B)
        for ctrl in (free, held):
            command = ctrl.evaluate(state, ControllerState(gamma_b, lam=lam))
            np.testing.assert_allclose(command.alpha, alpha, rtol=1e-12, atol=1e-12)
            if command.mu2 != 0.0:
                continue
            # the input realizes v: β u + α = v (eq. 29), where β is well conditioned; with
            # hard limits, η's row gives way only when a limit slowed the output (stage 2)
            v = np.concatenate(([command.v_eta], command.v_xi))
            tol = 1e-9 * (1 + abs(v).max())
            exact = slice(0, 3) if command.limit_stage <= 1 else slice(1, 3)
            assert command.limit_stage <= 2
            np.testing.assert_allclose((beta @ command.u + alpha)[exact], v[exact], atol=tol)
            if command.limit_stage == 2:
                assert command.speed_limited
                achieved = (beta @ command.u + alpha)[0]
                assert command.eta_shortfall == pytest.approx(v[0] - achieved, abs=tol)
                slowed += 1
            undamped += ctrl is free
    assert undamped >= 5  # the check above ran: most random states need no damped inverse
