"""Scenario files (TOML): read, check and describe an experiment as data (:mod:`wbc.scenario.load`)."""

from wbc.scenario.load import (
    Disturbances,
    Feet,
    Initial,
    Noise,
    Push,
    Scenario,
    Wall,
    load_scenario,
    parse_scenario,
    read_scenario_raw,
    resolve_scenario_path,
    shipped_scenarios,
)

__all__ = ["Disturbances", "Feet", "Initial", "Noise", "Push", "Scenario", "Wall", "load_scenario",
           "parse_scenario", "read_scenario_raw", "resolve_scenario_path", "shipped_scenarios"]
