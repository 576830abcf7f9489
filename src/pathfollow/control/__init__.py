"""The controller: linearization (eqs. 23-24), outer loops (PF1, PF2), redundancy (eq. 33)."""

from .controller import Command, Controller, ControllerConfig, Measurement

__all__ = ["Command", "Controller", "ControllerConfig", "Measurement"]
