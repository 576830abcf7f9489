"""Disturbances the plant suffers and the controller is not told of (scenario table
``[disturbance]``): the wheels held for a while, a push on the end-effector.

* ``hold_base = [t0, t1]`` [s]: the base cannot move: the nominal plant's base rates are zero
  whatever γ_b and γ_s say; on MuJoCo the wheel (or base) servos hold zero speed and the
  steering holds its angle. By default the base reports it (``hold_reported``), as a brake or
  an emergency stop does, and the controller drives the arm alone while it lasts
  (:attr:`~pathfollow.control.Controller.base_held`); with ``hold_reported = false`` it is
  not told and keeps commanding the base.
* ``push = [fx, fy, fz]`` [N] over ``push_interval = [t0, t1]`` [s]: a force on the
  end-effector, in the world frame: the joint torques Jᵀ f on the nominal plant (J the tool's
  position Jacobian at the start of each control period), MuJoCo's ``mj_applyFT`` at the tool
  site.

A plant supports them by two methods, ``brake(held: bool)`` and ``push(force | None)``; both of
this package's plants have them. summary.json's ``path_deviation_max`` is the largest distance
of the end-effector from the path from the first disturbance's start to the end of the run (the
disturbance and the recovery after it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, shown
from ..settings import finite_vector, setting


@dataclass(frozen=True)
class DisturbanceConfig:
    """What disturbs the plant, and when (times [s] from the run's start).

    Attributes:
        hold_base: [t0, t1]: the wheels are held, the base cannot move.
        hold_reported: the base reports it (:attr:`Controller.base_held`), as a base's brake
            or emergency-stop state does; False: the controller is not told, and commands
            the base as if it moved.
        push: [fx, fy, fz] [N], a force on the end-effector in the world frame ...
        push_interval: ... applied over [t0, t1].
    """

    hold_base: tuple[float, float] | None = setting(
        None, "numbers", "[t0, t1]: the wheels are held, the base cannot move [s]"
    )
    push: tuple[float, float, float] | None = setting(
        None, "numbers", "a force on the end-effector, world frame [fx, fy, fz] [N]"
    )
    push_interval: tuple[float, float] | None = setting(None, "numbers", "[t0, t1] of the push [s]")
    hold_reported: bool = setting(
        True, "bool", "the base reports the hold (a brake or stop state the controller reads: "
        "it drives the arm alone); false: the controller is not told",
    )  # fmt: skip

    def __post_init__(self) -> None:
        for name in ("hold_base", "push_interval"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _interval(value, name))
        if self.push is not None:
            force = finite_vector(self.push, "push", 3, "a force [fx, fy, fz] [N]")
            object.__setattr__(self, "push", force)
        if (self.push is None) != (self.push_interval is None):
            given, missing = ("push", "push_interval") if self.push else ("push_interval", "push")
            raise ConfigError(given, getattr(self, given),
                              f"a push needs both push [N] and push_interval [s]; {missing} is "
                              "missing")  # fmt: skip

    @property
    def active(self) -> bool:
        return self.hold_base is not None or self.push is not None

    @property
    def start(self) -> float | None:
        """When the first disturbance begins [s] (None without one)."""
        starts = [w[0] for w in (self.hold_base, self.push_interval) if w is not None]
        return min(starts) if starts else None


def _interval(value, name: str) -> tuple[float, float]:
    t0, t1 = finite_vector(value, name, 2, "an interval [t0, t1] [s] with 0 <= t0 < t1")
    if not 0.0 <= t0 < t1:
        raise ConfigError(name, value, "expected an interval [t0, t1] [s] with 0 <= t0 < t1",
                          shown(value))  # fmt: skip
    return t0, t1


class Disturbances:
    """The disturbances of one run, applied to ``plant`` before each control period."""

    def __init__(self, config: DisturbanceConfig, plant, controller):
        fixed_base = controller.robot.base.kind == "fixed"
        if config.hold_base is not None and fixed_base:
            raise ConfigError("hold_base", config.hold_base,
                              "a fixed base cannot move anyway: remove the key, or give the "
                              "robot a wheeled base")  # fmt: skip
        for name, method in (("hold_base", "brake"), ("push", "push")):
            if getattr(config, name) is not None and not callable(getattr(plant, method, None)):
                raise ConfigError(name, getattr(config, name),
                                  f"this plant ({type(plant).__name__}) has no {method}() method "
                                  "to apply it")  # fmt: skip
        self.config, self.plant, self.controller = config, plant, controller
        self._held = False
        self._pushing = False
        self._force = None if config.push is None else np.array(config.push)

    def apply(self, t: float) -> None:
        """Set the plant's brake and push for the period that starts at ``t`` [s]."""
        c = self.config
        if c.hold_base is not None:
            held = c.hold_base[0] <= t < c.hold_base[1]
            if held != self._held:
                self.plant.brake(held)
                if c.hold_reported:
                    self.controller.base_held = held
                self._held = held
        if c.push_interval is not None:
            pushing = c.push_interval[0] <= t < c.push_interval[1]
            if pushing or self._pushing:
                self.plant.push(self._force if pushing else None)
            self._pushing = pushing


def within(t: np.ndarray, config: DisturbanceConfig | None) -> np.ndarray:
    """The instants from the first disturbance's start on (the disturbance and the recovery
    after it); none without a disturbance."""
    if config is None or config.start is None:
        return np.zeros(len(t), dtype=bool)
    return t >= config.start - 1e-12 * max(1.0, math.fabs(config.start))
