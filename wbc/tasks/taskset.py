"""The set of tasks of one scenario, built from its task specs, updated once per step."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from wbc.tasks.base import Task
from wbc.tasks.registry import BUILTIN, task_class
from wbc.tasks.schedule import ContactSchedule
from wbc.tasks.stack import Stack
from wbc.tasks.swing import SwingSpec

# spec kind -> the built-in task class built from it (Task.from_spec); outside kinds: wbc.tasks.registry
TASK_CLASSES = BUILTIN
ORDER = tuple(TASK_CLASSES)   # contacts, hands, swing, CoM, momentum, trunk, (outside kinds), posture


DEFAULT_FORCE_MAX_WEIGHTS = 3.0     # contact_force_max default: this many times the robot's weight


def _order() -> tuple[str, ...]:
    from wbc.tasks.registry import order

    return order()


class TaskSource(Protocol):
    """What a task set is built from (a :class:`wbc.scenario.spec.Scenario` is one)."""

    task_specs: Sequence
    switch_time: float | None
    # optional: ``contacts`` (the schedule's FootPhases per foot) and ``contact_force_max`` [N]


class TaskSet:
    """The scenario's tasks, in a fixed order: contacts (one per foot), hands (one per hand),
    ``com``, ``momentum``, ``trunk`` (if the scenario has one), ``posture``; feet and hands in
    robot-description order (docs/tasks.md).

    ``tasks["right_hand"]`` by name, ``tasks.of_kind("hand")`` (a tuple), iteration in order;
    ``tasks.stacked("hand")`` (or ``tasks.stacked(some_tasks)``) the row-stacked arrays of
    several tasks (:class:`~wbc.tasks.stack.Stack`: ``.J``, ``.drift``, ``.acc_ref``, ``.S``,
    ``.force_on_robot_ref``, …). The outputs of the tasks of one kind are rows of one buffer, so
    their stacks are views. The set is updated at t = 0 with the initial state when it is built.
    ``switch_time`` is the scenario's controller switch time (None = never).

    **Contacts that change** (docs/tasks.md, "Changing contacts"): every foot's contact task is
    always a member; the schedule (:class:`~wbc.tasks.schedule.ContactSchedule`, from the
    scenario's ``contacts`` or given as ``schedule``) sets its ``phase``, ``active`` and ``load``
    at every update; a foot in swing adds its swing task (kind ``"swing"``, ``"<foot>_swing"``).
    ``active_contacts`` are the active contact tasks in foot order; ``structure_version`` changes
    whenever the membership changes (a contact turns active or inactive, a swing task comes or
    goes): a controller rebuilds its layout when it differs from the version it built for.
    ``contact_force_max`` [N] bounds every sole's normal force (times its ``load``).
    """

    def __init__(self, scenario: TaskSource, robot, state0, schedule: ContactSchedule | None = None):
        self.scenario = scenario
        self.switch_time = scenario.switch_time
        self.t = 0.0
        feet = robot.foot_names
        if schedule is None:
            schedule = ContactSchedule(feet, tuple(getattr(scenario, "contacts", ()) or ()),
                                       state0.foot_pos, state0.foot_rot)
        self.schedule = schedule
        weight = robot.mass * float(np.linalg.norm(robot.model.gravity.linear))
        self.contact_force_max = float(getattr(scenario, "contact_force_max", None) or
                                       DEFAULT_FORCE_MAX_WEIGHTS * weight)
        specs = list(scenario.task_specs)
        have = {s.name for s in specs}
        swing_specs = [s for s in specs if s.kind == "swing"]
        template = swing_specs[0] if swing_specs else None
        for i in schedule.swinging:               # a swing task for every foot that swings
            name = f"{feet[i]}_swing"
            if name not in have:
                specs.append(SwingSpec(name=name, foot=feet[i]) if template is None else
                             type(template)(**{**template.__dict__, "name": name, "foot": feet[i]}))
        rank = {k: n for n, k in enumerate(_order())}
        specs.sort(key=lambda s: rank[s.kind])     # stable: feet and hands keep their order
        self._tasks: list[Task] = []
        self._by_name: dict[str, Task] = {}
        for spec in specs:
            task = task_class(spec.kind).from_spec(spec, robot, state0, self)
            if task.name in self._by_name:
                raise ValueError(f"two tasks named {task.name!r}")
            self._tasks.append(task)
            self._by_name[task.name] = task
        self.all_tasks = tuple(self._tasks)        # every task, members or not
        for kind in dict.fromkeys(t.kind for t in self.all_tasks):
            self._share_outputs(tuple(t for t in self.all_tasks if t.kind == kind))
        self._contacts = tuple(t for t in self.all_tasks if t.kind == "contact")
        self._swing = {t.foot: t for t in self.all_tasks if t.kind == "swing"}
        self.structure_version = 0
        self._membership = None
        self._stacks: dict[tuple, Stack] = {}
        self._schedule(0.0)                # the phases at t = 0: the first membership, version 0
        self._stacked_of = None
        self.update(0.0, state0)           # every task's arrays exist from the start (a reset may read them)

    @staticmethod
    def _share_outputs(tasks: tuple) -> None:
        """The in-place outputs of ``tasks`` become consecutive rows of one buffer each."""
        if len(tasks) < 2:
            return
        for name in tasks[0].outputs:
            buf = np.zeros(sum(t.dim for t in tasks))
            k = 0
            for t in tasks:
                t.rebind(name, buf[k:k + t.dim])
                k += t.dim

    # -- the collection ------------------------------------------------------------------------
    def __iter__(self):
        return iter(self.tasks)

    def __len__(self) -> int:
        return len(self.tasks)

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def of_kind(self, kind: str) -> tuple:
        """The member tasks of one kind, in order (``"swing"``: the feet in swing now)."""
        return tuple(t for t in self.tasks if t.kind == kind)

    @property
    def active_contacts(self) -> tuple:
        """The active contact tasks (stance, unload, load), in foot order."""
        return self._active

    def stacked(self, which) -> Stack:
        """The stack of the member tasks of kind ``which`` (a string) or of the tasks ``which``,
        in the given order; made once per membership, refreshed by every :meth:`update`. A stack
        is keyed by its tasks and the structure version: when the membership changes, the stacks
        of tasks that are all still members carry over, the others are retired (reading one
        raises)."""
        tasks = self.of_kind(which) if isinstance(which, str) else tuple(which)
        key = (self.structure_version, tuple(t.name for t in tasks))
        stack = self._stacks.get(key)
        if stack is None:
            stack = self._stacks[key] = Stack(tasks)
        return stack

    # -- the membership ----------------------------------------------------------------------
    def _set_membership(self) -> bool:
        """Members from the contacts' phases; True (and a new ``structure_version``) if changed."""
        swinging = {c.name for c in self._contacts if c.phase == "swing"}
        members = tuple(t for t in self.all_tasks if t.kind != "swing" or t.foot in swinging)
        active = tuple(c for c in self._contacts if c.active)
        key = (tuple(t.name for t in members), tuple(c.name for c in active))
        if key == self._membership:
            return False
        first = self._membership is None
        self._membership = key
        self.tasks, self._active = members, active
        if not first:
            self.structure_version += 1
            names = set(key[0])
            kept = {}
            for (_, k), stack in self._stacks.items():
                if names.issuperset(k):
                    kept[(self.structure_version, k)] = stack
                else:
                    stack.retire()
            self._stacks = kept
        return True

    def _schedule(self, t: float) -> None:
        changed = False
        for i, c in enumerate(self._contacts):
            iv = self.schedule.at(i, t)
            changed |= c._schedule(iv, t)
            swing = self._swing.get(c.name)
            if swing is not None and iv.kind == "swing" and swing.trajectory is not iv.trajectory:
                swing.follow(iv.trajectory)
        if changed or self._membership is None:    # a contact turned (in)active: into or out of swing
            self._set_membership()

    def levels(self) -> dict[int, tuple]:
        """Priority → tasks of that priority (contacts, priority 0, excluded), by priority."""
        out: dict[int, list] = {}
        for t in self.tasks:
            if t.priority > 0:
                out.setdefault(t.priority, []).append(t)
        return {p: tuple(out[p]) for p in sorted(out)}

    # -- per step ------------------------------------------------------------------------------
    def set_measured_forces(self, forces_on_env: np.ndarray) -> None:
        """Measured hand forces on the environment, (nh, 3) [N]."""
        for h, f in zip(self.of_kind("hand"), forces_on_env):
            h.set_measured_force(f)

    def update(self, t: float, state) -> None:
        """The phases at ``t`` (a new membership if they changed it), then every member task."""
        self.t = t
        if self.schedule.changes:
            self._schedule(t)
        for task in self.tasks:
            task.update(t, state)
        changed = state is not self._stacked_of
        self._stacked_of = state
        for stack in self._stacks.values():
            stack.refresh(changed)

    def __getitem__(self, name: str) -> Task:
        """A task by name, member or not (``tasks["right_foot_swing"]`` exists while the foot stands)."""
        return self._by_name[name]

    @property
    def switched(self) -> bool:
        """True once the scenario's switch time has been reached (paper eq. 13)."""
        return self.switch_time is not None and self.t >= self.switch_time
