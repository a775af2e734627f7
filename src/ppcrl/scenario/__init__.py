"""Scenarios: declarative TOML files validated by pydantic, built-ins and overrides."""

from ppcrl.scenario.load import builtin_names, load_scenario, scenario_toml
from ppcrl.scenario.schema import Scenario

__all__ = ["Scenario", "builtin_names", "load_scenario", "scenario_toml"]
