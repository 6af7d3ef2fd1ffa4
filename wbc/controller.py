"""The controller API: a protocol, the command it returns, and the registry of controllers.

Controllers are found through the entry-point group ``wbc.controllers`` (``name =
"module:Factory"``), so an outside package adds one without editing wbc; :func:`register`
does the same at run time (tests, notebooks), and reaches the command line from a module named
in ``WBC_PLUGINS`` or ``wbc --plugin`` (:func:`import_plugins`). A factory is called with no arguments and
returns an object following :class:`Controller`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, is_dataclass
from importlib import metadata
from typing import Any, Protocol, runtime_checkable

import numpy as np

from wbc.errors import ConfigError, ControllerNotFoundError, PluginLoadError

ENTRY_POINT_GROUP = "wbc.controllers"


@dataclass
class Command:
    """Joint torques τ (nj, Pinocchio joint order) [N·m] and per-step diagnostics.

    Diagnostics map names to floats or small arrays; the runner logs every numeric entry as
    ``diag.<name>`` (a scalar) or ``diag.<name>_<i>`` (an array) columns of ``log.parquet``.
    """

    tau: np.ndarray                 # (nj) joint torques [N·m], clipped by the plant to its limits
    diagnostics: dict[str, Any] = field(default_factory=dict)   # name → float or small array, logged


@dataclass(frozen=True)
class ControllerContext:
    """What a controller knows of its run besides the tasks, built once by the runner
    (:meth:`of`): no controller reads the scenario or parses the robot's MJCF itself."""

    robot: Any                      # the controller's wbc.model.Robot (inertia_scale applied)
    period: float                   # control period [s]
    torque_limits: np.ndarray       # (nj) |τ| bound per joint as the plant applies it [N·m] (inf: none)
    gravity: np.ndarray             # (3) gravity acceleration, world axes [m/s²]
    q0: np.ndarray                  # initial configuration (nq, Pinocchio coordinates)
    mj_model: Any = None            # the robot's MJCF as compiled by MuJoCo (no scene), e.g. for exports
    source: str = "scenario"        # the scenario file, for error messages

    @classmethod
    def of(cls, scenario, robot, q0) -> ControllerContext:
        """The context of ``scenario`` for ``robot`` starting at ``q0``: period ``dt ·
        control_every``, the plant's limits (:func:`wbc.model.actuators.torque_limits`), the
        robot's compiled MJCF (:attr:`wbc.model.Robot.mj_model`)."""
        from wbc.model.actuators import torque_limits
        from wbc.tasks.base import constant

        return cls(robot=robot, period=scenario.dt * scenario.control_every,
                   torque_limits=constant(torque_limits(robot, scenario.torque_limit)),
                   gravity=constant(robot.gravity), q0=constant(q0),
                   mj_model=robot.mj_model, source=str(scenario.source))


@runtime_checkable
class Controller(Protocol):
    """What the runner needs of a controller."""

    name: str
    version: str

    def reset(self, context: ControllerContext, tasks, config: Mapping[str, Any]) -> None:
        """Prepare for a run: the :class:`ControllerContext` (robot model, control period,
        actuator limits, gravity, initial configuration), the scenario's task set and the
        controller's config table (``[controllers.<name>]`` of the scenario). Reject unknown keys.

        A controller class may declare ``config_class``, a dataclass whose fields are
        :func:`setting` s: the scenario loader then checks the table when the file loads. ``reset``
        may set ``diagnostics_layout`` (name → number of values, 0 = a scalar): the log's
        diagnostics columns are then fixed before the first step (:func:`declared_layout`)."""

    def compute(self, state, t: float) -> Command:
        """Torques for the current :class:`~wbc.model.RobotState` (tasks already updated)."""


# -- settings: typed dataclass fields with a range ------------------------------------------------
SETTING = "wbc"     # key of a field's metadata holding its Rule


@dataclass(frozen=True)
class Rule:
    """What a setting accepts: bounds (inclusive ``min``/``max``, exclusive ``gt``) or ``choices``."""

    min: float | None = None
    max: float | None = None
    gt: float | None = None
    choices: tuple | None = None


def setting(default, *, min=None, max=None, gt=None, choices=None, tune=None, **kwargs):
    """A config dataclass field with its range: ``kp: float = setting(100.0, min=0.0)``.

    The type is the annotation (bool, int, float or str); floats must be finite, integers refuse
    floats, ``choices`` lists the allowed values. ``tune`` is the setting's search space for
    ``wbc tune`` (:func:`log`, :func:`linear`, :func:`integer` or :func:`choice`), checked against
    the range by :func:`setting_spaces` (:func:`check_space`)."""
    rule = Rule(min=min, max=max, gt=gt, choices=tuple(choices) if choices is not None else None)
    meta = {SETTING: rule}
    if tune is not None:
        meta[SPACE] = tune
    return field(default=default, metadata=meta, **kwargs)


# -- search spaces of ``wbc tune`` ----------------------------------------------------------------
SPACE = "wbc.tune"  # key of a field's metadata holding its Space
SPACE_KINDS = ("log", "linear", "integer", "choice")


@dataclass(frozen=True)
class Space:
    """Where ``wbc tune`` searches a value: ``kind`` log (log-uniform on [low, high], low > 0),
    linear (uniform), integer (uniform integers, both ends included) or choice (one of ``choices``)."""

    kind: str
    low: float | None = None
    high: float | None = None
    choices: tuple = ()

    def describe(self) -> str:
        if self.kind == "choice":
            return "choice(" + ", ".join(json.dumps(c) for c in self.choices) + ")"
        return f"{self.kind}({self.low:g}, {self.high:g})"

    def contains(self, value) -> bool:
        if self.kind == "choice":
            return value in self.choices
        return isinstance(value, (int, float)) and not isinstance(value, bool) and self.low <= value <= self.high


def log(low: float, high: float) -> Space:
    """Log-uniform on [low, high] (0 < low < high): gains, weights, regularisations."""
    return Space("log", float(low), float(high))


def linear(low: float, high: float) -> Space:
    """Uniform on [low, high] (low < high)."""
    return Space("linear", float(low), float(high))


def integer(low: int, high: int) -> Space:
    """Uniform on the integers low..high (both included)."""
    return Space("integer", int(low), int(high))


def choice(*values) -> Space:
    """One of ``values`` (a bool, a str or a number each)."""
    return Space("choice", choices=tuple(values))


def space_of(value, source: str, key: str) -> Space:
    """A space written in a file: ``{log = [a, b]}``, ``{linear = [a, b]}``, ``{integer = [a, b]}``
    or ``{choice = [v, ...]}``; anything else is a ConfigError naming ``key``."""
    expected = "a table {log = [a, b]}, {linear = [a, b]}, {integer = [a, b]} or {choice = [v, ...]}"
    if not isinstance(value, Mapping) or len(value) != 1:
        raise ConfigError(source, key, expected, value)
    (kind, args), = value.items()
    if kind == "choice" and isinstance(args, list) and args:
        return choice(*args)
    if (kind in ("log", "linear", "integer") and isinstance(args, list) and len(args) == 2
            and all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in args)
            and (kind != "integer" or all(isinstance(a, int) for a in args))):
        return {"log": log, "linear": linear, "integer": integer}[kind](*args)
    raise ConfigError(source, key, expected, value)


def check_space(space: Space, kind: type, rule: Rule, source: str, key: str) -> Space:
    """``space`` if it lies inside the setting's declared range (``rule``, type ``kind``), else a
    ConfigError naming ``key``, the space and the range: a tuned value is always one the
    scenario loader accepts."""
    expected = _expected(kind, rule)
    ok = isinstance(space, Space) and space.kind in SPACE_KINDS
    if ok and space.kind == "choice":
        for c in space.choices:
            try:
                check_setting(_Probe(kind, rule), c, source, key)
            except ConfigError:
                ok = False
        ok = ok and len(space.choices) >= 1 and len(set(map(json.dumps, space.choices))) == len(space.choices)
    elif ok:
        ok = (kind is float or (kind is int and space.kind == "integer")) and math.isfinite(space.low) \
            and math.isfinite(space.high) and space.low < space.high and (space.kind != "log" or space.low > 0)
        ok = ok and rule.choices is None and (rule.min is None or space.low >= rule.min) \
            and (rule.max is None or space.high <= rule.max) and (rule.gt is None or space.low > rule.gt)
    if not ok:
        what = space.describe() if isinstance(space, Space) else repr(space)
        raise ConfigError(source, key, f"a search space inside the setting's range ({expected}; log needs "
                          "0 < low < high, integer an int setting)", what)
    return space


@dataclass(frozen=True)
class _Probe:
    """A stand-in field for :func:`check_setting` of a kind and rule."""

    kind: type
    rule: Rule

    @property
    def type(self):
        return self.kind.__name__

    @property
    def default(self):
        return self.kind()

    @property
    def metadata(self):
        return {SETTING: self.rule}


def setting_spaces(cls: type) -> dict[str, Space]:
    """name -> Space of every setting of the config dataclass ``cls`` that declares one, each
    checked against its range (:func:`check_space`)."""
    out = {}
    for f in fields(cls):
        space = f.metadata.get(SPACE)
        if space is not None:
            out[f.name] = check_space(space, _kind(f), f.metadata.get(SETTING, Rule()),
                                      f"{cls.__module__}.{cls.__qualname__}", f.name)
    return out


_KINDS = {"bool": bool, "int": int, "float": float, "str": str}


def _kind(f) -> type:
    if isinstance(f.type, str):
        return _KINDS.get(f.type.split("|")[0].strip(), type(f.default))
    return f.type if f.type in _KINDS.values() else type(f.default)


def _expected(kind: type, rule: Rule) -> str:
    if rule.choices is not None:
        return "one of " + ", ".join(json.dumps(c) for c in rule.choices)
    words = {bool: "true or false", int: "an integer", float: "a finite number", str: "a string"}[kind]
    bounds = [f">= {rule.min:g}" if rule.min is not None else "", f"> {rule.gt:g}" if rule.gt is not None else "",
              f"<= {rule.max:g}" if rule.max is not None else ""]
    bounds = [b for b in bounds if b]
    return f"{words} {' and '.join(bounds)}" if bounds else words


def check_setting(f, value, source: str, key: str):
    """``value`` converted to the field's type, or a ConfigError naming ``key`` and the allowed values."""
    kind, rule = _kind(f), f.metadata.get(SETTING, Rule())
    expected = _expected(kind, rule)
    if kind is bool:
        ok = isinstance(value, bool)
    elif kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif kind is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok:
            try:
                value = float(value)
            except OverflowError:
                ok = False
            ok = ok and math.isfinite(value)
    elif kind is str:
        ok = isinstance(value, str)
    else:
        ok = True
    if ok and rule.choices is not None:
        ok = value in rule.choices
    if ok and kind in (int, float):
        ok = ((rule.min is None or value >= rule.min) and (rule.max is None or value <= rule.max)
              and (rule.gt is None or value > rule.gt))
    if not ok:
        raise ConfigError(source, key, expected, value)
    return value


def parse_config(cls: type, config: Mapping[str, Any], prefix: str, source: str = "scenario"):
    """Build the config dataclass ``cls`` from a table; every key is checked against its field
    (:func:`setting`): unknown keys, wrong types, non-finite numbers and out-of-range values raise
    a ConfigError naming ``source`` (the file) and ``<prefix>.<key>``."""
    known = {f.name: f for f in fields(cls)}
    if not isinstance(config, Mapping):
        raise ConfigError(source, prefix, "a table of controller settings", config)
    values = {}
    for key, value in config.items():
        if key not in known:
            raise ConfigError.unknown_key(source, f"{prefix}.{key}", key, known)
        values[key] = check_setting(known[key], value, source, f"{prefix}.{key}")
    return cls(**values)


def start_reset(controller, context: ControllerContext, tasks, config: Mapping[str, Any]):
    """The common start of a controller's ``reset``: its settings parsed from ``config`` against
    ``controller.config_class`` (errors name the scenario file and ``controllers.<name>.<key>``),
    stored as ``controller.config`` with ``controller.robot`` and ``controller.tasks``. Returns
    the settings."""
    controller.config = parse_config(controller.config_class, config, f"controllers.{controller.name}",
                                     context.source)
    controller.robot, controller.tasks = context.robot, tasks
    return controller.config


def config_class(name: str) -> type | None:
    """The settings dataclass of controller ``name`` (its factory's ``config_class``), or None
    when the controller is unknown, fails to load or declares none."""
    try:
        factory = load_factory(name)
    except (ControllerNotFoundError, PluginLoadError):
        return None
    cls = getattr(factory, "config_class", None)
    return cls if cls is not None and is_dataclass(cls) else None


def validate_settings(controllers: Mapping[str, Any], source: str) -> None:
    """Check every ``[controllers.<name>]`` table of a scenario against its controller's
    :func:`config_class` (when the controller is installed), at scenario load."""
    for name, table in controllers.items():
        cls = config_class(name)
        if cls is not None:
            parse_config(cls, table, f"controllers.{name}", source)
        elif table and _loads(name):
            _warn_unvalidated(name, table, source)


def _loads(name: str) -> bool:
    try:
        load_factory(name)
    except (ControllerNotFoundError, PluginLoadError):
        return False
    return True


_WARNED: set[tuple[str, str]] = set()


def _warn_unvalidated(name: str, table, source: str) -> None:
    """One ``wbc: warning:`` line on stderr (once per file and controller): the controller declares
    no ``config_class``, so its settings reach its ``reset`` unchecked."""
    import sys

    from wbc.errors import shown_path

    if (source, name) in _WARNED:
        return
    _WARNED.add((source, name))
    keys = ", ".join(f"controllers.{name}.{k}" for k in table) if isinstance(table, Mapping) else f"controllers.{name}"
    print(f"wbc: warning: {shown_path(source)}: {keys}: not validated ({name!r} declares no config_class; "
          f"its reset receives them as given)", file=sys.stderr)


def declared_layout(controller) -> dict[str, int] | None:
    """The controller's ``diagnostics_layout`` after ``reset`` (key → number of values, 0 = a
    scalar), checked; None if it declares none (its first step then fixes the log's columns).
    A malformed layout is a ValueError (the runner records it as the controller's error)."""
    layout = getattr(controller, "diagnostics_layout", None)
    if layout is None:
        return None
    if not isinstance(layout, Mapping) or not all(
            isinstance(k, str) and isinstance(n, int) and not isinstance(n, bool) and n >= 0
            for k, n in layout.items()):
        raise ValueError("diagnostics_layout must map diagnostic names to sizes (integers >= 0, 0 = a scalar)")
    return dict(layout)


def check_command(cmd: Any, nj: int, layout: Mapping[str, int] | None = None) -> tuple[np.ndarray, Mapping[str, Any]]:
    """(τ as a float array of shape (nj,), the diagnostics, every value numeric) of a
    controller's return value; a ValueError saying what is wrong otherwise (the runner records
    it). τ must hold real numbers (float or int dtype): a bool, complex or string array is
    refused, not converted. With a declared ``layout`` (:func:`declared_layout`) every key must be declared, with its
    size. The diagnostics are checked, not copied: the recorder writes them into its columns."""
    if not isinstance(cmd, Command):
        raise ValueError(f"compute returned {type(cmd).__name__}, expected a wbc.controller.Command")
    try:
        raw = np.asarray(cmd.tau)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"torque is not numeric ({exc})") from None
    if raw.dtype.kind not in "iuf":          # bool, complex, strings, objects: never coerced
        raise ValueError(f"torque of dtype {raw.dtype}, expected real numbers (float or int)")
    tau = raw.astype(float, copy=False)
    if tau.shape != (nj,):
        raise ValueError(f"torque of shape {tau.shape}, expected ({nj},) (one per actuated joint)")
    if not isinstance(cmd.diagnostics, Mapping):
        raise ValueError(f"diagnostics of type {type(cmd.diagnostics).__name__}, expected a dict")
    for key, value in cmd.diagnostics.items():
        if layout is not None and key not in layout:
            raise ValueError(f"diagnostic {key!r} is not in the controller's diagnostics_layout "
                             f"({', '.join(layout) or 'empty'})")
        if type(value) is float:
            if layout is not None and layout[key] != 0:
                raise ValueError(f"diagnostic {key!r} is a scalar, declared with {layout[key]} values")
            continue
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"diagnostic {key!r} is not numeric ({exc})") from None
        if layout is not None and (arr.size if arr.ndim else 0) != layout[key]:
            raise ValueError(f"diagnostic {key!r} has {arr.size if arr.ndim else 'a scalar'} values, "
                             f"declared with {layout[key] or 'a scalar'}")
    return tau, cmd.diagnostics


# -- registry ------------------------------------------------------------------------------------
_runtime: dict[str, Callable[[], Controller]] = {}


def register(name: str, factory: Callable[[], Controller]) -> None:
    """Register a controller factory under ``name`` (overrides an entry point of that name);
    the name becomes a results folder, so it must be a slug (:func:`wbc.results.outputs.check_slug`)."""
    from wbc.results.outputs import check_slug

    _runtime[check_slug(name, "controller", "name")] = factory


def unregister(name: str) -> None:
    _runtime.pop(name, None)


PLUGINS_ENV = "WBC_PLUGINS"      # comma-separated modules imported before the registry is read
_imported: set[str] = set()


def import_plugins() -> None:
    """Import every module named in ``$WBC_PLUGINS`` (comma-separated; ``wbc --plugin MODULE``
    adds to it) once, so that a module calling :func:`register` at import reaches the command
    line and the worker processes of the benchmark, compare and sweeps (they inherit the
    variable). Modules are found on ``sys.path`` and in the working directory. A module that
    fails to import is a PluginLoadError naming it."""
    import importlib
    import os
    import sys

    for module in (m.strip() for m in os.environ.get(PLUGINS_ENV, "").split(",")):
        if not module or module in _imported:
            continue
        _imported.add(module)
        if os.getcwd() not in sys.path:
            sys.path.append(os.getcwd())
        try:
            importlib.import_module(module)
        except Exception as exc:
            _imported.discard(module)
            raise PluginLoadError(f"{PLUGINS_ENV} module {module!r} failed to import: "
                                  f"{type(exc).__name__}: {exc}") from exc


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def available() -> list[str]:
    """Names of every registered controller (entry points and run-time registrations)."""
    import_plugins()
    return sorted(set(_entry_points()) | set(_runtime))


def load_factory(name: str) -> Callable[[], Controller]:
    import_plugins()
    if name in _runtime:
        return _runtime[name]
    eps = _entry_points()
    if name not in eps:
        raise ControllerNotFoundError(f"unknown controller {name!r}; {_listing(name)}")
    try:
        return eps[name].load()
    except BaseException as exc:  # a broken plugin (even one calling sys.exit) must not take the others down
        _reraise_signal(exc)
        raise PluginLoadError(
            f"controller plugin {name!r} ({eps[name].value}) failed to load: {type(exc).__name__}: {exc}"
        ) from exc


def _listing(name: str) -> str:
    """``available: …`` (the controllers that load), the closest as ``did you mean``, and
    ``failed to load: <name> (<reason>)`` apart: a broken plugin is never offered as available."""
    import difflib

    ok, failed = [], []
    for n, ep in sorted(_entry_points().items()):
        if n in _runtime:
            continue
        try:
            ep.load()
            ok.append(n)
        except Exception as exc:  # noqa: BLE001 - reported as the reason, never raised here
            failed.append(f"{n} ({type(exc).__name__}: {exc})")
    ok = sorted(set(ok) | set(_runtime))
    text = f"available: {', '.join(ok) or '(none)'}"
    if failed:
        text += f"; failed to load: {', '.join(failed)}"
    close = difflib.get_close_matches(name, ok, n=1)
    return text + (f"; did you mean {close[0]!r}?" if close else "")


def create(name: str) -> Controller:
    """Instantiate the controller registered under ``name``."""
    factory = load_factory(name)
    try:
        controller = factory()
    except Exception:
        raise
    except BaseException as exc:  # SystemExit, KeyboardInterrupt, … of the plugin: its failure
        _reraise_signal(exc)
        text = str(exc).strip().splitlines()
        what = f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
        raise PluginLoadError(f"controller plugin {name!r} failed to start: {what}") from exc
    if not isinstance(controller, Controller):
        raise PluginLoadError(f"controller plugin {name!r} does not implement reset/compute/name/version")
    return controller


def _reraise_signal(exc: BaseException) -> None:
    """Re-raise ``exc`` when it is not the plugin's own failure: a signal to the command
    (:mod:`wbc.interrupts`) or a run's time limit."""
    from wbc import interrupts
    from wbc.time_limit import RunTimeout

    if interrupts.requested() is not None or isinstance(exc, RunTimeout):
        raise exc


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
