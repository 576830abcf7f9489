"""The paper's robot (Sec. 5): a 4-DOF arm driven by motor voltages on a Husky-sized
differential-drive base. The paper gives no numbers; every value below is an assumption, and
``docs/paper-robot.md`` lists them all in one place.
"""

from __future__ import annotations

from importlib import resources

import numpy as np

from .arm import Actuator, Arm
from .base import Base
from .model import MobileManipulator, Mount

#: DC motor with gearbox on every joint: n, k_t [N·m/A], k_b [V·s/rad], R [Ω], |V| <= 24 V.
GEAR_RATIO = np.array([150.0, 200.0, 150.0, 100.0])
TORQUE_CONSTANT = np.full(4, 0.05)
BACK_EMF_CONSTANT = np.full(4, 0.05)
RESISTANCE = np.full(4, 1.0)
ROTOR_INERTIA = np.full(4, 3e-5)  # [kg·m²], reflected as n² J_m
VOLTAGE_LIMIT = np.full(4, 24.0)

#: Arm root on top of the base, 12 cm behind the base origin (the axle midpoint) [m]: with the
#: waist at 10° the end-effector is then 2.7 cm ahead of the axle, nearly abeam of it, which is
#: what lets the base orbit the end-effector in Example 1 (docs/paper-robot.md).
MOUNT = Mount(x=-0.12, y=0.0, z=0.38, yaw=0.0)

#: Husky A200 footprint (length, width) [m].
FOOTPRINT = (0.99, 0.67)


def urdf_path() -> str:
    return str(resources.files("pathfollow.robot") / "models" / "paper_arm.urdf")


def paper_arm() -> Arm:
    """The experiment's 4-DOF arm with its voltage-driven motors."""
    actuator = Actuator.dc_motor(
        GEAR_RATIO, TORQUE_CONSTANT, BACK_EMF_CONSTANT, RESISTANCE, ROTOR_INERTIA, VOLTAGE_LIMIT
    )
    return Arm.from_urdf(urdf_path(), "tool", actuator)


def paper_robot(output_dim: int = 3, mount: Mount = MOUNT) -> MobileManipulator:
    """The experiment's mobile manipulator: N = 4, δb = 2, δs = 0 (eqs. 34-36)."""
    base = Base("diff-drive", footprint=FOOTPRINT, ideal=True)  # the paper's: unbounded
    return MobileManipulator(paper_arm(), base, mount, output_dim, name="paper")
