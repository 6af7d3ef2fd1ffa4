"""The task contract every controller consumes (docs/tasks.md).

A task is updated once per control step from a :class:`~wbc.model.RobotState` and then exposes,
as plain arrays of its ``dim`` = k rows (Pinocchio coordinates, world axes):

- ``J`` (k × nv, read-only) and ``drift`` (k, J̇ v): the task asks ``J v̇ + drift = acc_ref``;
- ``acc_ref`` (k): the reference task acceleration (PD around the task's trajectory);
- ``error`` (k): desired − actual task position;
- ``force_ref`` (k, the force the task applies **to the environment**) or None, and for tasks
  with force rows ``force_on_robot_ref = −force_ref`` (the ``f`` of eq. (1), on the robot);
- ``S`` (k, 1 on force-controlled rows, else 0), ``S_perp = 1 − S``, ``force_damping`` (k, D
  [1/s] on force rows);
- ``weight`` (k, from the scenario) and ``priority`` (int, from the scenario: 0 = contact
  constraint, 1 = first level, …).

Between two updates with the same RobotState, ``J``, ``drift`` and the arrays listed in
``outputs`` are the same objects (views of the state's buffers, or written in place), so that a
:class:`~wbc.tasks.stack.Stack` made once stays valid. A task knows nothing of controllers.
"""

from __future__ import annotations

import numpy as np

from wbc.tasks.trajectory import Trajectory

AXES = ("x", "y", "z")    # the world axes, as scenario keys and log columns name them


def constant(a) -> np.ndarray:
    """A read-only float copy of ``a``."""
    out = np.array(a, dtype=float)
    out.flags.writeable = False
    return out


class AxisTrajectories:
    """One trajectory per axis, evaluated together; axes without segments stay 0 (and cost
    nothing), and so does everything once every trajectory holds its final value."""

    def __init__(self, trajs: tuple[Trajectory, ...]):
        self.n = len(trajs)
        self.active = tuple((k, tr) for k, tr in enumerate(trajs) if tr.segments)
        self.end = max((tr.end_time for _, tr in self.active), default=0.0)
        self._held: np.ndarray | None = None     # the buffer last filled past the end

    def into(self, t: float, out: np.ndarray) -> np.ndarray:
        """Rows x, ẋ, ẍ at time ``t`` [s] written into ``out`` (3, n) (its inactive columns are
        left as they are: zero); ``out``."""
        if t > self.end:                          # every axis holds its final value, ẋ = ẍ = 0
            if self._held is out:
                return out
            self._held = out
        elif self._held is out:
            self._held = None
        for k, tr in self.active:
            out[0, k], out[1, k], out[2, k] = tr(t)
        return out

    def __call__(self, t: float) -> np.ndarray:
        """(3, n) new array: rows x, ẋ, ẍ at time ``t`` [s]."""
        return self.into(t, np.zeros((3, self.n)))


class Task:
    """Base class of the contract above; subclasses fill the arrays in :meth:`update`.

    ``outputs``: the attributes the task writes **in place** every update (the task set may
    replace them by rows of one stacked buffer before the first update, see
    :class:`wbc.tasks.TaskSet` — the values are copied over).
    """

    kind: str = "task"
    outputs: tuple[str, ...] = ("acc_ref",)
    force_ref: np.ndarray | None = None
    force_on_robot_ref: np.ndarray | None = None
    force_weight: np.ndarray | None = None

    def __init__(self, name: str, dim: int, weight, priority: int):
        self.name, self.dim, self.priority = name, int(dim), int(priority)
        self.weight = constant(np.broadcast_to(np.asarray(weight, dtype=float), (self.dim,)))
        self.S = constant(np.zeros(self.dim))
        self.S_perp = constant(np.ones(self.dim))
        self.force_damping = constant(np.zeros(self.dim))
        self.acc_ref = np.zeros(self.dim)

    def rebind(self, name: str, view: np.ndarray) -> None:
        """Make the output ``name`` the (k) array ``view`` (a row block of a stacked buffer)."""
        np.copyto(view, getattr(self, name))
        setattr(self, name, view)

    def update(self, t: float, state) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} kind={self.kind} dim={self.dim} priority={self.priority}>"
