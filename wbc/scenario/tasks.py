"""The ``[tasks.*]`` tables of a scenario: one spec per task, in the task set's order.

Every table takes ``weight`` (a number ≥ 0, or one per task row) and ``priority`` (an integer
≥ 1) besides its gains; contacts (``[tasks.feet]``) are constraints, priority 0, and take
neither. :data:`wbc.tasks.taskset.TASK_CLASSES` maps each spec's ``kind`` to the task class
that the :class:`~wbc.tasks.TaskSet` builds from it (``Task.from_spec``). The format and the defaults are
documented in docs/scenario-format.md and docs/tasks.md; errors are one line naming the file and
the key (:class:`wbc.errors.ScenarioError`).
"""

from __future__ import annotations

from typing import Any

from wbc.errors import ScenarioError
from wbc.model.description import RobotDescription
from wbc.scenario.spec import Feet
from wbc.tasks.base import AXES
from wbc.tasks.com import ComSpec
from wbc.tasks.foot import FootSpec
from wbc.tasks.hand import HandSpec
from wbc.tasks.momentum import MomentumSpec
from wbc.tasks.posture import PostureSpec
from wbc.tasks.registry import outside_kinds, task_class
from wbc.tasks.swing import SwingSpec
from wbc.tasks.trunk import TrunkSpec

# settings that moved from a controller's table to a task table: old key -> its new place
MOVED = {
    "controllers.qp.w_hand": "tasks.hands.<hand>.weight",
    "controllers.qp.w_force_axis": "tasks.hands.<hand>.weight (per-row list, force-axis rows)",
    "controllers.qp.w_force": "tasks.hands.<hand>.force_weight",
    "controllers.qp.w_com": "tasks.com.weight",
    "controllers.qp.w_angular": "tasks.momentum.weight (rows 4-6)",
    "controllers.qp.w_posture": "tasks.posture.weight",
    "tasks.com.k_angular": "tasks.momentum.k_angular",
}


def check_moved(raw: dict, source: str) -> None:
    """A key of :data:`MOVED` is one line naming its new place."""
    for old, new in MOVED.items():
        table: Any = raw
        for part in old.split("."):
            table = table.get(part) if isinstance(table, dict) else None
        if table is not None:
            raise ScenarioError(source, old, f"no such key: it moved to {new}", table)


def _weight(r, table: dict, key: str, path: str, dim: int, default):
    """A number ≥ 0 (every row) or a list of ``dim`` numbers ≥ 0."""
    if key not in table:
        return r.default(f"{path}{key}", default)
    v = table[key]
    if isinstance(v, list):
        w = r.vector(table, key, path, dim)
        if min(w) < 0:
            r.fail(f"{path}{key}", f"a number >= 0 or a list of {dim} numbers >= 0", v)
        return w
    return r.number(table, key, path, min=0.0)


def _common(r, table: dict, path: str, dim: int, cls) -> dict:
    """weight and priority of a task table (defaults of the spec class ``cls``)."""
    fields = cls.__dataclass_fields__
    return {"weight": _weight(r, table, "weight", path, dim, fields["weight"].default),
            "priority": r.integer(table, "priority", path, fields["priority"].default, min=1)}


COMMON = ("weight", "priority")

# The gains and weights a controller's own ``[controllers.<name>.tasks.<task>]`` table may set
# (every value a number >= 0): never a reference, a force axis, a priority or a contact.
CONTROLLER_TASK_KEYS = {"com": ("kp", "kd", "weight"), "momentum": ("k_angular", "weight"),
                        "hands": ("kp", "kd", "kf", "force_damping", "weight", "force_weight"),
                        "swing": ("kp", "kd", "weight"), "trunk": ("kp", "kd", "weight"),
                        "posture": ("kp", "kd", "weight")}


def controller_task_table(r, table: dict, controller: str, tasks: dict, hands: tuple[str, ...]) -> dict:
    """The scenario's ``[tasks]`` with the gains and weights of ``[controllers.<controller>.tasks]``
    (``table``) put over it: what that controller's task set is built from. Keys outside
    :data:`CONTROLLER_TASK_KEYS` (references, force axes, priorities, contacts) and a task the
    scenario does not have (``trunk``) are one-line errors."""
    import copy

    p = f"controllers.{controller}.tasks."
    r.keys(table, tuple(CONTROLLER_TASK_KEYS), p)
    out = copy.deepcopy(tasks)
    for task, sub in table.items():
        if task == "trunk" and "trunk" not in tasks:
            r.fail(f"{p}trunk", "a task of the scenario (it has no [tasks.trunk])", sub)
        entries = r.table(table, task, p, hands if task == "hands" else CONTROLLER_TASK_KEYS[task])
        for name, values in ((h, r.table(entries, h, f"{p}hands.", CONTROLLER_TASK_KEYS["hands"]))
                             for h in entries) if task == "hands" else ((None, entries),):
            where = f"{p}{task}." + (f"{name}." if name else "")
            for key, v in values.items():
                if isinstance(v, list) or not isinstance(v, (int, float)) or isinstance(v, bool) or v < 0:
                    r.fail(f"{where}{key}", "a number >= 0", v)
                dest = out.setdefault(task, {})
                if name is not None:
                    dest = dest.setdefault(name, {})
                dest[key] = v
    return out


def parse_tasks(r, tasks: dict, robot: RobotDescription, feet: Feet, nj: int, duration: float,
                dt: float, swinging: tuple[str, ...] = ()) -> tuple:
    """The specs of ``[tasks]`` (``r``: the scenario's reader), in the task set's order
    (:func:`wbc.tasks.registry.order`); a swing spec for every foot of ``swinging`` (the feet
    the schedule lifts), from ``[tasks.swing]``; the tables of outside task kinds
    (:mod:`wbc.tasks.registry`) by their class's ``parse``."""
    extra = outside_kinds()
    r.keys(tasks, ("com", "momentum", "hands", "feet", "swing", "trunk", "posture", *extra), "tasks.")
    table = r.table(tasks, "com", "tasks.", ("kp", "kd", "trajectory", *COMMON))
    com = ComSpec(kp=r.number(table, "kp", "tasks.com.", default=100.0, min=0.0),
                  kd=r.number(table, "kd", "tasks.com.", default=20.0, min=0.0),
                  trajectory=r.trajectory(r.table(table, "trajectory", "tasks.com.", None), "tasks.com.trajectory.",
                                          duration, dt),
                  **_common(r, table, "tasks.com.", 3, ComSpec))
    table = r.table(tasks, "momentum", "tasks.", ("k_angular", *COMMON))
    momentum = MomentumSpec(k_angular=r.number(table, "k_angular", "tasks.momentum.", default=10.0, min=0.0),
                            **_common(r, table, "tasks.momentum.", 6, MomentumSpec))
    hands = tuple(_hand(r, tasks, h.name, robot, duration, dt) for h in robot.hands)
    table = r.table(tasks, "feet", "tasks.", ("kp", "kd"))
    kp = r.number(table, "kp", "tasks.feet.", default=0.0, min=0.0)
    kd = r.number(table, "kd", "tasks.feet.", default=0.0, min=0.0)
    contacts = tuple(FootSpec(name=f.name, kp=kp, kd=kd, friction=feet.friction, mode=feet.mode)
                     for f in robot.feet)
    trunk: tuple = ()
    if "trunk" in tasks:
        table = r.table(tasks, "trunk", "tasks.", ("kp", "kd", "offset", *COMMON))
        trunk = (TrunkSpec(kp=r.number(table, "kp", "tasks.trunk.", default=100.0, min=0.0),
                           kd=r.number(table, "kd", "tasks.trunk.", default=20.0, min=0.0),
                           offset=r.vector(table, "offset", "tasks.trunk.", 3, default=(0.0, 0.0, 0.0)),
                           **_common(r, table, "tasks.trunk.", 3, TrunkSpec)),)
    table = r.table(tasks, "swing", "tasks.", ("kp", "kd", *COMMON))
    defaults = SwingSpec.__dataclass_fields__
    swing = tuple(SwingSpec(name=f"{foot}_swing", foot=foot,
                            kp=r.number(table, "kp", "tasks.swing.", default=defaults["kp"].default, min=0.0),
                            kd=r.number(table, "kd", "tasks.swing.", default=defaults["kd"].default, min=0.0),
                            **_common(r, table, "tasks.swing.", 6, SwingSpec)) for foot in swinging)
    outside: list = []
    for kind in extra:
        if kind in tasks:
            parsed = task_class(kind).parse(r, r.table(tasks, kind, "tasks.", None), f"tasks.{kind}.", robot,
                                            duration, dt)
            outside += list(parsed) if isinstance(parsed, tuple) else [parsed]
    table = r.table(tasks, "posture", "tasks.", ("kp", "kd", *COMMON))
    posture = PostureSpec(kp=r.number(table, "kp", "tasks.posture.", default=0.0, min=0.0),
                          kd=r.number(table, "kd", "tasks.posture.", default=0.0, min=0.0),
                          **_common(r, table, "tasks.posture.", nj, PostureSpec))
    return (*contacts, *hands, *swing, com, momentum, *trunk, *outside, posture)


def _hand(r, tasks: dict, name: str, robot: RobotDescription, duration: float, dt: float) -> HandSpec:
    hands_t = r.table(tasks, "hands", "tasks.", tuple(h.name for h in robot.hands))
    p = f"tasks.hands.{name}."
    ht = r.table(hands_t, name, "tasks.hands.",
                 ("force_axes", "kp", "kd", "kf", "force_damping", "position", "force", "force_weight", *COMMON))
    fa = ht["force_axes"] if "force_axes" in ht else r.default(f"{p}force_axes", [])
    if not isinstance(fa, list) or not all(a in AXES for a in fa) or len(set(fa)) != len(fa):
        r.fail(f"{p}force_axes", "a list of distinct axes from x, y, z", fa)
    force = r.trajectory(r.table(ht, "force", p, None), f"{p}force.", duration, dt)
    for i, ax in enumerate(AXES):
        if force[i].segments and ax not in fa:
            r.fail(f"{p}force.{ax}", f"a force axis listed in {p}force_axes", "motion axis")
    position = r.trajectory(r.table(ht, "position", p, None), f"{p}position.", duration, dt)
    for i, ax in enumerate(AXES):
        if position[i].segments and ax in fa:
            r.fail(f"{p}position.{ax}", "a motion axis (not in force_axes)", "force axis")
    return HandSpec(
        name=name, force_axes=tuple(ax in fa for ax in AXES),  # type: ignore[arg-type]
        kp=r.number(ht, "kp", p, default=400.0, min=0.0), kd=r.number(ht, "kd", p, default=40.0, min=0.0),
        kf=r.number(ht, "kf", p, default=1.0, min=0.0),
        force_damping=r.number(ht, "force_damping", p, default=0.0, min=0.0),
        position=position, force=force,
        force_weight=_weight(r, ht, "force_weight", p, 3, HandSpec.__dataclass_fields__["force_weight"].default),
        **_common(r, ht, p, 3, HandSpec),
    )
