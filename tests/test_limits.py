"""Hard limits (pathfollow.control.limits, .constrained): they hold in closed loop, they leave
eq. (33) alone when none binds, and when the path cannot be followed within them the output
slows down on the path instead of leaving it."""

from pathlib import Path

import numpy as np
import pytest

from pathfollow.control import Measurement
from pathfollow.control.constrained import LIMITS_SOFT, PATH_RELAXED
from pathfollow.control.qp import SOLVED, qp_work, solve_qp
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario

VIOLATIONS = ("joint_limit_violation_max", "joint_velocity_violation_max",
              "input_violation_max", "base_limit_violation_max")  # fmt: skip


def _run(name, *overrides):
    return run_scenario(load_scenario(name, list(overrides)))


def test_no_binding_limit_leaves_eq33_bit_for_bit():
    on = _run("example1", "duration=3")
    off = _run("example1", "duration=3", "limits.enabled=false")
    assert np.all(on["limit_stage"] == 0)  # no limit bound: the check alone ran
    np.testing.assert_array_equal(on.data, off.data)


@pytest.mark.parametrize("name", ["panda-omni", "tiago"])
def test_builtin_robots_keep_their_velocity_limits(name):
    off = _run(name, "duration=2", "limits.enabled=false").summary()
    on = _run(name, "duration=2")
    summary = on.summary()
    assert off["joint_velocity_violation_max"] > 0.5  # the approach passed them by far
    assert all(summary[k] == 0.0 for k in VIOLATIONS), {k: summary[k] for k in VIOLATIONS}
    assert summary["termination"] == "completed"
    assert np.all(on["limit_stage"] <= 1)  # held with the path exact: no slow-down needed


def test_steering_rate_and_angle_hold_on_a_car_like_base():
    off = _run("ur5-car", "duration=4", "limits.enabled=false").summary()
    on = _run("ur5-car", "duration=4").summary()
    assert off["base_limit_violation_max"] > 0.5  # the steering rate, passed
    assert on["base_limit_violation_max"] == 0.0
    assert on["termination"] == "completed"


def test_a_path_out_of_reach_stops_the_output_on_it_at_the_edge():
    free = _run("panda-fixed-reach", "duration=6", "limits.enabled=false").summary()
    assert "not finite" in free["termination"]  # without limits the arm diverges
    result = _run("panda-fixed-reach", "duration=16")
    summary = result.summary()
    assert summary["termination"] == "completed"
    assert all(summary[k] == 0.0 for k in VIOLATIONS), {k: summary[k] for k in VIOLATIONS}
    t = result.t
    cross = np.linalg.norm(result.block("xi1"), axis=1)
    assert cross[t > 8.0].max() <= 1e-3  # on the path while it waits
    assert abs(result["eta2"][-1]) < 5e-3 and result["eta2_ref"][-1] == pytest.approx(0.1)
    assert summary["speed_limited_fraction"] > 0.5
    line = next(d for d in summary["diagnosis"] if "slowed the output" in d)
    assert "waits on the path at η1" in line and "panda_joint" in line


def test_a_start_outside_a_position_limit_comes_back():
    # the elbow's upper limit is 0°: start 10° beyond it
    result = _run("example1", "duration=3", "initial.q_deg=[10, 45, 10, 0]")
    summary = result.summary()
    assert summary["termination"] == "completed"
    upper = result.hard_limits.q_upper_limit[2]
    assert result["q_3"][0] > upper + 0.17
    assert result["q_3"][-1] <= upper  # back inside
    assert summary["joint_velocity_violation_max"] == 0.0
    assert summary["input_violation_max"] == 0.0


def test_a_start_far_outside_a_position_limit_comes_back_within_the_velocity_limit():
    """234° past the Panda's seventh joint's bound: the barrier alone would ask it back at
    k |h| / 2 = 20 rad/s; the velocity limit (2.6 rad/s) holds on the way back."""
    result = _run("panda-omni", "duration=5", "initial.q_deg=[0, 0, 0, 0, 0, 0, 400]")
    summary = result.summary()
    assert summary["termination"] == "completed"
    limits = result.hard_limits
    assert result["q_7"][0] > limits.q_upper_limit[6] + 4.0
    assert result["q_7"][-1] <= limits.q_upper_limit[6]  # back inside
    assert summary["joint_velocity_violation_max"] == 0.0
    assert summary["input_violation_max"] == 0.0
    assert np.abs(result["dq_7"]).max() > 0.5 * limits.dq_limit[6]  # it came back briskly


def test_a_base_speed_limit_slows_the_output_on_the_path():
    result = _run("experiment-90", "duration=40", "limits.base_speed=[0.05, 1.0]")
    summary = result.summary()
    assert summary["base_limit_violation_max"] == 0.0
    assert np.abs(result["gamma_1"]).max() <= 0.05
    assert summary["speed_limited_fraction"] > 0.5
    t = result.t
    steady = t > 20.0
    cross = np.linalg.norm(result.block("xi1"), axis=1)
    assert cross[steady].max() <= 1e-3  # slower, and still on the path
    assert np.mean(result["eta2"][steady]) < 0.08  # below the 0.1 m/s asked
    assert np.mean(result["eta2"][steady]) > 0.02  # but still moving along


def test_a_speed_above_what_the_base_carries_is_held_to_it_on_the_path():
    """panda-omni asked for 5 m/s (its base carries the tool at 0.9 m/s): uncapped, the
    arm ran ahead of the saturated base until a position barrier pushed the tool forward and
    the output left its path by 260 mm (88 mm at 2 m/s). Held to the base's speed, it stays on
    the path with every limit kept, and the run says so."""
    result = _run("panda-omni", "duration=12", "controller.speed=5")
    summary = result.summary()
    assert summary["speed_cap"] == pytest.approx(0.9, rel=1e-12)
    assert np.abs(result["eta2_ref"]).max() <= summary["speed_cap"] * (1 + 1e-12)
    assert summary["cross_track_max_ss"] <= 1e-3
    assert all(summary[k] == 0.0 for k in VIOLATIONS), {k: summary[k] for k in VIOLATIONS}
    assert summary["speed_limited_fraction"] == 1.0  # held back the whole steady run
    assert np.mean(result["eta2"][result.t > 6.0]) > 0.8  # and still fast
    assert any("controller.speed asks up to 5 m/s" in line for line in summary["diagnosis"])


def test_a_car_like_base_reversing_at_its_speed_cap_stays_on_its_path():
    """ur5-car asked −0.9 m/s along its loop: its speed bound, lowered by the steering as it
    swings toward lock, falls faster than the base may decelerate, and at t = 13.96 s the
    barriers cannot all be held (stage 4) every 8-9 ms. The step that let them go let the
    path go too (the posture's input alone: the shoulder at its torque bound), and each such
    period kicked the output off the path by 0.03 m/s: 8 mm off at 14.2 s. Stage 4's second
    pass, the path within the barriers as nearly held, keeps it within 1 mm."""
    result = _run("ur5-car", "duration=16", "controller.speed=-0.9", "log_rate=1000")
    summary = result.summary()
    assert summary["termination"] == "completed"
    late = result.t > 13.0
    assert np.any(result["limit_stage"][late] == LIMITS_SOFT)  # the barriers gave way there
    assert summary["cross_track_max_ss"] <= 1e-3, summary["cross_track_max_ss"]
    assert all(summary[k] == 0.0 for k in VIOLATIONS), {k: summary[k] for k in VIOLATIONS}


def test_a_speed_the_arm_cannot_give_slows_it_on_the_path_instead_of_off_it():
    """The fixed Panda asked 2 m/s on its loop, which its velocity limits hold to about 1.3:
    the speed loop, asking for the acceleration its whole error gives, kept the output at the
    edge of what the limits allowed each period, and the next period's curve then could not
    be met: 36.5 mm off its path. The speed governor (docs/limits.md) bounds the reference
    at the speed the limits held the output to: it stays on the path, still fast."""
    result = _run("panda-fixed", "duration=8", "controller.speed=2.0")
    summary = result.summary()
    assert summary["cross_track_max_ss"] <= 1e-3
    assert all(summary[k] == 0.0 for k in VIOLATIONS), {k: summary[k] for k in VIOLATIONS}
    assert summary["speed_limited_fraction"] > 0.9
    steady = result.t > summary["settle_s"]
    assert np.mean(result["eta2"][steady]) > 1.0  # of the 2 asked
    governed, asked = result["eta2_governed"], result["eta2_ref"]
    assert np.all(asked == 2.0)  # the log keeps what was asked, and the error from it
    np.testing.assert_array_equal(result["speed_error"], result["eta2"] - asked)
    assert np.all(governed <= asked) and governed[steady].max() < 1.6
    named = result["binding_limit"][steady & (result["limit_stage"] == 0)]
    assert np.all(named >= 0)  # a governed instant names the limit that set its bound


def test_the_speed_governor_lets_go_once_the_speed_asked_is_one_the_limits_give():
    """Asked 2 m/s for 3 s, then 0.3: once the bound has grown past 0.3 m/s the reference is
    the one asked again, exactly, and no limit slows the output."""
    result = _run("panda-fixed", "duration=8", "controller.speed=[[0, 2.0], [3, 2.0], [3.5, 0.3]]")
    late = result.t > 6.0
    held = result.t < 3.0
    assert np.any(result["eta2_governed"][held] < result["eta2_ref"][held])
    np.testing.assert_array_equal(result["eta2_governed"][late], result["eta2_ref"][late])
    assert np.all(result["speed_limited"][late] == 0.0)
    cross = np.linalg.norm(result.block("xi1"), axis=1)
    assert cross[late].max() <= 1e-3
    assert np.abs(result["eta2"][late] - 0.3).max() <= 1e-3


@pytest.mark.parametrize(
    "kind,gamma_max,expected",
    [
        ("diff-drive", [0.9, 1.35], 0.9),
        ("omni", [0.9, 0.5, 1.35], 0.9),
        ("omni", [0.4, 0.7, 1.35], 0.7),
        ("car-like", [0.7], 0.7),
        ("fixed", [], np.inf),
        ("omni", [0.9, np.inf, 1.0], np.inf),
        ("diff-drive", [np.inf, 1.0], np.inf),
    ],
)
def test_the_base_carries_the_tool_at_its_fastest_single_translation(kind, gamma_max, expected):
    from pathfollow.control.controller import base_capacity
    from pathfollow.robot import Base

    got = base_capacity(Base(kind), np.array(gamma_max, dtype=float))
    assert got == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    "times,speeds,cap,want_t,want_v",
    [
        ([0.0], [5.0], 1.0, [0.0], [1.0]),
        ([0.0], [-5.0], 1.0, [0.0], [-1.0]),
        ([0.0, 10.0], [0.0, 5.0], 1.0, [0.0, 2.0, 10.0], [0.0, 1.0, 1.0]),
        ([0.0, 4.0], [-3.0, 3.0], 1.0, [0.0, 4 / 3, 8 / 3, 4.0], [-1.0, -1.0, 1.0, 1.0]),
        (
            [0.0, 1.0, 2.0],
            [0.5, 2.0, 0.5],
            1.0,
            [0.0, 1 / 3, 1.0, 5 / 3, 2.0],
            [0.5, 1.0, 1.0, 1.0, 0.5],
        ),
        ([0.0, 1.0], [0.2, 0.4], 1.0, [0.0, 1.0], [0.2, 0.4]),
    ],
)
def test_a_speed_profile_is_capped_exactly(times, speeds, cap, want_t, want_v):
    from pathfollow.control.controller import capped_profile

    t, v = capped_profile(np.array(times), np.array(speeds), cap)
    np.testing.assert_allclose(t, want_t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, want_v, rtol=0, atol=1e-12)
    dense = np.linspace(-1.0, 11.0, 2001)  # min(max(profile, −cap), cap) at every instant
    clipped = np.clip(np.interp(dense, times, speeds), -cap, cap)
    np.testing.assert_allclose(np.interp(dense, t, v), clipped, rtol=0, atol=1e-12)


def test_a_speed_the_base_carries_leaves_the_reference_alone():
    scenario = load_scenario("panda-omni", ["controller.speed=[[0.0, 0.1], [5.0, 0.85]]"])
    robot = scenario.build_robot()
    controller = scenario.build_controller(robot, scenario.build_path())
    assert controller.speed_cap == pytest.approx(0.9)
    np.testing.assert_array_equal(controller.reference.profile_v, [0.1, 0.85])
    assert controller.notes == []


def test_the_solver_does_not_claim_a_solution_it_lost():
    """A QP the step met at the Panda's reach edge (β nearly singular): daqp proves it
    infeasible; the solver must not return SOLVED with a row passed."""
    z = np.load(Path(__file__).with_name("nearly_dependent_qp.npz"))
    H, g, E, f, C, d = (z[k] for k in ("H", "g", "E", "f", "C", "d"))
    me = int(z["me"])
    work = qp_work(len(g), E.shape[0], len(d))
    outcome, _ = solve_qp(H, g, E, f, me, C, d, len(d), 1e-9, 200, work)
    if outcome == SOLVED:
        on = np.isfinite(d)
        assert np.all(C[on] @ work.x <= d[on] + 1e-6 * (1 + np.abs(d[on])))
        assert np.allclose(E[:me] @ work.x, f[:me], atol=1e-6)


def test_a_car_like_base_s_speed_bound_narrows_toward_full_steering_lock():
    """The base's speed rows (the speed after one held period) give the bound scaled by
    max(share, 1 − (ψ/ψ_max)²): the whole bound with the steering straight, the share at and
    past full lock, either sign of ψ; with the share at 1 the steering does not lower it."""
    from pathfollow.control.limits import LimitsConfig, hard_limits, limit_rows, row_count

    n, db, ds = 2, 1, 1
    ni = n + db + ds
    for share in (0.25, 1.0):
        lim = hard_limits(
            LimitsConfig(base_speed=[0.8], base_acceleration=[2.0], steering_speed_share=share),
            -np.ones(n), np.ones(n), np.full(n, 2.0), -np.full(n, 10.0), np.full(n, 10.0), db,
            0.6, 1.0, ["a", "b"],
        )  # fmt: skip
        psi_max, bound = lim.psi_max, lim.gamma_max[0]
        for frac in (0.0, 0.5, -0.8, 1.0, -1.2):
            C, d = np.zeros((row_count(n, db, ds), ni)), np.zeros(row_count(n, db, ds))
            gamma, psi, zero = np.array([0.1]), np.array([frac * psi_max]), np.zeros(n)
            limit_rows(lim, zero, zero, zero, gamma, psi, np.eye(n), zero, np.ones(n), zero,
                       -10.0, 1e-3, C, d)  # fmt: skip
            r = 6 * n  # the base's first row: reach u_b <= d (upper), −reach u_b <= d (lower)
            reach, decay = C[r, n], np.exp(-10.0 * 1e-3)
            kept = bound * max(share, 1.0 - frac * frac)
            # the speed after the period at the largest (smallest) u_b each row lets through
            assert decay * gamma[0] + d[r] == pytest.approx(kept, rel=1e-12)
            assert C[r + 1, n] == -reach
            assert decay * gamma[0] - d[r + 1] == pytest.approx(-kept, rel=1e-12)


def test_the_check_and_the_rows_are_the_same_limits():
    """The step first checks eq. (33)'s u limit by limit (passes_a_limit), and only builds the
    rows C u <= d (limit_rows) when one is passed: both must say the same of any state and
    input, with and without the joints' own damping, past a bound or inside it, with and
    without a velocity drift to correct."""
    from pathfollow.control.constrained import _inverse_diagonal
    from pathfollow.control.limits import (
        LimitsConfig,
        hard_limits,
        limit_rows,
        passes_a_limit,
        row_count,
    )

    rng = np.random.default_rng(5)
    n, db, ds = 4, 2, 1
    ni = n + db + ds
    agreed = passed = 0
    for trial in range(400):
        lower = -rng.uniform(0.5, 2.0, n)
        upper = rng.uniform(0.5, 2.0, n)
        lim = hard_limits(
            LimitsConfig(base_speed=[0.5, 1.0], base_acceleration=[1.0, 2.0]), lower, upper,
            rng.uniform(0.5, 2.0, n), -rng.uniform(5, 20, n), rng.uniform(5, 20, n), db, 0.6,
            1.0, [f"j{i}" for i in range(n)],
        )  # fmt: skip
        Q = rng.normal(size=(n, n))
        M = Q @ Q.T + n * np.eye(n)
        L = np.linalg.cholesky(M)
        minv = np.linalg.inv(M)
        diag = np.zeros(n)
        _inverse_diagonal(L, n, diag, np.zeros(n))
        np.testing.assert_allclose(diag, np.diag(minv), rtol=1e-12)
        gain = rng.uniform(0.5, 2.0, n)
        damping = rng.uniform(0.0, 50.0, n) if trial % 2 else np.zeros(n)
        # every third trial well inside every limit, so that both verdicts occur
        inside = 0.3 if trial % 3 == 0 else 1.0
        q = rng.uniform(lower - 0.1, upper + 0.1) * inside
        dq = rng.uniform(-2.5, 2.5, n) * inside * 0.1 if inside < 1 else rng.uniform(-2.5, 2.5, n)
        gamma_b = rng.uniform(-1.2, 1.2, db) * inside
        psi = rng.uniform(-0.7, 0.7, ds) * inside
        fq = rng.normal(size=n) * inside
        drift = rng.uniform(-0.05, 0.05, n) if trial % 2 else np.zeros(n)
        u = rng.normal(size=ni) * (0.1 * inside if inside < 1 else rng.choice([0.1, 1.0, 10.0]))
        C, d = np.zeros((row_count(n, db, ds), ni)), np.zeros(row_count(n, db, ds))
        limit_rows(lim, q, dq, drift, gamma_b, psi, minv, fq, gain, damping, -10.0, 1e-3, C, d)
        qdd = fq + minv @ (gain * u[:n])
        on = np.isfinite(d)
        excess = (C[on] @ u - d[on]) / (1.0 + np.abs(d[on]))
        if np.min(np.abs(excess)) < 1e-6:
            continue  # on a bound: the two normalize their tolerance differently
        check = passes_a_limit(lim, q, dq, drift, gamma_b, psi, qdd, diag, damping, u, -10.0,
                               1e-3, 1e-9)  # fmt: skip
        assert check == bool(np.any(excess > 0.0)), trial
        agreed += 1
        passed += check
    assert agreed > 300 and 50 < passed < agreed  # both verdicts were met


def test_the_holding_check_and_the_holding_rows_are_the_same_limits():
    """The holding rows (an arm too weak for its own weight somewhere): the step's check
    (passes_holding, from q̈) and the rows C u <= d (holding_rows, in u) say the same of any
    state and input, inside the holding set or outside it."""
    from pathfollow.control.limits import (
        HOLDING_ROWS_SHARE,
        LimitsConfig,
        hard_limits,
        holding_rows,
        passes_holding,
    )

    rng = np.random.default_rng(11)
    n = 5
    agreed = passed = 0
    for trial in range(400):
        u_max = rng.uniform(5, 20, n)
        gain = rng.uniform(0.5, 2.0, n)
        lim = hard_limits(LimitsConfig(), -np.ones(n), np.ones(n), np.ones(n), -u_max, u_max, 0,
                          np.inf, np.inf, [f"j{i}" for i in range(n)], None, gain)  # fmt: skip
        assert lim.holding
        np.testing.assert_allclose(lim.g_upper, HOLDING_ROWS_SHARE * gain * u_max)
        np.testing.assert_allclose(lim.g_lower, -HOLDING_ROWS_SHARE * gain * u_max)
        Q = rng.normal(size=(n, n))
        minv = np.linalg.inv(Q @ Q.T + n * np.eye(n))
        gravity = rng.uniform(-1.0, 1.0, n) * gain * u_max  # some outside the set
        jacobian = rng.normal(size=(n, n)) * 5.0
        curvature = rng.normal(size=n) * (0.0 if trial % 2 else 3.0)
        dq, fq = rng.normal(size=n), rng.normal(size=n)
        u = rng.normal(size=n) * rng.choice([0.1, 1.0, 10.0])
        C, d = np.zeros((2 * n + 3, n)), np.zeros(2 * n + 3)
        holding_rows(lim, gravity, jacobian, curvature, dq, minv, fq, gain, 3, C, d)
        assert not C[:3].any() and not d[:3].any()  # from row ``first`` on
        excess = (C[3:] @ u - d[3:]) / (1.0 + np.abs(d[3:]))
        if np.min(np.abs(excess)) < 1e-6:
            continue
        qdd = fq + minv @ (gain * u)
        check = passes_holding(lim, gravity, jacobian, curvature, dq, qdd, 1e-9)
        assert check == bool(np.any(excess > 0.0)), trial
        agreed += 1
        passed += check
    assert agreed > 300 and 50 < passed < agreed


def test_the_holding_terms_are_gravity_and_its_derivatives():
    """Arm.holding_terms (the holding rows' G(q), ∂G/∂q, q̇ᵀ∇²G_i q̇) against central
    differences of G and of ∂G/∂q, on Bravo 7 (an arm that needs the rows) at random
    postures and velocities."""
    from pathfollow.robot import make_robot

    arm = make_robot(arm="bravo7_no_ee", ee_frame="contact_point", base="fixed").arm
    rng = np.random.default_rng(2)
    n = arm.n
    gravity, jacobian, curvature = np.zeros(n), np.zeros((n, n)), np.zeros(n)
    for _ in range(20):
        q = rng.uniform(np.maximum(arm.lower, -3), np.minimum(arm.upper, 3))
        dq = rng.normal(size=n)
        arm.holding_terms(q, dq, gravity, jacobian, curvature)
        np.testing.assert_allclose(gravity, arm.gravity_torque(q), atol=1e-12)
        h = 1e-6
        numeric = np.column_stack([
            (arm.gravity_torque(q + h * e) - arm.gravity_torque(q - h * e)) / (2 * h)
            for e in np.eye(n)
        ])  # fmt: skip
        scale = np.max(np.abs(numeric))
        np.testing.assert_allclose(jacobian, numeric, atol=1e-7 * scale)
        plus, minus = np.zeros(n), np.zeros(n)
        jp, jm = np.zeros((n, n)), np.zeros((n, n))
        arm.holding_terms(q + h * dq, dq, plus, jp, plus.copy())
        arm.holding_terms(q - h * dq, dq, minus, jm, minus.copy())
        second = (jp - jm) @ dq / (2 * h)  # d/dt (∂G/∂q q̇) at q̈ = 0
        np.testing.assert_allclose(curvature, second, atol=1e-5 * max(np.abs(second).max(), 1))
        arm.holding_terms(q, np.zeros(n), gravity, jacobian, curvature)
        assert not curvature.any()


def _toward_its_bound(joint, inside_deg, share, *overrides):
    """panda-fixed with joint ``joint`` (0-based) started ``inside_deg`` inside its upper
    bound, moving toward it at ``share`` of its velocity limit."""
    scenario = load_scenario("panda-fixed")
    robot = scenario.build_robot()
    controller = scenario.build_controller(robot, scenario.build_path())
    start = scenario.initial_state(robot, controller)
    q, dq = np.degrees(start.q), np.zeros(robot.n)
    hard = controller.hard_limits
    q[joint] = np.degrees(hard.q_upper_limit[joint]) - inside_deg
    dq[joint] = share * hard.dq_limit[joint]
    sets = [f"initial.q_deg={[float(v) for v in q]}", f"initial.dq={[float(v) for v in dq]}"]
    return _run("panda-fixed", *sets, *overrides)


@pytest.mark.parametrize("joint", [3, 5])
def test_a_joint_moving_fast_toward_its_bound_is_braked_before_it(joint):
    """1° inside its bound at 0.9 of its velocity limit: the exponential barrier alone let the
    Panda's fourth and sixth joints pass their bounds by 56 and 71 mrad (it is forward
    invariant only from ḣ + k h >= 0); the braking row stops them inside."""
    result = _toward_its_bound(joint, 1.0, 0.9, "duration=2")
    summary = result.summary()
    assert summary["termination"] == "completed"
    assert all(summary[k] == 0.0 for k in VIOLATIONS), {k: summary[k] for k in VIOLATIONS}
    assert result.block("dq")[1, joint] < 0.8 * result.hard_limits.dq_limit[joint]  # braked
    assert summary["cross_track_max_ss"] < 5e-3  # and back on its path


def test_a_joint_too_fast_to_brake_passes_its_bound_least_and_keeps_the_velocity_limits():
    """The Panda's second joint 0.1° inside its bound at 0.9 of its velocity limit cannot
    stop in time with its 87 N·m: the barriers give way (stage 4) and the joint passes its
    bound by less than half what the exponential barrier alone let it (63 mrad), while no
    neighbour is driven past its velocity limit to help it (with a squared penalty alone, the
    sixth went to 8.5 rad/s against 2.6), and the run says so."""
    result = _toward_its_bound(1, 0.1, 0.9, "duration=1", "log_rate=1000")
    summary = result.summary()
    assert summary["termination"] == "completed"
    assert 0.0 < summary["joint_limit_violation_max"] < 0.03
    assert summary["joint_velocity_violation_max"] == 0.0
    assert summary["input_violation_max"] == 0.0
    assert result["limit_stage"][0] == LIMITS_SOFT  # from the first period
    line = next(d for d in summary["diagnosis"] if "passed its position limit" in d)
    assert line.startswith("panda_joint2 ") and "barriers gave way" in line


@pytest.mark.parametrize("base_acceleration", [None, [1e6, 1e6, 1e6]])
def test_a_joint_driven_past_its_barrier_by_its_neighbours_is_held(tmp_path, base_acceleration):
    """A 12-joint chain (an arm the project was not tuned for) on an omni base with base speed
    limits, 1.3 m off its path: its seventh joint, driven by its neighbours with its barrier
    binding, gained period after period what the period's changing q̈ added to the one its
    start predicted. It passed its limit by 3 mrad (the base's accelerations unbounded), and
    by 2 mrad, with the barrier tightened only past the margined bound, once the base's
    accelerations were bounded by default; tightened while the joint moves toward its bound,
    every joint stays inside even its margined bounds, with either base."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from bench_robots import chain_urdf

    (tmp_path / "chain12.urdf").write_text(chain_urdf(12))
    (tmp_path / "s.toml").write_text(
        'name = "chain12-omni"\nduration = 6.0\nsettle_s = 0.0\n'
        '[robot]\nurdf = "chain12.urdf"\nee_frame = "tool"\nbase = "omni"\n'
        "mount = [0.0, 0.0, 0.3, 0.0]\n"
        "[path]\nwaypoints = [[1.5, 0.0, 1.0], [0.0, 1.5, 1.1], [-1.5, 0.0, 1.0], "
        "[0.0, -1.5, 0.9], [1.5, 0.0, 1.0]]\nclosed = true\n"
        "[controller]\nspeed = 0.15\n[limits]\nbase_speed = [0.1, 0.1, 0.5]\n"
        + (f"base_acceleration = {base_acceleration}\n" if base_acceleration else "")
    )
    result = run_scenario(load_scenario(str(tmp_path / "s.toml")))
    s = result.summary()
    assert s["termination"] == "completed"
    assert s["joint_limit_violation_max"] == 0.0
    assert s["joint_velocity_violation_max"] == 0.0
    q, hard = result.block("q"), result.hard_limits  # the margined bounds
    assert np.all(q <= hard.q_upper) and np.all(q >= hard.q_lower)


def test_the_base_rows_are_named_after_the_input_they_bound():
    """The diagnosis names the binding row: "base forward speed speed upper" said a word
    twice."""
    from pathfollow.control.limits import limit_names

    names = limit_names(["j"], ("forward speed [m/s]", "yaw rate [rad/s]"), 1)
    assert names[6:] == [
        "base forward speed upper", "base forward speed lower",
        "base forward speed acceleration upper", "base forward speed acceleration lower",
        "base yaw rate upper", "base yaw rate lower",
        "base yaw rate acceleration upper", "base yaw rate acceleration lower",
        "steering angle upper", "steering angle lower", "steering rate upper",
        "steering rate lower",
    ]  # fmt: skip


def test_the_holding_rows_sit_between_the_limits_and_the_obstacles_by_name():
    """The binding row's index names it: with the holding rows (Bravo 7) and an obstacle,
    the names follow the QP's rows (the limits', two holding rows a joint, then the
    obstacles'), and an arm that needs no holding rows has none."""
    from pathfollow.control import Controller, ControllerConfig
    from pathfollow.control.obstacles import Obstacle
    from pathfollow.path import Path
    from pathfollow.robot import make_robot

    path = Path.from_waypoints([[0, 0, 0.5], [1, 0, 0.5], [1, 1, 0.5], [0, 1, 0.5], [0, 0, 0.5]],
                               closed=True)  # fmt: skip
    obstacle = Obstacle("sphere", (3.0, 3.0, 1.0), radius=0.2)
    for arm, frame, holding in (("bravo7_no_ee", "contact_point", True),
                                ("panda", "panda_hand_tcp", False)):  # fmt: skip
        robot = make_robot(arm=arm, ee_frame=frame, base="omni")
        controller = Controller(robot, path, ControllerConfig(), [obstacle])
        n = robot.n
        names = controller.limit_names
        assert controller.hard_limits.holding is holding
        assert len(names) == controller._constrained.C.shape[0]
        first = 6 * n + 4 * 3  # an omni base: three velocity inputs
        if holding:
            assert names[first : first + 2] == [
                f"{robot.arm.joint_names[0]} holding upper",
                f"{robot.arm.joint_names[0]} holding lower",
            ]
            assert not any("holding" in m for m in names[first + 2 * n :])
        else:
            assert not any("holding" in m for m in names)
        assert names[first - 1].startswith("base ")  # the limits' last row
        assert names[-1].startswith("obstacle 1 (sphere) and "), names[-1]


UR5_CAR_LOOP = """
name = "ur5-car-loop"
duration = 40.0
[robot]
arm = "ur5"
ee_frame = "tool0"
base = "car-like"
mount = [0.2, 0.0, 0.4, 0.0]
wheelbase = 0.8
[path]
closed = true
waypoints = [[0.5265, 0.1381, 0.1385], [1.2181, 0.4911, 0.1385], [1.9935, 0.4510, 0.1385],
  [2.6450, 0.0285, 0.1385], [2.9980, -0.6631, 0.1385], [2.9579, -1.4385, 0.1385],
  [2.5354, -2.0900, 0.1385], [1.8438, -2.4429, 0.1385], [1.0684, -2.4028, 0.1385],
  [0.4169, -1.9804, 0.1385], [0.0640, -1.2888, 0.1385], [0.1041, -0.5134, 0.1385],
  [0.5265, 0.1381, 0.1385]]
"""


def test_a_car_like_base_s_acceleration_is_bounded_by_default_and_the_path_gives_way(tmp_path):
    """The state of a UR5 on MuJoCo's car-like base the step before its run went NaN (the
    robot zoo's loop, 25.59 s: reversing at 2.8 m/s, the steering angle and rate at their
    bounds): the cross-track rows could be kept exact only by a base acceleration of
    2223 m/s², and an unbounded base (the paper's) is asked for what no base gives: that, or,
    as the path gives way, 94 m/s² (the two stages' rows are nearly dependent here, and which
    one stands turns on the last bits of the Jacobian: a 1e-15 rad change of q flips it). By
    default a car-like base's acceleration is bounded, beyond a real base's (robot.base.KINDS'
    acceleration), and the path's rows give way instead (stage 3)."""
    from pathfollow.robot.base import KINDS

    (default_bound,) = KINDS["car-like"].acceleration

    file = tmp_path / "ur5-car.toml"
    file.write_text(UR5_CAR_LOOP)
    gamma = -2.808492465465469
    state = Measurement(
        np.array([1.79795692, 2.74860108, -0.00645383, -2.27000086, -1.36006271, -2.63304331]),
        np.array([0.12254644, -0.84588304, 1.92284628, -2.56618046, 0.07433786, 2.8807731]),
        np.array([1.74532024, 1.44263204, -0.2518573]), np.array([0.33167455]),
    )  # fmt: skip
    rates = {}
    for bound in ([], ["limits.base_acceleration=[1e6]"]):  # (its speed as in that run: free)
        scenario = load_scenario(str(file), ["limits.base_speed=[1e6]", *bound])
        robot = scenario.build_robot()
        controller = scenario.build_controller(robot, scenario.build_path())
        controller.state.gamma_b = [gamma]
        controller.state.speed_integral = -0.1228078
        controller.state.arrays.t[0] = 25.591
        controller.state.arrays.lam[0] = 1.36004999
        command = controller.step(state, 1e-3)
        stage = command.diagnostics[controller.diagnostics_slices["limit_stage"]][0]
        rates[bool(bound)] = (controller.gains.rho * gamma + command.u[robot.n], stage)
    assert abs(rates[True][0]) > 5.0 * 9.81  # the absurd one: 5 g and more
    assert abs(rates[False][0]) <= default_bound
    assert rates[False][1] == PATH_RELAXED  # the cross-track gives way, not the base's bound


def test_a_real_base_s_speeds_and_accelerations_are_bounded_by_default_the_paper_s_are_not():
    """A base's |γ_b| and |γ̇_b| are bounded by its kind's defaults (robot.base.KINDS: 1 m/s,
    1.5 rad/s; 1 m/s², 2 rad/s² on a diff-drive base, 2 m/s² on a car-like one) when the
    scenario gives none; the paper's own robot keeps the paper's ideal base, unbounded;
    ``[limits] base_speed`` and ``base_acceleration`` override both."""
    from pathfollow.robot.base import KINDS

    def bounds(name, *overrides):
        scenario = load_scenario(name, list(overrides))
        robot = scenario.build_robot()
        hard = scenario.build_controller(robot, scenario.build_path()).hard_limits
        return hard.gamma_limit, hard.gamma_dot_max

    assert KINDS["diff-drive"].speed == (1.0, 1.5)
    assert KINDS["diff-drive"].acceleration == (1.0, 2.0)
    for name, kind in [("tiago", "diff-drive"), ("panda-omni", "omni"), ("ur5-car", "car-like")]:
        speed, acceleration = bounds(name)  # a URDF arm on each kind
        np.testing.assert_array_equal(speed, KINDS[kind].speed)
        np.testing.assert_array_equal(acceleration, KINDS[kind].acceleration)
    speed, acceleration = bounds("example1")  # the paper's robot
    assert np.all(np.isinf(speed)) and np.all(np.isinf(acceleration))
    speed, acceleration = bounds("example1", "limits.base_acceleration=[0.5, 1.5]")
    assert np.all(np.isinf(speed))
    np.testing.assert_array_equal(acceleration, [0.5, 1.5])
    speed, acceleration = bounds(
        "tiago", "limits.base_speed=[0.4, 0.8]", "limits.base_acceleration=[3.0, 6.0]"
    )
    np.testing.assert_array_equal(speed, [0.4, 0.8])
    np.testing.assert_array_equal(acceleration, [3.0, 6.0])
