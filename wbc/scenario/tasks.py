"""The ``[tasks.*]`` tables of a scenario: one spec per task, in the task set's order.

Every table takes ``weight`` (a number ≥ 0, or one per task row) and ``priority`` (an integer
≥ 1) besides its gains; contacts (``[tasks.feet]``) are constraints, priority 0, and take
neither. :data:`TASK_CLASSES` maps each spec's ``kind`` to the task class that the
:class:`~wbc.tasks.TaskSet` builds from it (``Task.from_spec``). The format and the defaults are
documented in docs/scenario-format.md and docs/tasks.md; errors are one line naming the file and
the key (:class:`wbc.errors.ScenarioError`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from wbc.scenario.reader import AXES
from wbc.tasks.com import ComTask
from wbc.tasks.foot import FootContactTask
from wbc.tasks.hand import HandTask
from wbc.tasks.momentum import MomentumTask
from wbc.tasks.posture import PostureTask
from wbc.tasks.trajectory import Trajectory
from wbc.tasks.trunk import TrunkTask

if TYPE_CHECKING:
    from wbc.model.description import RobotDescription
    from wbc.scenario.load import Feet

TASK_CLASSES = {"contact": FootContactTask, "hand": HandTask, "com": ComTask, "momentum": MomentumTask,
                "trunk": TrunkTask, "posture": PostureTask}
ORDER = tuple(TASK_CLASSES)   # the task set's order: contacts, hands, CoM, momentum, trunk, posture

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


@dataclass(frozen=True)
class ComSpec:
    kp: float                         # K_pv [1/s²]
    kd: float                         # K_dv [1/s]
    trajectory: tuple[Trajectory, Trajectory, Trajectory]
    weight: Any = 1e4                 # [1/(m/s²)²]
    priority: int = 2
    kind: str = "com"
    name: str = "com"


@dataclass(frozen=True)
class MomentumSpec:
    k_angular: float                  # K_dω [1/s]
    weight: Any = (0.0, 0.0, 0.0, 1e2, 1e2, 1e2)   # [1/N²] linear rows, [1/(N·m)²] angular rows
    priority: int = 2
    kind: str = "momentum"
    name: str = "momentum"


@dataclass(frozen=True)
class HandSpec:
    name: str
    force_axes: tuple[bool, bool, bool]   # True where the axis is force-controlled (S_H = 1)
    kp: float
    kd: float
    kf: float                         # K_Hf, force feedback gain [-]
    force_damping: float              # D on force axes [1/s]; 0 = the paper's literal law
    position: tuple[Trajectory, Trajectory, Trajectory]   # offsets from the initial point [m]
    force: tuple[Trajectory, Trajectory, Trajectory]      # force the hand applies to the world [N]
    weight: Any = 1e4                 # acceleration rows [1/(m/s²)²]
    force_weight: Any = 1e6           # force rows [1/N²]
    priority: int = 1
    kind: str = "hand"


@dataclass(frozen=True)
class FootSpec:
    name: str                         # the foot of the robot description
    kp: float                         # pose correction of the contact acceleration [1/s²]
    kd: float
    feet: Feet                        # friction of the contact
    kind: str = "contact"


@dataclass(frozen=True)
class PostureSpec:
    kp: float
    kd: float
    weight: Any = 1e-2                # [1/(rad/s²)²]
    priority: int = 3
    kind: str = "posture"
    name: str = "posture"


@dataclass(frozen=True)
class TrunkSpec:
    kp: float                         # [1/s²]
    kd: float                         # [1/s]
    offset: tuple[float, float, float]   # rotation vector of R_des R_B(0)ᵀ, world axes [rad]
    weight: Any = 1e2                 # [1/(rad/s²)²]
    priority: int = 2
    kind: str = "trunk"
    name: str = "trunk"


def check_moved(raw: dict, source: str) -> None:
    """A key of :data:`MOVED` is one line naming its new place."""
    from wbc.errors import ScenarioError

    for old, new in MOVED.items():
        t: Any = raw
        for part in old.split("."):
            t = t.get(part) if isinstance(t, dict) else None
        if t is not None:
            raise ScenarioError(source, old, f"no such key: it moved to {new}", t)


def _weight(r, t: dict, key: str, path: str, dim: int, default):
    """A number ≥ 0 (every row) or a list of ``dim`` numbers ≥ 0."""
    if key not in t:
        return default
    v = t[key]
    if isinstance(v, list):
        w = r.vector(t, key, path, dim)
        if min(w) < 0:
            r.fail(f"{path}{key}", f"a number >= 0 or a list of {dim} numbers >= 0", v)
        return w
    return r.number(t, key, path, min=0.0)


def _common(r, t: dict, path: str, dim: int, cls) -> dict:
    """weight and priority of a task table (defaults of the spec class ``cls``)."""
    fields = cls.__dataclass_fields__
    return {"weight": _weight(r, t, "weight", path, dim, fields["weight"].default),
            "priority": r.integer(t, "priority", path, fields["priority"].default, min=1)}


COMMON = ("weight", "priority")


def parse_tasks(r, tasks: dict, robot: RobotDescription, feet: Feet, nj: int, duration: float,
                dt: float) -> tuple:
    """The specs of ``[tasks]`` (``r``: the scenario's reader), in :data:`ORDER`."""
    r.keys(tasks, ("com", "momentum", "hands", "feet", "trunk", "posture"), "tasks.")
    t = r.table(tasks, "com", "tasks.", ("kp", "kd", "trajectory", *COMMON))
    com = ComSpec(kp=r.number(t, "kp", "tasks.com.", default=100.0, min=0.0),
                  kd=r.number(t, "kd", "tasks.com.", default=20.0, min=0.0),
                  trajectory=r.trajectory(r.table(t, "trajectory", "tasks.com.", None), "tasks.com.trajectory.",
                                          duration, dt),
                  **_common(r, t, "tasks.com.", 3, ComSpec))
    t = r.table(tasks, "momentum", "tasks.", ("k_angular", *COMMON))
    momentum = MomentumSpec(k_angular=r.number(t, "k_angular", "tasks.momentum.", default=10.0, min=0.0),
                            **_common(r, t, "tasks.momentum.", 6, MomentumSpec))
    hands = tuple(_hand(r, tasks, h.name, robot, duration, dt) for h in robot.hands)
    t = r.table(tasks, "feet", "tasks.", ("kp", "kd"))
    kp = r.number(t, "kp", "tasks.feet.", default=0.0, min=0.0)
    kd = r.number(t, "kd", "tasks.feet.", default=0.0, min=0.0)
    contacts = tuple(FootSpec(name=f.name, kp=kp, kd=kd, feet=feet) for f in robot.feet)
    trunk: tuple = ()
    if "trunk" in tasks:
        t = r.table(tasks, "trunk", "tasks.", ("kp", "kd", "offset", *COMMON))
        trunk = (TrunkSpec(kp=r.number(t, "kp", "tasks.trunk.", default=100.0, min=0.0),
                           kd=r.number(t, "kd", "tasks.trunk.", default=20.0, min=0.0),
                           offset=r.vector(t, "offset", "tasks.trunk.", 3, default=(0.0, 0.0, 0.0)),
                           **_common(r, t, "tasks.trunk.", 3, TrunkSpec)),)
    t = r.table(tasks, "posture", "tasks.", ("kp", "kd", *COMMON))
    posture = PostureSpec(kp=r.number(t, "kp", "tasks.posture.", default=0.0, min=0.0),
                          kd=r.number(t, "kd", "tasks.posture.", default=0.0, min=0.0),
                          **_common(r, t, "tasks.posture.", nj, PostureSpec))
    return (*contacts, *hands, com, momentum, *trunk, posture)


def _hand(r, tasks: dict, name: str, robot: RobotDescription, duration: float, dt: float) -> HandSpec:
    hands_t = r.table(tasks, "hands", "tasks.", tuple(h.name for h in robot.hands))
    p = f"tasks.hands.{name}."
    ht = r.table(hands_t, name, "tasks.hands.",
                 ("force_axes", "kp", "kd", "kf", "force_damping", "position", "force", "force_weight", *COMMON))
    fa = ht.get("force_axes", [])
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
