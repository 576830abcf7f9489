"""What :func:`pathfollow.sim.simulate` needs of a plant: the :class:`Plant` protocol.

A plant owns the robot's true state X (:class:`pathfollow.robot.model.StateLayout`: q, q̇,
base pose, ψ). The nominal model (:class:`~pathfollow.sim.plant.NominalPlant`) and MuJoCo
(:class:`~pathfollow.sim.mujoco_plant.MujocoPlant`) implement it; a plant of your own (another
engine, a hardware bridge) needs only these members.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import ConfigError, float_vector, is_duration
from ..robot.model import RobotState, StateLayout
from ..settings import is_number


def check_period(dt: float) -> None:
    """Refuse a hold that is not a positive, finite number of seconds (a ConfigError): a
    plant's ``advance`` checks each new ``dt`` (RK4 with a negative one integrates backwards)."""
    if not is_duration(dt):
        raise ConfigError("dt", dt, "expected the hold's length [s] > 0")


_F64 = np.dtype(np.float64)


class HeldInputs:
    """The shapes of a plant's inputs (u_m (n,), γ_b (δb,), γ_s (δs,)) and their check: what a
    plant's ``advance`` is handed, as float64 vectors of these shapes, or a ConfigError naming
    the argument (a list is converted; a wrong length, text or a complex number refused).
    ``n`` joints, ``db`` base velocity inputs, ``ds`` steering angles."""

    def __init__(self, n: int, db: int, ds: int):
        self.shapes = (n,), (db,), (ds,)
        self._u_m, self._gamma_b, self._gamma_s = self.shapes

    def checked(self, u_m, gamma_b, gamma_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The three inputs as float64 vectors of their shapes (themselves when they are:
        ~0.3 µs)."""
        try:
            if (u_m.dtype == _F64 and gamma_b.dtype == _F64 and gamma_s.dtype == _F64
                    and u_m.shape == self._u_m and gamma_b.shape == self._gamma_b
                    and gamma_s.shape == self._gamma_s):  # fmt: skip
                return u_m, gamma_b, gamma_s
        except AttributeError:  # not arrays: converted below
            pass
        out = []
        meaning = ("arm inputs (volts or torques)", "base velocity inputs γ_b",
                   "steering rates γ_s [rad/s]")  # fmt: skip
        for name, value, shape, what in zip(("u_m", "gamma_b", "gamma_s"), (u_m, gamma_b, gamma_s),
                                            self.shapes, meaning, strict=True):  # fmt: skip
            expected = f"expected {shape[0]} {what}, a vector of numbers"
            try:
                arr = float_vector(value)
            except (TypeError, ValueError):
                raise ConfigError(name, value, expected) from None
            if arr.shape != shape:
                raise ConfigError(name, value, expected)
            out.append(arr)
        return out[0], out[1], out[2]


def checked_state(layout: StateLayout, state: RobotState) -> RobotState:
    """``state`` as float64 vectors of ``layout``'s sizes, all finite, or a
    ConfigError naming the field: what a plant's ``reset`` places the robot at. (The model
    plant packed a q of three for a four-joint arm into a state vector one short; MuJoCo
    reset itself to zeros, silently, from a NaN.)"""
    sizes = {"q": layout.n, "dq": layout.n, "base": 3, "psi": layout.ds}
    meaning = {"q": "joint positions [rad or m]", "dq": "joint rates [rad/s or m/s]",
               "base": "numbers (x [m], y [m], θ [rad])",
               "psi": "steering angles [rad]"}  # fmt: skip
    fields = []
    for name, size in sizes.items():
        value = getattr(state, name, None)
        expected = f"expected {size} finite {meaning[name]}"
        if name == "psi" and size == 0:
            expected = "expected no steering angle (only a car-like base has one)"
        try:
            arr = float_vector(value)
        except (TypeError, ValueError):
            raise ConfigError(f"state.{name}", value, expected) from None
        if arr.shape != (size,) or not np.isfinite(arr).all():
            raise ConfigError(f"state.{name}", value, expected)
        fields.append(arr)
    return RobotState(*fields)


#: the range of a model-error factor (``mass_scale``, ``inertia_scale``, ``friction_scale``):
#: a plant a thousand times lighter or heavier than its model is far past any robustness
#: test, and a mass near zero (1e-300) gave a non-finite state in the first period
SCALE_RANGE = (1e-3, 1e3)


def check_scale(name: str, value: float) -> None:
    """Refuse a model-error factor outside :data:`SCALE_RANGE` (a :class:`ConfigError`)."""
    low, high = SCALE_RANGE
    if not (is_number(value) and low <= value <= high):
        raise ConfigError(name, value, f"expected a factor from {low:g} to {high:g} (the "
                          "plant's against the model's)")  # fmt: skip


@runtime_checkable
class Plant(Protocol):
    """A plant the simulation loop drives with a zero-order hold."""

    layout: StateLayout
    #: Why the plant's state stopped being finite, when the plant knows (None otherwise).
    failure: str | None
    #: What the run's summary should say about the plant itself (its diagnosis), e.g. an arm
    #: heavier than the chassis carrying it.
    notes: list[str]

    def reset(self, state: RobotState) -> np.ndarray:
        """Place the robot at ``state``; returns X."""
        ...

    def advance(
        self, dt: float, u_m: np.ndarray, gamma_b: np.ndarray, gamma_s: np.ndarray
    ) -> np.ndarray:
        """Hold the arm inputs u_m, the base velocity command γ_b and the steering rates γ_s
        for dt [s]; returns X."""
        ...

    def state(self) -> np.ndarray:
        """X now."""
        ...

    def tool_position(self) -> np.ndarray:
        """The end-effector's position in the world [m] (3,), as the plant itself has it (the
        engine's own tool site on MuJoCo)."""
        ...

    def tool_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The end-effector's position [m] (3,) and orientation (a (3, 3) rotation matrix) in
        the world, as the plant itself has it: what the run's "true" figures are made of."""
        ...


@runtime_checkable
class ContinuousPlant(Plant, Protocol):
    """A plant whose dynamics the loop can integrate together with the control law
    (continuous control): it gives Ẋ."""

    def derivative(
        self, X: np.ndarray, u_m: np.ndarray, gamma_b: np.ndarray, gamma_s: np.ndarray
    ) -> np.ndarray:
        """Ẋ at X for the given inputs."""
        ...
