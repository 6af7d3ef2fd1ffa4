"""Task kinds: the built-in ones and those of outside packages (entry-point group ``wbc.tasks``).

A task kind is one class (one file): a :class:`~wbc.tasks.base.Task` subclass with ``kind``,
``from_spec(spec, robot, state0, tasks)`` and ``update(t, state)``; an outside kind also has
``parse(r, table, path, robot, duration, dt)`` returning the spec (or a tuple of specs) of its
scenario table ``[tasks.<kind>]`` (``r``: the scenario's :class:`wbc.scenario.reader.Reader`).
Outside kinds are registered by an entry point ``<kind> = module:Class`` in the group
``wbc.tasks`` (or, in a process, by :func:`register`); they come after the built-in kinds but
before the posture in the task set's order.
"""

from __future__ import annotations

from importlib import metadata

from wbc.tasks.com import ComTask
from wbc.tasks.foot import FootContactTask
from wbc.tasks.hand import HandTask
from wbc.tasks.momentum import MomentumTask
from wbc.tasks.posture import PostureTask
from wbc.tasks.swing import SwingTask
from wbc.tasks.trunk import TrunkTask

ENTRY_POINT_GROUP = "wbc.tasks"
# spec kind -> the task class built from it (Task.from_spec), in the task set's order
BUILTIN = {"contact": FootContactTask, "hand": HandTask, "swing": SwingTask, "com": ComTask,
           "momentum": MomentumTask, "trunk": TrunkTask, "posture": PostureTask}
_runtime: dict[str, type] = {}


def register(kind: str, cls: type) -> None:
    """Register an outside task kind for this process."""
    if kind in BUILTIN:
        raise ValueError(f"task kind {kind!r} is built in")
    _runtime[kind] = cls


def unregister(kind: str) -> None:
    _runtime.pop(kind, None)


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.name not in BUILTIN}


def outside_kinds() -> tuple[str, ...]:
    """The registered outside kinds, sorted."""
    return tuple(sorted(set(_entry_points()) | set(_runtime)))


def task_class(kind: str) -> type:
    """The class of a task kind (KeyError if none)."""
    if kind in BUILTIN:
        return BUILTIN[kind]
    if kind in _runtime:
        return _runtime[kind]
    eps = _entry_points()
    if kind not in eps:
        raise KeyError(kind)
    cls = eps[kind].load()
    _runtime[kind] = cls
    return cls


def order() -> tuple[str, ...]:
    """Kinds in the task set's order: built-in ones, outside ones, the posture last."""
    head = tuple(k for k in BUILTIN if k != "posture")
    return (*head, *outside_kinds(), "posture")
