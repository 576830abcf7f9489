"""Simulation: the nominal plant, the loop with zero-order hold or continuous control, results."""

from .plant import NominalPlant
from .result import Result
from .simulate import simulate

__all__ = ["NominalPlant", "Result", "simulate"]
