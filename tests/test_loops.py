"""The outer loops beyond the paper: the approach speed, the robust term, integral action."""

import numpy as np
import pytest

from pathfollow.control.robust import lyapunov_redesign, robust_parameters
from pathfollow.run import run_scenario
from pathfollow.scenarios import load_scenario


def test_the_approach_speed_changes_nothing_near_the_path_and_caps_the_closing_speed_far():
    from pathfollow.control.loops import transversal_loop

    k0, k1, k2 = 40.0, 38.0, 11.0
    rng = np.random.default_rng(1)
    for _ in range(100):
        xi_int, xi, xi_dot = rng.normal(scale=1e-3, size=(3, 2))
        linear, capped = np.empty(2), np.empty(2)
        assert not transversal_loop(xi_int, xi, xi_dot, k0, k1, k2, 0.0, linear)
        assert not transversal_loop(xi_int, xi, xi_dot, k0, k1, k2, 0.1, capped)
        np.testing.assert_allclose(capped, linear, rtol=1e-12)
    # far out: the law drives ξ̇ toward the capped reference, pointing at the path; ∫ξ holds
    # while the output closes in, and builds while it does not
    v, far, toward = np.empty(2), np.array([0.3, 0.4]), np.array([-0.03, -0.04])
    assert transversal_loop(np.zeros(2), far, toward, k0, k1, k2, 0.1, v)
    np.testing.assert_allclose(v, -k2 * (toward + 0.1 * np.array([0.6, 0.8])))
    assert not transversal_loop(np.zeros(2), far, np.zeros(2), k0, k1, k2, 0.1, v)
    np.testing.assert_allclose(v, -k2 * 0.1 * np.array([0.6, 0.8]))


def test_from_far_off_the_path_the_output_closes_in_at_the_approach_speed():
    overrides = ["duration=10.0", "controller.approach_speed=0.05"]
    result = run_scenario(load_scenario("example1", overrides))
    closing = np.linalg.norm(result.block("xi2"), axis=1)
    t = result.t
    assert np.abs(np.linalg.norm(result.block("xi1"), axis=1)[0] - 0.25) < 0.01
    assert closing[(t > 0.5) & (t < 3.0)].max() < 0.05 * 1.05
    assert closing[(t > 0.5) & (t < 3.0)].min() > 0.05 * 0.95  # at that speed, not slower
    assert np.linalg.norm(result.block("xi1"), axis=1)[t > 8.0].max() < 1e-4


def test_robust_term_shrinks_the_error_a_bounded_mismatch_leaves():
    """ξ̈ = v + δ with |δ| <= ϱ: the Lyapunov redesign cuts the steady error of the PD loop."""
    k1, k2, delta, dt = 20.0, 9.0, 0.8, 1e-3
    finals, layer = [], 1e-3
    for bound in (0.0, 1.0):
        par = robust_parameters(bound, layer, k1, k2)
        x = np.zeros((2, 1))
        for _ in range(20000):
            v = -k1 * x[0] - k2 * x[1]
            if bound:
                lyapunov_redesign(np.zeros(1), x[0], x[1], par, v)
            x = x + dt * np.array([x[1], v + delta])
        finals.append(abs(x[0, 0]))
    assert finals[0] == pytest.approx(delta / k1, rel=1e-3)
    # with the term, the state ends inside the boundary layer ϱ‖w‖ <= ε_b (Khalil §14.2)
    _, _, _, p12, _ = robust_parameters(1.0, layer, k1, k2)
    assert 1.0 * 2.0 * p12 * finals[1] <= layer
    assert finals[1] < 0.5 * finals[0]


def test_with_integral_action_a_constant_mismatch_leaves_no_error_and_the_term_keeps_it():
    k0, k1, k2 = 40.0, 38.0, 11.0  # poles -2, -4, -5
    delta, dt = 0.8, 1e-3
    for bound in (0.0, 0.3):
        par = robust_parameters(bound, 0.01, k1, k2, k0)
        x = np.zeros(3)  # ∫ξ, ξ, ξ̇
        for _ in range(20000):
            v = np.array([-k0 * x[0] - k1 * x[1] - k2 * x[2]])
            if bound:
                lyapunov_redesign(x[:1], x[1:2], x[2:], par, v)
            x = x + dt * np.array([x[1], x[2], v[0] + delta])
        assert abs(x[1]) < 1e-6, (bound, x)
