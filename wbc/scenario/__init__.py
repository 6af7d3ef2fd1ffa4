"""Scenario files (TOML): read, check and describe an experiment as data (:mod:`wbc.scenario.load`,
:mod:`wbc.scenario.spec`)."""

from wbc.scenario.load import (
    load_scenario,
    parse_scenario,
    read_scenario_raw,
    resolve_scenario_path,
    shipped_scenarios,
)
from wbc.scenario.spec import Disturbances, Feet, Initial, Noise, Push, Scenario, Wall

__all__ = ["Disturbances", "Feet", "Initial", "Noise", "Push", "Scenario", "Wall", "load_scenario",
           "parse_scenario", "read_scenario_raw", "resolve_scenario_path", "shipped_scenarios"]
