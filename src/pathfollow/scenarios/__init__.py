"""Scenarios: built-in TOML files and the validating loader."""

from .loader import SCHEMA, Scenario, builtin_names, load_scenario, scenario_from_record

__all__ = ["SCHEMA", "Scenario", "builtin_names", "load_scenario", "scenario_from_record"]
