"""The controller: linearization (eqs. 23-24), outer loops (PF1, PF2), redundancy (eq. 33)."""

from .controller import Command, Controller, ControllerConfig, ControllerState, Measurement
from .step import DIAGNOSTICS

__all__ = ["DIAGNOSTICS", "Command", "Controller", "ControllerConfig", "ControllerState",
           "Measurement"]  # fmt: skip
