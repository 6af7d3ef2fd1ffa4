"""The task contract every controller consumes (design.md §1, §8).

A task is updated once per control step from a :class:`~wbc.model.RobotState` and then
exposes, as plain arrays: ``error`` (desired − actual), ``jacobian`` (rows × nv, Pinocchio
coordinates), ``drift`` (J̇ v), ``acc_ref`` (reference task acceleration: PD around the
trajectory) and, for force-controlled tasks, ``force_ref``. It knows nothing of controllers.
"""

from __future__ import annotations

import numpy as np

from wbc.tasks.trajectory import Trajectory


def evaluate_axes(trajs: tuple[Trajectory, ...], t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stack per-axis trajectory values: (x, ẋ, ẍ) arrays of length len(trajs)."""
    if not any(tr.segments for tr in trajs):
        z = np.zeros(len(trajs))
        return z, z, z
    vals = np.array([tr(t) for tr in trajs]).T
    return vals[0], vals[1], vals[2]


class Task:
    """Base class: subclasses fill the arrays in :meth:`update`."""

    name: str = "task"
    error: np.ndarray
    jacobian: np.ndarray
    drift: np.ndarray
    acc_ref: np.ndarray

    def update(self, t: float, state) -> None:  # pragma: no cover - interface
        raise NotImplementedError
