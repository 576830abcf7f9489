"""Redundancy resolution (eqs. 30-33) and its damped inverse."""

import numpy as np
import pytest
from scipy.optimize import minimize

from pathfollow.control.redundancy import (
    Limits,
    preferred_input,
    redundancy_work,
    resolve,
    smallest_eigenvalue,
)


@pytest.mark.parametrize("p", [2, 3, 4, 5])
def test_smallest_eigenvalue_matches_lapack(p):
    rng = np.random.default_rng(p)
    for _ in range(200):
        A = rng.normal(size=(p, p + 2)) * rng.uniform(1e-4, 1e2)
        S = A @ A.T
        expected = np.linalg.eigvalsh(S)[0]
        assert smallest_eigenvalue(S, p, np.empty((p, p))) == pytest.approx(expected, rel=1e-7,
                                                       abs=1e-10 * np.abs(S).max())  # fmt: skip


def test_resolve_is_the_constrained_minimum_of_eq30():
    rng = np.random.default_rng(1)
    for _ in range(20):
        beta = rng.normal(size=(3, 6))
        alpha, v, r = rng.normal(size=3), rng.normal(size=3), rng.normal(size=6)
        W = np.diag(rng.uniform(0.1, 10.0, size=6))
        u = np.empty(6)
        resolve(beta, alpha, v, r, np.linalg.inv(W), 0.0, redundancy_work(3, 6), u)
        np.testing.assert_allclose(beta @ u + alpha, v, atol=1e-10)  # eq. (29)
        res = minimize(
            lambda x, r=r, W=W: (x - r) @ W @ (x - r), np.zeros(6), method="SLSQP",
            constraints={"type": "eq",
                         "fun": lambda x, b=beta, a=alpha, v=v: b @ x + a - v},
            options={"ftol": 1e-14, "maxiter": 500},
        )  # fmt: skip
        np.testing.assert_allclose(u, res.x, atol=1e-5)


def test_damped_inverse_near_rank_loss_stays_finite_and_reports_it():
    beta = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0 + 1e-9, 0.0]])
    u = np.empty(3)
    work = redundancy_work(3, 3)
    sigma, mu2 = resolve(beta, np.zeros(3), np.ones(3), np.zeros(3), np.eye(3), 1e-6, work, u)
    assert sigma < 1e-7 and mu2 > 0.0  # σ_min from λ_min(ββᵀ): resolved to ~√eps ‖β‖
    assert np.all(np.isfinite(u)) and np.abs(u).max() < 1e3


def test_smallest_eigenvalue_of_eigenvalues_decades_apart_matches_lapack():
    """Rows of β scaled up near the chart's tube edge, another near zero: the cubic's closed
    form was off by ~√ε times the spread there (1.0 for a λ_min of 0 and a spread of 3e8)."""
    rng = np.random.default_rng(3)
    for _ in range(2000):
        A = rng.normal(size=(3, 5)) * 10.0 ** rng.uniform(-6.0, 6.0, size=(3, 1))
        if rng.uniform() < 0.5:
            A[2] = 1e-9 * A[0] + 1e-3 * A[1]  # rank 2 to within rounding
        S = A @ A.T
        lam = np.linalg.eigvalsh(S)
        got = smallest_eigenvalue(S, 3, np.empty((3, 3)))
        assert abs(got - lam[0]) <= 1e-12 * lam[-1]


def test_damped_inverse_of_rows_decades_apart_stays_finite():
    """β of an arm held straight up at the centre of its loop (measured): its η row scaled by
    1/(1 − κξ) = 3500, its height row zero to 1e-11; the step was NaN there."""
    beta = np.array([
        [0.0, -1.13984e4, 2.84960e4, -2.46965e3, 2.46965e3, 0.0],
        [0.0, -3.26357, 8.15892, -7.07107e-1, -7.07107e-1, 0.0],
        [0.0, -2.25798e-11, 5.64495e-11, -4.89229e-12, 4.89335e-12, 0.0],
    ])  # fmt: skip
    w_inv = np.eye(6)
    w_inv[1:3, 1:3] = [[6.33333, 1.66667], [1.66667, 0.66667]]
    v = np.array([0.5, -19.99941, -4.0])
    u = np.empty(6)
    sigma, mu2 = resolve(beta, np.zeros(3), v, np.zeros(6), w_inv, 1e-6, redundancy_work(3, 6), u)
    assert np.all(np.isfinite(u)) and mu2 > 0.0 and sigma < 1e-3
    np.testing.assert_allclose((beta @ u)[:2], v[:2], rtol=1e-6)  # the rows it can meet


def test_preferred_input_of_eq31_and_32():
    q = np.array([0.0, 0.5, 1.0])
    r = np.empty(6)
    limit = np.full(3, 24.0)
    limits = Limits(np.zeros(3), np.ones(3), -limit, limit, np.zeros(3), 0.5, 1.0, np.zeros(2), 0.0,
                    0.0)  # fmt: skip
    preferred_input(q, np.zeros(3), np.array([0.2]), limits, r)
    # max at q_min, 0 mid, min at q_max; base 0; steering pushed back toward ψ = 0
    np.testing.assert_allclose(r, [24.0, 0.0, -24.0, 0.0, 0.0, -0.4])


def _carry_limits(target, rate):
    n = 2
    limit = np.full(n, 10.0)
    return Limits(np.zeros(n), np.ones(n), -limit, limit, np.zeros(n), 0.6, 1.2,
                  np.array(target, float), rate, 2.0 * rate)  # fmt: skip


def _carry(limits, base, gamma_b, psi, y, ydot, wheelbase=0.8, rho=-10.0):
    from pathfollow.control.redundancy import carry

    n = 2
    r = np.full(n + len(gamma_b) + len(psi), 7.0)  # the entries eq. (31)-(32) wrote
    carry(limits, np.array(base, float), np.array(gamma_b, float), np.array(psi, float),
          wheelbase, rho, np.array(y, float), np.array(ydot, float), n, r)  # fmt: skip
    return r


def test_the_carry_keeps_a_base_that_carries_its_tool_as_it_is():
    """A tool at its place h* in the base frame, moving as that point of the base does: the
    carry asks every base speed to stay (r_b = −ρ γ_b: γ̇_b = 0), whatever the base's heading,
    exactly on an omni base; a diff-drive or car-like base's yaw target is a least squares
    damped at the lever CARRY_LEVER, so it keeps its turn to within (ℓ / h*_x)² relative (h*
    4 m ahead here). The arm's entries are left alone; c = 0 writes nothing (eq. 32)."""
    from pathfollow.control.redundancy import CARRY_LEVER

    th = 0.7
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    base = [1.0, -2.0, th]

    def tool(h):
        return [*(np.array(base[:2]) + rot @ h), 0.8]

    h = np.array([0.6, 0.1])
    lim = _carry_limits(h, 0.5)
    # omni: body speeds (vx, vy), yaw rate w: the point h* moves at (vx − w h_y, vy + w h_x)
    vx, vy, w = 0.3, -0.2, 0.4
    ydot = [*(rot @ [vx - w * h[1], vy + w * h[0]]), 0.0]
    r = _carry(lim, base, [vx, vy, w], [], tool(h), ydot)
    np.testing.assert_allclose(r, [7.0, 7.0, 10.0 * vx, 10.0 * vy, 7.0], atol=1e-12)
    h = np.array([4.0, 0.1])
    lim = _carry_limits(h, 0.5)
    lever = (CARRY_LEVER / h[0]) ** 2
    # diff-drive: no sideways speed
    v, w = 0.3, 0.4
    ydot = [*(rot @ [v - w * h[1], w * h[0]]), 0.0]
    r = _carry(lim, base, [v, w], [], tool(h), ydot)
    np.testing.assert_allclose(r[:3], [7.0, 7.0, 10.0 * v], atol=1e-12)
    assert r[3] == pytest.approx(10.0 * w, rel=lever)  # (k_v w lever / (1 + lever) less)
    # car-like: yaw rate v tan ψ / L; the steering held where it is
    v, psi, L = 0.3, 0.2, 0.8
    w = v * np.tan(psi) / L
    ydot = [*(rot @ [v - w * h[1], w * h[0]]), 0.0]
    r = _carry(lim, base, [v], [psi], tool(h), ydot, wheelbase=L)
    assert r[2] == pytest.approx(10.0 * v, abs=1e-12)
    assert abs(r[3]) < (1.2 / 0.6) * 2e-3  # ψ* within 2 mrad of ψ
    np.testing.assert_array_equal(_carry(_carry_limits(h, 0.0), base, [v], [psi], tool(h),
                                         ydot), np.full(4, 7.0))  # fmt: skip


def test_the_carry_does_not_spin_a_base_whose_tool_sits_over_its_axle():
    """h* 2 cm ahead of a diff-drive base's axle, the tool 0.1 m to its left: turning moves h*
    sideways at ω h*_x, and ω = b / h*_x would ask 5 rad/s of it; the damped least squares
    asks at most b / (2ℓ)."""
    from pathfollow.control.redundancy import CARRY_LEVER

    lim = _carry_limits([0.02, 0.0], 0.5)
    r = _carry(lim, [0.0, 0.0, 0.0], [0.0, 0.0], [], [0.02, 0.1, 0.8], [0.0, 0.0, 0.0])
    b = 0.5 * 0.1  # c e_y
    omega_star = r[3]  # r = k_v ω* at rest (no ρ term), k_v = 2c = 1
    assert 0.0 < omega_star <= b / (2.0 * CARRY_LEVER) + 1e-12


def test_the_carry_moves_the_base_toward_a_tool_that_left_its_place():
    """A tool ahead of h* pulls the base forward; to its left, it turns a diff-drive base left
    (a positive yaw rate), steers a car-like base left, and moves an omni base left; at rest
    on a car-like base the steering is not pulled (ψ* = 0 at v = 0)."""
    h = np.array([0.5, 0.0])
    lim = _carry_limits(h, 0.5)
    base, still = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    ahead, left = [0.7, 0.0, 0.8], [0.5, 0.2, 0.8]
    assert _carry(lim, base, [0.0, 0.0], [], ahead, still)[2] > 0.0
    r = _carry(lim, base, [0.0, 0.0], [], left, still)
    assert r[2] == pytest.approx(0.0) and r[3] > 0.0
    r = _carry(lim, base, [0.0, 0.0, 0.0], [], left, still)
    assert r[2] == pytest.approx(0.0) and r[3] > 0.0 and r[4] == 7.0
    assert _carry(lim, base, [0.2], [0.0], left, still)[3] > 0.0
    assert _carry(lim, base, [0.0], [0.1], left, still)[3] == pytest.approx(-2.0 * 0.1)


def test_the_carry_asks_no_base_to_outrun_its_tool_by_more_than_the_cap():
    """A tool 1 m ahead of h* asks the base forward at c e_x = 0.5 m/s; the forward target is
    capped at CARRY_SPEED_SHARE ‖ẏ‖ + CARRY_SPEED_FLOOR (a car-like base at its steering lock
    otherwise shuttled at 0.5 m/s under a tool at 0.1 m/s), on every base kind, and backward
    as forward; a target inside the cap is left as it is."""
    from pathfollow.control.redundancy import CARRY_SPEED_FLOOR, CARRY_SPEED_SHARE

    lim = _carry_limits([0.5, 0.0], 0.5)
    kv = 2.0 * 0.5
    base = [0.0, 0.0, 0.0]
    for ydot in ([0.0, 0.0, 0.0], [0.0, 0.1, 0.0], [0.06, -0.08, 0.3]):  # ‖ẏ‖ 0, 0.1, 0.1
        cap = CARRY_SPEED_SHARE * np.hypot(ydot[0], ydot[1]) + CARRY_SPEED_FLOOR
        assert cap < 0.5  # the case: the uncapped target is beyond the cap
        for gamma_b, psi in (([0.0], [0.0]), ([0.0, 0.0], []), ([0.0, 0.0, 0.0], [])):
            ahead = _carry(lim, base, gamma_b, psi, [1.5, 0.0, 0.8], ydot)
            behind = _carry(lim, base, gamma_b, psi, [-0.5, 0.0, 0.8], ydot)
            assert ahead[2] == pytest.approx(kv * cap, abs=1e-12)
            assert behind[2] == pytest.approx(-kv * cap, abs=1e-12)
    inside = _carry(lim, base, [0.0, 0.0], [], [0.55, 0.0, 0.8], [0.0, 0.0, 0.0])
    assert inside[2] == pytest.approx(kv * 0.5 * 0.05, abs=1e-12)  # c e_x = 0.025 m/s


def test_steering_weight_rises_toward_the_limit():
    from pathfollow.control.redundancy import steering_weights

    w_inv = np.diag([1.0, 2.0, 4.0])
    free = steering_weights(w_inv, np.array([0.0]), 0.5, np.empty((3, 3)))
    near = steering_weights(w_inv, np.array([0.45]), 0.5, np.empty((3, 3)))
    np.testing.assert_allclose(free, w_inv)
    assert near[2, 2] == pytest.approx(4.0 * (1 - 0.9**2))  # W⁻¹ shrinks: steering costs more
    np.testing.assert_allclose(near[:2, :2], w_inv[:2, :2])


def test_the_inertia_weights_make_eq30_gauss_least_constraint():
    """W's arm block M⁻¹ / s (:func:`inertia_weights`): eq. (30)'s minimum is the input whose
    joint accelerations q̈ = M⁻¹(u_m − h) are nearest those of r in the kinetic-energy metric,
    (q̈ − q̈_r)ᵀ M (q̈ − q̈_r) / s, plus the base's inputs' own squares, among those that meet
    the path's rows (eq. 29)."""
    from pathfollow.control.redundancy import inertia_weights

    rng = np.random.default_rng(7)
    n, db = 5, 2
    for _ in range(10):
        Q = rng.normal(size=(n, n))
        M = Q @ Q.T + 0.1 * np.eye(n)
        h, scale = rng.normal(size=n), rng.uniform(0.5, 5.0)
        jacobian, base = rng.normal(size=(3, n)), rng.normal(size=(3, db))
        beta = np.hstack((jacobian @ np.linalg.inv(M), base))  # ÿ = J q̈ + B u_b + ...
        alpha, v, r = rng.normal(size=3), rng.normal(size=3), rng.normal(size=n + db)
        upper = np.triu(M) + np.tril(rng.normal(size=(n, n)), -1)  # (crba's: the upper)
        w_inv = inertia_weights(np.eye(n + db), upper, scale, np.empty((n + db, n + db)))
        np.testing.assert_allclose(w_inv[:n, :n], scale * M)
        np.testing.assert_allclose(w_inv[n:, n:], np.eye(db))
        u = np.empty(n + db)
        resolve(beta, alpha, v, r, w_inv, 0.0, redundancy_work(3, n + db), u)
        np.testing.assert_allclose(beta @ u + alpha, v, atol=1e-9)  # eq. (29)

        def gauss(x, r=r, M=M, h=h, scale=scale):
            qdd, qdd_r = np.linalg.solve(M, x[:n] - h), np.linalg.solve(M, r[:n] - h)
            e = qdd - qdd_r
            return e @ M @ e / scale + (x[n:] - r[n:]) @ (x[n:] - r[n:])

        found = minimize(gauss, np.zeros(n + db), method="SLSQP",
                         constraints={"type": "eq",
                                      "fun": lambda x, b=beta, a=alpha, v=v: b @ x + a - v},
                         options={"ftol": 1e-14, "maxiter": 500})  # fmt: skip
        np.testing.assert_allclose(u, found.x, rtol=1e-5, atol=1e-6)


def test_w_follows_the_inertia_by_default_for_torque_arms_only(tmp_path):
    """``controller.W``: "inertia" by default for a torque-driven arm (W's arm block M(q)⁻¹
    times the median of M's diagonal at the middle posture); the paper's arm, driven by
    voltages, keeps the constant identity; "identity" and numbers give a constant W (the
    built-in scenarios give theirs)."""
    import pinocchio as pin

    from pathfollow.control import Controller, ControllerConfig
    from pathfollow.errors import ConfigError
    from pathfollow.scenarios import load_scenario

    file = tmp_path / "ur5.toml"
    file.write_text(
        'name = "ur5"\n[robot]\narm = "ur5"\nee_frame = "tool0"\nbase = "omni"\n'
        "mount = [0.2, 0.0, 0.4, 0.0]\n[path]\n"
        "waypoints = [[1.0, 0.0, 0.8], [2.0, 0.0, 0.8], [3.0, 0.5, 0.8]]\n"
    )

    def controller(source, *overrides):
        scenario = load_scenario(source, list(overrides))
        robot = scenario.build_robot()
        return robot, scenario.build_controller(robot, scenario.build_path())

    robot, ur5 = controller(str(file))
    arm = robot.arm
    middle = 0.5 * (ur5.limits.q_min + ur5.limits.q_max)
    mass = pin.crba(arm.model, arm.model.createData(), middle)
    assert ur5.gains.inertia_weight == pytest.approx(1.0 / np.median(np.diag(mass)))
    assert controller(str(file), "controller.W='inertia'")[1].gains == ur5.gains
    for given in ("controller.W='identity'", f"controller.W={[1.0] * robot.n_inputs}",
                  "controller.W.arm=1.0", "controller.W.arm='identity'"):  # fmt: skip
        assert controller(str(file), given)[1].gains.inertia_weight == 0.0
    base_only = controller(str(file), "controller.W.base=0.1")[1]  # (the arm's default kept)
    assert base_only.gains == ur5.gains
    np.testing.assert_allclose(np.diag(base_only.w_inv)[robot.n :], 10.0)
    assert controller("tiago")[1].gains.inertia_weight == 0.0  # (its W is given)
    paper = tmp_path / "paper.toml"  # the paper's arm, its DC motors driven by voltages
    paper.write_text(
        'name = "paper"\n[robot]\nmodel = "paper"\noutput_dim = 3\n[path]\n'
        "waypoints = [[1.0, 0.0, 0.6], [2.0, 0.0, 0.6], [3.0, 0.5, 0.6]]\n"
    )
    assert controller(str(paper))[1].gains.inertia_weight == 0.0
    with pytest.raises(ConfigError, match="weights"):
        Controller(robot, ur5.path, ControllerConfig(weights="inertial"))
