"""The task contract every controller consumes.

A task is updated once per control step from a :class:`~wbc.model.RobotState` and then
exposes, as plain arrays: ``error`` (desired − actual), ``jacobian`` (rows × nv, Pinocchio
coordinates), ``drift`` (J̇ v), ``acc_ref`` (reference task acceleration: PD around the
trajectory) and, for force-controlled tasks, ``force_ref``. It knows nothing of controllers.
"""

from __future__ import annotations

import numpy as np

from wbc.tasks.trajectory import Trajectory


class AxisTrajectories:
    """One trajectory per axis, evaluated together; axes without segments stay 0 (and cost
    nothing)."""

    def __init__(self, trajs: tuple[Trajectory, ...]):
        self.n = len(trajs)
        self.active = tuple((k, tr) for k, tr in enumerate(trajs) if tr.segments)

    def __call__(self, t: float) -> np.ndarray:
        """(3, n) array: rows x, ẋ, ẍ at time ``t`` [s]."""
        out = np.zeros((3, self.n))
        for k, tr in self.active:
            out[0, k], out[1, k], out[2, k] = tr(t)
        return out


class Task:
    """Base class: subclasses fill the arrays in :meth:`update`."""

    name: str = "task"
    error: np.ndarray
    jacobian: np.ndarray
    drift: np.ndarray
    acc_ref: np.ndarray

    def update(self, t: float, state) -> None:  # pragma: no cover - interface
        raise NotImplementedError
