"""The set of tasks of one scenario, built from its task specs, updated once per step."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from wbc.tasks.base import Task
from wbc.tasks.com import ComTask
from wbc.tasks.foot import FootContactTask
from wbc.tasks.hand import HandTask
from wbc.tasks.momentum import MomentumTask
from wbc.tasks.posture import PostureTask
from wbc.tasks.stack import Stack
from wbc.tasks.trunk import TrunkTask

# spec kind -> the task class built from it (Task.from_spec)
TASK_CLASSES = {"contact": FootContactTask, "hand": HandTask, "com": ComTask, "momentum": MomentumTask,
                "trunk": TrunkTask, "posture": PostureTask}
ORDER = tuple(TASK_CLASSES)   # the task set's order: contacts, hands, CoM, momentum, trunk, posture


class TaskSource(Protocol):
    """What a task set is built from (a :class:`wbc.scenario.spec.Scenario` is one)."""

    task_specs: Sequence
    switch_time: float | None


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
    """

    def __init__(self, scenario: TaskSource, robot, state0):
        self.scenario = scenario
        self.switch_time = scenario.switch_time
        self.t = 0.0
        self._tasks: list[Task] = []
        self._by_name: dict[str, Task] = {}
        for spec in scenario.task_specs:
            task = TASK_CLASSES[spec.kind].from_spec(spec, robot, state0, self)
            if task.name in self._by_name:
                raise ValueError(f"two tasks named {task.name!r}")
            self._tasks.append(task)
            self._by_name[task.name] = task
        self.tasks = tuple(self._tasks)
        for kind in dict.fromkeys(t.kind for t in self.tasks):
            self._share_outputs(self.of_kind(kind))
        self._stacks: dict[tuple[str, ...], Stack] = {}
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

    def __getitem__(self, name: str) -> Task:
        return self._by_name[name]

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def of_kind(self, kind: str) -> tuple:
        return tuple(t for t in self.tasks if t.kind == kind)

    def stacked(self, which) -> Stack:
        """The stack of the tasks of kind ``which`` (a string) or of the tasks ``which``, in the
        given order; made once, refreshed by every :meth:`update`."""
        tasks = self.of_kind(which) if isinstance(which, str) else tuple(which)
        key = tuple(t.name for t in tasks)
        stack = self._stacks.get(key)
        if stack is None:
            stack = self._stacks[key] = Stack(tasks)
        return stack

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
        self.t = t
        for task in self.tasks:
            task.update(t, state)
        changed = state is not self._stacked_of
        self._stacked_of = state
        for stack in self._stacks.values():
            stack.refresh(changed)

    @property
    def switched(self) -> bool:
        """True once the scenario's switch time has been reached (paper eq. 13)."""
        return self.switch_time is not None and self.t >= self.switch_time
