"""The controller API: a protocol, the command it returns, and the registry of controllers.

Controllers are found through the entry-point group ``wbc.controllers`` (``name =
"module:Factory"``), so an outside package adds one without editing wbc; :func:`register`
does the same at run time (tests, notebooks). A factory is called with no arguments and
returns an object following :class:`Controller`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from importlib import metadata
from typing import Any, Protocol, runtime_checkable

import numpy as np

from wbc.errors import ConfigError, ControllerNotFoundError, PluginLoadError

ENTRY_POINT_GROUP = "wbc.controllers"


@dataclass
class Command:
    """Joint torques τ (nj, Pinocchio joint order) [N·m] and per-step diagnostics.

    Diagnostics map names to floats or small arrays; the runner logs every numeric entry as
    ``diag/<name>[_<i>]`` columns.
    """

    tau: np.ndarray
    diagnostics: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class Controller(Protocol):
    """What the runner needs of a controller."""

    name: str
    version: str

    def reset(self, robot, tasks, config: Mapping[str, Any]) -> None:
        """Prepare for a run: the robot model, the scenario's task set and the controller's
        config table (``[controllers.<name>]`` of the scenario). Reject unknown keys."""

    def compute(self, state, t: float) -> Command:
        """Torques for the current :class:`~wbc.model.RobotState` (tasks already updated)."""


def parse_config(cls: type, config: Mapping[str, Any], source: str):
    """Build the dataclass ``cls`` from a config table; unknown keys and wrong types are errors."""
    known = {f.name: f for f in fields(cls)}
    values = {}
    for key, value in config.items():
        if key not in known:
            raise ConfigError(source, key, f"a known key ({', '.join(known)})", "unknown key")
        default = getattr(cls, key, None)
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(source, key, "true or false", value)
        elif isinstance(default, (int, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(source, key, "a number", value)
            value = type(default)(value) if isinstance(default, float) else value
        elif isinstance(default, str) and not isinstance(value, str):
            raise ConfigError(source, key, "a string", value)
        values[key] = value
    return cls(**values)


# -- registry ------------------------------------------------------------------------------------
_runtime: dict[str, Callable[[], Controller]] = {}


def register(name: str, factory: Callable[[], Controller]) -> None:
    """Register a controller factory under ``name`` (overrides an entry point of that name)."""
    _runtime[name] = factory


def unregister(name: str) -> None:
    _runtime.pop(name, None)


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def available() -> list[str]:
    """Names of every registered controller (entry points and run-time registrations)."""
    return sorted(set(_entry_points()) | set(_runtime))


def load_factory(name: str) -> Callable[[], Controller]:
    if name in _runtime:
        return _runtime[name]
    eps = _entry_points()
    if name not in eps:
        raise ControllerNotFoundError(
            f"unknown controller {name!r}; available: {', '.join(available()) or '(none)'}")
    try:
        return eps[name].load()
    except Exception as exc:  # a broken plugin must not take the others down
        raise PluginLoadError(
            f"controller plugin {name!r} ({eps[name].value}) failed to load: {type(exc).__name__}: {exc}"
        ) from exc


def create(name: str) -> Controller:
    """Instantiate the controller registered under ``name``."""
    controller = load_factory(name)()
    if not isinstance(controller, Controller):
        raise PluginLoadError(f"controller plugin {name!r} does not implement reset/compute/name/version")
    return controller


def plugin_status() -> dict[str, str]:
    """For ``wbc list``: 'ok' or the load error of every registered controller."""
    status = {}
    for name in available():
        try:
            load_factory(name)
            status[name] = "ok"
        except PluginLoadError as exc:
            status[name] = str(exc)
    return status
