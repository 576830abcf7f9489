"""Bad input through the Python API: a :class:`PathfollowError` (a ValueError) that names the
argument; never a numba TypingError, a pinocchio error, an IndexError, a LinAlgError or a
silent NaN. A refused step leaves the controller as it was."""

from __future__ import annotations

import numpy as np
import pytest

from curves import loop3d
from pathfollow import Path
from pathfollow.control import Controller, ControllerConfig, ControllerState, Measurement
from pathfollow.errors import PathfollowError
from pathfollow.robot import RobotState, paper_robot
from pathfollow.sim import simulate

GOOD_Q = np.radians([90.0, 45.0, -80.0, 0.0])
GOOD_BASE = np.array([1.75, -0.72, np.pi / 2])


@pytest.fixture(scope="module")
def robot():
    return paper_robot()


@pytest.fixture(scope="module")
def path():
    return Path.from_waypoints(loop3d(), closed=True)


def _controller(robot, path, **overrides):
    config = dict(speed=0.1, rho=-10.0, weights=[20.0, 20.0, 20.0, 20.0, 0.1, 0.1])
    config.update(overrides)
    return Controller(robot, path, ControllerConfig(**config))


def _good():
    return Measurement(GOOD_Q.copy(), np.zeros(4), GOOD_BASE.copy())


BAD_MEASUREMENTS = [
    ("q", Measurement(GOOD_Q[:3], np.zeros(4), GOOD_BASE), "measurement.q: got shape (3,)"),
    ("q", Measurement(GOOD_Q.reshape(2, 2), np.zeros(4), GOOD_BASE), "measurement.q: got shape"),
    ("q", Measurement(["a", "b", "c", "d"], np.zeros(4), GOOD_BASE), "measurement.q: got"),
    ("q", Measurement(GOOD_Q + 0j, np.zeros(4), GOOD_BASE), "measurement.q: got"),
    ("q", Measurement(np.array([np.nan, 0, 0, 0]), np.zeros(4), GOOD_BASE), "must be finite"),
    ("dq", Measurement(GOOD_Q, np.array([0, np.inf, 0, 0.0]), GOOD_BASE), "measurement.dq"),
    ("dq", Measurement(GOOD_Q, np.zeros(5), GOOD_BASE), "measurement.dq: got shape (5,)"),
    ("base", Measurement(GOOD_Q, np.zeros(4), np.array([np.nan, 0, 0.0])), "measurement.base"),
    ("base", Measurement(GOOD_Q, np.zeros(4), np.zeros(2)), "measurement.base: got shape (2,)"),
    ("psi", Measurement(GOOD_Q, np.zeros(4), GOOD_BASE, np.array([0.1])),
     "measurement.psi: got shape (1,); expected 0 steering angle(s) [rad] (none for a diff-drive"),
    ("all", (GOOD_Q, np.zeros(4), GOOD_BASE), "measurement: got tuple"),
]  # fmt: skip


@pytest.mark.parametrize("field,measurement,needle", BAD_MEASUREMENTS,
                         ids=[f"{c[0]}-{i}" for i, c in enumerate(BAD_MEASUREMENTS)])  # fmt: skip
def test_a_bad_measurement_is_refused_by_name_and_changes_nothing(
    robot, path, field, measurement, needle
):
    fresh, used = _controller(robot, path), _controller(robot, path)
    for _ in range(3):  # a controller with a warm start and some state
        fresh.step(_good(), 1e-3)
        used.step(_good(), 1e-3)
    with pytest.raises(PathfollowError) as info:
        used.step(measurement, 1e-3)
    assert isinstance(info.value, ValueError)
    assert needle in str(info.value)
    a, b = fresh.step(_good(), 1e-3), used.step(_good(), 1e-3)  # as if never refused
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.diagnostics, b.diagnostics)


@pytest.mark.parametrize("dt", [0.0, -1e-3, float("nan"), float("inf"), "0.001", None, True])
def test_a_bad_step_length_is_refused_and_changes_nothing(robot, path, dt):
    fresh, used = _controller(robot, path), _controller(robot, path)
    fresh.step(_good(), 1e-3)
    used.step(_good(), 1e-3)
    with pytest.raises(PathfollowError, match=r"^dt: got "):
        used.step(_good(), dt)
    a, b = fresh.step(_good(), 1e-3), used.step(_good(), 1e-3)
    np.testing.assert_array_equal(a.diagnostics, b.diagnostics)


@pytest.mark.parametrize("dt", [1.0, 10.0, 1e9])
def test_a_step_of_a_second_or_more_is_milliseconds_given_for_seconds(robot, path, dt):
    fresh, used = _controller(robot, path), _controller(robot, path)
    fresh.step(_good(), 1e-3)
    used.step(_good(), 1e-3)
    with pytest.raises(
        PathfollowError,
        match=rf"^dt: got {dt!r}; expected the step's length "
        r"in seconds, less than 1 s \(a control rate above 1 Hz; 1 ms is 0.001\)$",
    ):
        used.step(_good(), dt)
    a, b = fresh.step(_good(), 1e-3), used.step(_good(), 1e-3)
    np.testing.assert_array_equal(a.diagnostics, b.diagnostics)  # as if never refused
    assert _controller(robot, path).step(_good(), 0.999).u.shape == a.u.shape  # (just under)


@pytest.mark.parametrize("dt", [-1.0, -1e-3, 0.0, float("nan")])
def test_a_first_step_of_a_bad_length_is_refused(robot, path, dt):
    """(−1 was the unchecked length's sentinel: a first step of −1 s ran.)"""
    controller = _controller(robot, path)
    with pytest.raises(PathfollowError, match=r"^dt: got "):
        controller.step(_good(), dt)
    assert controller.state.t == 0.0


@pytest.mark.parametrize("engine", ["model", "mujoco"])
@pytest.mark.parametrize("dt", [-1e-3, 0.0, float("inf"), "0.001"])
def test_a_plant_refuses_a_hold_of_a_bad_length(robot, engine, dt):
    """RK4 with a negative dt integrates backwards; MuJoCo was handed a negative timestep."""
    from pathfollow.sim.plant import NominalPlant

    if engine == "model":
        plant = NominalPlant(robot)
    else:
        from pathfollow.sim.mujoco_plant import MujocoPlant, PlantConfig

        plant = MujocoPlant(robot, PlantConfig())
    plant.reset(RobotState(GOOD_Q, np.zeros(4), GOOD_BASE))
    before = plant.state().copy()
    u_m, gamma_b = np.zeros(4), np.zeros(2)
    with pytest.raises(PathfollowError, match=r"^dt: got .*; expected the hold's length"):
        plant.advance(dt, u_m, gamma_b, np.zeros(0))
    np.testing.assert_array_equal(plant.state(), before)
    plant.advance(1e-3, u_m, gamma_b, np.zeros(0))  # and a good hold still runs


@pytest.mark.parametrize("engine", ["model", "mujoco"])
@pytest.mark.parametrize(
    "inputs,name",
    [
        ((np.zeros(3), np.zeros(2), np.zeros(0)), "u_m"),  # one joint short: ran, silently
        ((np.zeros(4), np.zeros(3), np.zeros(0)), "gamma_b"),
        ((np.zeros(4), np.zeros(2), np.zeros(1)), "gamma_s"),  # a steering rate, no steering
        (("0 0 0 0", np.zeros(2), np.zeros(0)), "u_m"),
        ((np.zeros(4), [1j, 0.0], np.zeros(0)), "gamma_b"),
        ((np.zeros((4, 1)), np.zeros(2), np.zeros(0)), "u_m"),
    ],
    ids=["short u_m", "long gamma_b", "gamma_s without steering", "text", "complex", "column"],
)
def test_a_plant_refuses_inputs_of_the_wrong_shape_and_takes_lists(robot, engine, inputs, name):
    """A plant's inputs: float vectors of the robot's sizes, or a ConfigError naming the
    argument, the state untouched. Before, the model plant and MuJoCo drove three of the four
    joints from a u_m of three (the fourth kept the last period's), and a list was refused by
    numba with a page of its internals."""
    from pathfollow.sim.plant import NominalPlant

    if engine == "model":
        plant = NominalPlant(robot)
    else:
        from pathfollow.sim.mujoco_plant import MujocoPlant

        plant = MujocoPlant(robot)
    plant.reset(RobotState(GOOD_Q, np.zeros(4), GOOD_BASE))
    before = plant.state().copy()
    with pytest.raises(PathfollowError, match=rf"^{name}: got .*; expected \d+ "):
        plant.advance(1e-3, *inputs)
    np.testing.assert_array_equal(plant.state(), before)
    from_lists = plant.advance(1e-3, [0.0, 0.0, 0.0, 0.0], [0.1, 0], [])
    assert np.isfinite(from_lists).all()


@pytest.mark.parametrize("engine", ["model", "mujoco"])
@pytest.mark.parametrize(
    "state,name",
    [
        (RobotState(GOOD_Q[:3], np.zeros(4), GOOD_BASE), "q"),
        (RobotState(np.array([0.5]), np.zeros(4), GOOD_BASE), "q"),
        (RobotState(GOOD_Q, np.zeros(5), GOOD_BASE), "dq"),
        (RobotState(GOOD_Q, np.zeros(4), GOOD_BASE[:2]), "base"),
        (RobotState(GOOD_Q, np.zeros(4), GOOD_BASE, np.zeros(1)), "psi"),
        (RobotState(np.array([np.nan, 0.0, 0.0, 0.0]), np.zeros(4), GOOD_BASE), "q"),
        (RobotState(GOOD_Q, np.zeros(4), np.array([0.0, np.inf, 0.0])), "base"),
        (RobotState(GOOD_Q, "0 0 0 0", GOOD_BASE), "dq"),
    ],
    ids=[
        "short q",
        "one q",
        "long dq",
        "short base",
        "psi, no steering",
        "NaN q",
        "inf base",
        "text dq",
    ],
)
def test_a_plant_refuses_to_start_from_a_state_of_the_wrong_shape(robot, engine, state, name):
    """Before, the model plant packed a short q into a state vector one short (and ran), and
    MuJoCo reset itself to zeros from a NaN, silently, or raised numpy's broadcast error."""
    from pathfollow.sim.plant import NominalPlant

    if engine == "model":
        plant = NominalPlant(robot)
    else:
        from pathfollow.sim.mujoco_plant import MujocoPlant

        plant = MujocoPlant(robot)
    with pytest.raises(PathfollowError, match=rf"^state\.{name}: got .*; expected "):
        plant.reset(state)
    lists = RobotState(list(GOOD_Q), [0.0] * 4, list(GOOD_BASE))  # (converted; MuJoCo's arm
    np.testing.assert_allclose(plant.reset(lists)[:4], GOOD_Q, atol=1e-4)  # sags µrad)


def test_a_step_that_starts_with_a_nan_is_refused(robot, path):
    controller = _controller(robot, path)  # no warm start yet: the global search must not run
    with pytest.raises(PathfollowError, match=r"measurement\.base: got \[nan"):
        controller.step(Measurement(GOOD_Q, np.zeros(4), np.array([np.nan, 0.0, 0.0])), 1e-3)
    assert controller.state.lam is None and controller.state.t == 0.0


def test_lists_are_measurements_too(robot, path):
    a, b = _controller(robot, path), _controller(robot, path)
    ca = a.step(_good(), 1e-3)
    cb = b.step(Measurement(list(GOOD_Q), [0, 0, 0, 0], list(GOOD_BASE), []), 1e-3)
    np.testing.assert_array_equal(ca.u, cb.u)


BAD_CONFIGS = [
    ({"damping_threshold": -1.0}, "damping_threshold: got -1.0"),
    ({"stop_gain": -1.0}, "stop_gain: got -1.0"),
    ({"stop_gain": float("nan")}, "stop_gain: got nan"),
    ({"target_eta": float("nan")}, "target_eta: got nan"),
    ({"target_eta": "far"}, "target_eta: got 'far'"),
    ({"boundary_layer": 0.0}, "boundary_layer: got 0.0"),
    ({"robust_bound": -0.5}, "robust_bound: got -0.5"),
    ({"rho": 1.0}, "rho: got 1.0"),
    ({"input_limits": [12.0, -12.0, 12.0, 12.0]}, "input_limits[1]: got -12.0"),
    ({"input_limits": [12.0, 12.0]}, "input_limits: got [12.0, 12.0]; expected 4"),
    ({"posture_damping": [0.0, -1.0, 0.0, 0.0]}, "posture_damping[1]: got -1.0"),
    ({"weights": [1, "a", 1, 1, 1, 1]}, "weights: got [1, 'a', 1, 1, 1, 1]; expected real numbers"),
    ({"weights": [1, 1, 1, 1, 1, -1]}, "weights[5]: got -1.0; every weight must be positive"),
    ({"weights": [1, 1, 1]}, "weights: got 3 numbers; expected 6"),
    ({"weights": [[1.0, 0.0], [0.0]]}, "weights: got [[1.0, 0.0], [0.0]]; expected real numbers"),
    ({"speed": [[0.0, "fast"]]}, "speed: got [[0.0, 'fast']]"),
    ({"speed": float("inf")}, "speed: got inf"),
    ({"joint_intervals": [[2.0, 1.0], None, None, None]}, "joint_intervals[0] (waist)"),
    ({"joint_intervals": [["a", 1.0], None, None, None]}, "joint_intervals[0]: got"),
    ({"joint_intervals": [[5.0, 6.0], None, None, None]}, "the preferred angle, is outside"),
    ({"transversal_poles": (-1.0, 2.0)}, "transversal_poles: got"),
    # numbers past any robot's scale, whose squares and products overflowed deep inside
    (
        {"tangential_poles": (-1e300, -2.0)},
        "tangential_poles: got [-1e+300, -2.0]; expected two "
        "negative real poles [1/s] (of magnitude at most 1e+12)",
    ),
    ({"weights": [1e300] * 6}, "weights: got [1e+300, "),
    ({"speed": [[0.0, 0.1], [1e300, 0.2]]}, "every entry must be of magnitude at most 1e+12"),
    ({"damping_threshold": 1e300}, "damping_threshold: got 1e+300; expected a positive ε (of"),
    ({"rho": -1e300}, "rho: got -1e+300; the damping of eq. (8) must be <= 0 (of magnitude"),
]


@pytest.mark.parametrize("overrides,needle", BAD_CONFIGS, ids=[str(c[0]) for c in BAD_CONFIGS])
def test_a_bad_configuration_is_refused_by_name(robot, path, overrides, needle):
    with pytest.raises(PathfollowError) as info:
        _controller(robot, path, **overrides)
    assert needle in str(info.value)
    assert "np.float64" not in str(info.value)


NAN = float("nan")


def test_the_controller_refuses_arguments_of_the_wrong_kind_by_name(robot, path):
    """Each was an AttributeError deep inside (``'NoneType' object has no attribute 'p'``)."""
    config = ControllerConfig(speed=0.1, rho=-10.0, weights=[20.0] * 4 + [0.1, 0.1])
    for args, needle in (((None, path, config), "robot: got None; expected a MobileManipulator"),
                         ((robot, None, config), "path: got None; expected a Path"),
                         ((robot, path, {"speed": 0.1}), "config: got {'speed': 0.1}; expected "
                                                        "a ControllerConfig")):  # fmt: skip
        with pytest.raises(PathfollowError) as info:
            Controller(*args)
        assert needle in str(info.value) and isinstance(info.value, ValueError)


def test_a_path_of_another_dimension_than_the_output_says_what_it_expected(robot):
    config = ControllerConfig(speed=0.1, rho=-10.0, weights=[20.0] * 4 + [0.1, 0.1])
    flat = Path.from_waypoints([[0.0, 0.0], [1.0, 0.5], [2.0, 0.0]])
    with pytest.raises(PathfollowError, match=r"^path: got a path in R\^2; expected a path in "
                       r"R\^3, the robot's output dimension p \(output_dim\)"):  # fmt: skip
        Controller(robot, flat, config)


def test_make_robot_refuses_a_mount_that_is_not_one():
    from pathfollow.robot import make_robot

    with pytest.raises(PathfollowError, match=r"^mount: got \[0.1, 0.0\]; expected a Mount"):
        make_robot(mount=(0.1, 0.0))


@pytest.mark.parametrize(
    "mount,needle",
    [
        ((0.0, 0.0, 1e9, 0.0), r"^mount: got \[0.0, 0.0, 1000000000.0\]; expected the arm's root "
         "within 100 m"),
        ((0.0, -150.0, 0.3, 0.0), r"^mount: got \[0.0, -150.0, 0.3\]; expected the arm's root"),
        ((0.0, 0.0, NAN, 0.0), r"^mount: got \[0.0, 0.0, nan, 0.0\]; expected finite numbers"),
        ((0.0, 0.0, 0.0, np.inf), r"^mount: got \[0.0, 0.0, 0.0, inf\]; expected finite"),
    ],
)  # fmt: skip
def test_make_robot_refuses_a_mount_no_base_carries(mount, needle):
    from pathfollow.robot import Mount, make_robot

    with pytest.raises(PathfollowError, match=needle):
        make_robot(mount=Mount(*mount))


PANDA = {"arm": "panda", "ee_frame": "panda_hand"}


@pytest.mark.parametrize(
    "kwargs,needle",
    [
        ({"output_dim": 2.0}, r"^output_dim: got 2.0; valid values are 2, 3, 4 \(an integer\)"),
        ({"output_dim": "3"}, r"^output_dim: got '3'; valid values"),
        ({"footprint": (-1.0, 0.5)}, r"^footprint: got \[-1.0, 0.5\]; expected \(length, width\)"),
        ({"footprint": (1.0, 0.5, 2.0)}, r"^footprint: got \[1.0, 0.5, 2.0\]; expected"),
        ({"footprint": "big"}, r"^footprint: got 'big'; expected \(length, width\) \[m\]"),
        ({**PANDA, "locked_joints": 7}, r"^locked_joints: got 7; expected a list of joint names"),
        ({**PANDA, "locked_joints": [f"panda_joint{i}" for i in range(1, 8)]},
         r"^locked_joints: got \['panda_joint1', .*; it locks every joint that moves "),
    ],
    ids=["float output_dim", "text output_dim", "negative footprint", "footprint of three",
         "text footprint", "locked_joints a number", "every joint locked"],
)  # fmt: skip
def test_make_robot_refuses_what_it_used_to_take_or_trip_over(kwargs, needle):
    """Before: p = 2.0 went on into the model, footprints of any shape were drawn, a string of
    locked joints was read letter by letter, and locking every joint was numpy's "zero-size
    array to reduction operation maximum"."""
    from pathfollow.robot import make_robot

    with pytest.raises(PathfollowError, match=needle):
        make_robot(**kwargs)


def test_make_robot_takes_one_locked_joint_by_its_name():
    from pathfollow.robot import make_robot

    robot = make_robot(**PANDA, locked_joints="panda_joint7")
    assert robot.n == 6 and "panda_joint7" not in robot.arm.joint_names  # (of 7)


@pytest.mark.parametrize(
    "call,needle",
    [
        (lambda p: p.chart([NAN, 0.0, 0.6], [0.0, 0.0, 0.0]), "y: got [nan"),
        (lambda p: p.chart([1.5, 0.0, 0.6], [0.0, np.inf, 0.0]), "ydot: got [0.0, inf"),
        (lambda p: p.chart([1.5, 0.0, 0.6], [0.0, 0.0, 0.0], guess=NAN), "guess: got nan"),
        (lambda p: p.chart([1.5, 0.0, 0.6], [0.0, 0.0, 0.0], guess="0"), "guess: got '0'"),
        (lambda p: p.project([1.5, 0.0, np.inf]), "y: got [1.5, 0.0, inf]"),
        (lambda p: p.project([1.5, 0.0, 0.6], guess=np.inf), "guess: got inf"),
        (lambda p: p.project([1.5 + 1j, 0.0, 0.6]), "y: cannot be read as real numbers"),
        (lambda p: p.point(NAN), "lam: got [nan]"),
        (lambda p: p.point([0.0, np.inf]), "lam: got [0.0, inf]"),
        (lambda p: p.point(0.5, 2.7), "order: got 2.7; valid orders are 0..5"),
        (lambda p: p.point(0.5, True), "order: got True"),
        (lambda p: p.point(0.5, -1), "order: got -1"),
        (lambda p: p.frame(NAN), "lam: got nan"),
    ],
)
def test_the_path_refuses_non_finite_input_by_name(path, call, needle):
    with pytest.raises(PathfollowError) as info:
        call(path)
    assert needle in str(info.value)


@pytest.mark.parametrize(
    "kwargs,needle",
    [
        ({"points": loop3d() + 1j}, "waypoints: cannot be read as real numbers (complex"),
        ({"points": loop3d(), "closed": "yes"}, "closed: got 'yes'; expected True or False"),
        ({"points": loop3d(), "closed": 1}, "closed: got 1"),
        ({"points": [[0.0, 0.0, "a"], [1.0, 0.0, 0.0]]}, "waypoints: cannot be read"),
        ({"points": [[0.0, 0.0, 0.0], [1.0, 0.0]]}, "waypoints: cannot be read"),
        ({"points": "0 0 0"}, "waypoints: cannot be read as real numbers (a string)"),
        # a loop shrunk to a nanometre (it ran into a non-finite state at 0.87 s on panda-omni)
        (
            {"points": 1e-9 * loop3d(), "closed": True},
            "waypoints[0] and waypoints[1]: 8.69e-10 m apart; expected at least 1e-06 m",
        ),
    ],
)
def test_the_path_refuses_bad_waypoints_by_name(kwargs, needle):
    with pytest.raises(PathfollowError) as info:
        Path.from_waypoints(**kwargs)
    assert needle in str(info.value)


@pytest.mark.parametrize(
    "kwargs,needle",
    [
        ({"duration": 0.0}, "duration: got 0.0"),
        ({"duration": -1.0}, "duration: got -1.0"),
        ({"duration": NAN}, "duration: got nan"),
        ({"duration": 1e-4}, "duration: got 0.0001; expected at least one control period"),
        ({"control_rate": 0.0}, "control_rate: got 0.0"),
        ({"control_rate": np.inf}, "control_rate: got inf"),
        ({"control_rate": 1.0, "log_rate": 1.0}, "control_rate: got 1.0; expected more than 1 Hz"),
        ({"control_rate": 0.5, "log_rate": 0.5}, "control_rate: got 0.5; expected more than 1 Hz"),
        ({"log_rate": NAN}, "log_rate: got nan"),
        ({"log_rate": -5.0}, "log_rate: got -5.0"),
        ({"log_rate": 5000.0}, "log_rate: got 5000.0; expected at most control_rate"),
        ({"duration": "1"}, "duration: got '1'"),
        ({"duration": 1e300}, "duration: got 1e+300; at control_rate = 1000 Hz that is 1e+303"),
        ({"duration": 1e300, "control_rate": 1e300}, "that is inf control steps; expected at"),
        ({"control_rate": 1e12, "log_rate": 1.0}, "duration: got 1; at control_rate = 1e+12 Hz"),
    ],
)
def test_simulate_refuses_bad_times_by_name(robot, path, kwargs, needle):
    controller = _controller(robot, path)
    state = Measurement(GOOD_Q, np.zeros(4), GOOD_BASE)
    args = {"duration": 1.0, "control_rate": 1000.0, "log_rate": 100.0, **kwargs}
    with pytest.raises(PathfollowError) as info:
        simulate(controller, state, **args)
    assert needle in str(info.value)


@pytest.mark.parametrize(
    "kwargs,needle",
    [
        ({"progress": 5}, "progress: got int; expected a function of the share"),
        ({"sensing": "x"}, "sensing: got str; expected SensingConfig(...) or None"),
        ({"estimation": {"joints": "kalman"}}, "estimation: got dict; expected Estimation"),
        ({"disturbance": 3}, "disturbance: got int; expected DisturbanceConfig(...) or None"),
    ],
)
def test_simulate_refuses_arguments_of_the_wrong_kind_before_it_starts(robot, path, kwargs,
                                                                       needle):  # fmt: skip
    """Before: the run started and stopped in its first period with Python's TypeError
    (progress), or simulate raised an AttributeError (sensing, disturbance), or ignored it
    (estimation)."""
    controller = _controller(robot, path)
    state = Measurement(GOOD_Q, np.zeros(4), GOOD_BASE)
    with pytest.raises(PathfollowError) as info:
        simulate(controller, state, 0.1, **kwargs)
    assert needle in str(info.value)


@pytest.mark.parametrize("base", [[2e6, 0.0, 0.0], [0.0, -1e300, 0.0]])
def test_simulate_refuses_a_base_beyond_a_path_s_coordinates(robot, path, base):
    controller = _controller(robot, path)
    state = Measurement(GOOD_Q, np.zeros(4), np.array(base))
    with pytest.raises(PathfollowError, match=r"^initial.base: got .*; expected a position within"):
        simulate(controller, state, 1.0)


@pytest.mark.parametrize("disturbance", [[0.0, 0.0, 0.0, 0.0], np.zeros(3), np.zeros(4, int)])
def test_a_bad_disturbance_is_refused_by_name_and_changes_nothing(robot, path, disturbance):
    controller = _controller(robot, path)
    before = repr(controller.state)
    with pytest.raises(PathfollowError, match=r"^disturbance: got .*; expected 4 joint accel"):
        controller.step(_good(), 1e-3, disturbance)
    assert repr(controller.state) == before


def test_sent_is_what_the_last_step_sends_and_the_command_keeps_its_copy(robot, path):
    controller = _controller(robot, path)
    u_m, gamma_b, gamma_s = controller.sent
    first = controller.step(_good(), 1e-3)
    for live, kept in ((u_m, first.u_m), (gamma_b, first.gamma_b), (gamma_s, first.gamma_s)):
        np.testing.assert_array_equal(live, kept)
    kept = first.gamma_b.copy()
    moving = Measurement(GOOD_Q, np.full(4, 0.3), GOOD_BASE + np.array([0.0, 0.05, 0.0]))
    second = controller.step(moving, 1e-3)
    np.testing.assert_array_equal(u_m, second.u_m)  # overwritten in place by the next step
    np.testing.assert_array_equal(gamma_b, second.gamma_b)
    np.testing.assert_array_equal(first.gamma_b, kept)  # while a Command is a copy
    assert not np.array_equal(first.u_m, second.u_m)


def test_evaluate_is_the_step_s_law_and_leaves_the_state_alone(robot, path):
    controller = _controller(robot, path)
    controller.step(_good(), 1e-3)
    state = controller.state
    before = repr(state)
    seen = controller.evaluate(_good(), state.copy())
    assert repr(controller.state) == before  # evaluate advances nothing
    np.testing.assert_array_equal(seen.gamma_b, state.gamma_b)  # the state's own γ_b
    stepped = controller.step(_good(), 1e-3)
    np.testing.assert_array_equal(seen.u, stepped.u)  # the step's law, exactly
    for name in ("lam", "eta1", "eta2", "xi1", "xi2", "v_eta", "v_xi", "y", "alpha", "mu2"):
        np.testing.assert_array_equal(getattr(seen, name), getattr(stepped, name))
    assert repr(controller.state) != before  # while the step advances the state
    # from no warm start (λ* unknown) the law projects globally and finds the same λ*
    cold = ControllerState(state.gamma_b, state.speed_integral, state.xi_integral, state.t)
    assert controller.evaluate(_good(), cold).lam == pytest.approx(seen.lam, abs=1e-9)
    with pytest.raises(PathfollowError, match=r"state\.q: got shape \(2,\)"):
        controller.evaluate(Measurement(GOOD_Q[:2], np.zeros(4), GOOD_BASE), state)
    with pytest.raises(PathfollowError, match=r"gamma_b: got"):
        controller.evaluate(_good(), ControllerState([0.0]))


def test_a_frame_name_shared_by_a_body_and_its_joint_resolves_to_the_body():
    """Unitree Z1: 'gripperStator' names a link and the joint that carries it (before: a
    pinocchio "Several frames match" traceback)."""
    import pinocchio as pin

    from pathfollow.robot import make_robot

    robot = make_robot(arm="z1", ee_frame="gripperStator", base="fixed")
    frame = robot.arm.model.frames[robot.arm.frame_id]
    assert frame.name == "gripperStator" and frame.type == pin.FrameType.BODY
    assert robot.n == 6


def test_extends_is_relative_to_the_file_that_names_it(tmp_path):
    from pathfollow.scenarios import load_scenario

    (tmp_path / "shared").mkdir()
    (tmp_path / "shared" / "base.toml").write_text('extends = "example1"\nduration = 7.0\n')
    (tmp_path / "shared" / "mine.toml").write_text('extends = "base.toml"\nname = "mine"\n')
    scenario = load_scenario(str(tmp_path / "shared" / "mine.toml"))  # from another cwd
    assert scenario.name == "mine" and scenario.top("duration") == 7.0
    with pytest.raises(
        PathfollowError, match=r"^extends: '.*nope\.toml' \(named by .*mine2\.toml\)"
    ):
        (tmp_path / "mine2.toml").write_text('extends = "nope.toml"\n')
        load_scenario(str(tmp_path / "mine2.toml"))


@pytest.mark.parametrize(
    "kwargs,needle",
    [
        (
            {"base": "car-like", "wheelbase": 1e-12},
            "wheelbase: got 1e-12; a car-like base needs at least 0.01 m",
        ),
        (
            {"base": "car-like", "steering_limit": 1e-300},
            "steering_limit: got 5.73e-299°; expected at least 1°",
        ),
        ({"armature": 0.01}, "armature: got 0.01; the paper's arm is driven by DC motors"),
        ({"locked_joints": ["waist"]}, "locked_joints: got ['waist']; the paper's arm has no"),
    ],
    ids=["wheelbase-nearly-zero", "steering-nearly-locked", "paper-armature", "paper-locked"],
)
def test_make_robot_refuses_what_its_robot_cannot_take(kwargs, needle):
    """A car that cannot turn or whose yaw rate v tan ψ / L is near infinite (these ran into a
    non-finite state in the first periods), and settings the paper's voltage-driven arm has
    no use for (they used to be ignored without a word)."""
    from pathfollow.robot import make_robot

    with pytest.raises(PathfollowError) as info:
        make_robot(**kwargs)
    assert str(info.value).startswith(needle)


@pytest.mark.parametrize("scale", [0.0, 1e-300, 1e4, float("nan"), "1"])
def test_the_nominal_plant_refuses_a_model_error_past_any_robot(robot, scale):
    from pathfollow.sim import NominalPlant

    with pytest.raises(PathfollowError, match=r"^mass_scale: got .*; expected a factor from"):
        NominalPlant(robot, mass_scale=scale)


SCENARIO_REFUSALS = [
    (
        "panda-omni",
        ["initial.q_deg=[0, 0, 0, -90, 0, 0, 1e9]"],
        "initial.q_deg: got [0.0, 0.0, 0.0, -90.0, 0.0, 0.0, 1000000000.0]; joint 'panda_joint7' "
        "starts at 1e+09°, more than 360° outside its range [-166.003, 166.003]°",
    ),
    (
        "panda-omni",
        ["plant.engine='mujoco'", "initial.q_deg=[0, 0, 0, -90, 0, 0, 180]"],
        "initial.q_deg: got [0.0, 0.0, 0.0, -90.0, 0.0, 0.0, 180.0]; joint 'panda_joint7' starts "
        "at 180°, outside its range [-166.003, 166.003]°, which the MuJoCo plant's joint stops",
    ),
    (
        "panda-omni",
        ["controller.input_limits=[0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]"],
        "controller.input_limits: got [0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]; at its start the arm "
        "needs 59.5 times these bounds to hold itself against gravity",
    ),
    (
        "tiago",
        ["limits.joint_velocity.arm_1_joint=1e-4"],
        "limits.joint_velocity.arm_1_joint: got 0.0001; expected at least 0.001 [rad/s or m/s]",
    ),
    (
        "panda-omni",
        ["controller.joint_intervals_deg.panda_joint1=[-1e-300, 1e-300]"],
        "controller.joint_intervals_deg.panda_joint1: got [-1e-300, 1e-300]; expected "
        "[lower, upper] at least 0.001° apart",
    ),
    ("ur5-car", ["robot.wheelbase=1e-12"], "robot.wheelbase: got 1e-12; a car-like base needs"),
    ("panda-omni", ["plant.mass_scale=1e-300"], "plant.mass_scale: got 1e-300; expected a factor"),
    (
        "example1",
        ["sensing.odometry_noise=1e300"],
        "sensing.odometry_noise: got 1e+300; expected a number >= 0 (of magnitude at most 1e+12)",
    ),
]


_REFUSAL_IDS = [f"{c[0]}-{c[1][-1].split('=')[0]}" for c in SCENARIO_REFUSALS]


@pytest.mark.parametrize("scenario,sets,needle", SCENARIO_REFUSALS, ids=_REFUSAL_IDS)
def test_a_scenario_past_what_its_robot_or_plant_can_take_is_refused_by_key(scenario, sets,
                                                                           needle):  # fmt: skip
    """Each of these used to run into a non-finite state, an overflow, or a limit passed
    (a MuJoCo start outside two joints' stops, by 4° and 14°: 1.9 rad/s past a velocity limit;
    0.5 N·m for a Panda that needs 30 to hold itself: it fell past its velocity limits)."""
    from pathfollow.errors import ScenarioError
    from pathfollow.run import run_scenario
    from pathfollow.scenarios import load_scenario

    with pytest.raises(ScenarioError) as info:
        run_scenario(load_scenario(scenario, ["duration=0.1", *sets]))
    message = str(info.value)
    assert message.startswith(needle.split("; ")[0]) and needle in message
    assert "\n" not in message
