"""The walk as task references (docs/walking.md, "Task references"): the offsets of the CoM, of a
hand held in the walking frame and of the trunk's heading from their initial values, each as rows
x, ẋ, ẍ (3, 3) written by ``into(t, out)`` (the interface of a task's per-axis trajectories).
They are pure functions of time and of the walk (no state), so the task a controller reads and
the run's own references evaluate the same values from one object."""

from __future__ import annotations

import math

import numpy as np

_EZ = np.array([0.0, 0.0, 1.0])


def _skew_z(v: np.ndarray) -> np.ndarray:
    """e_z × v."""
    return np.array([-v[1], v[0], 0.0])


class _Reference:
    active = True
    end = math.inf

    def _key(self) -> tuple:
        return (self.walk,)

    def __eq__(self, other) -> bool:
        return type(other) is type(self) and self._key() == other._key()

    __hash__ = None  # type: ignore[assignment]

    def __call__(self, t: float) -> np.ndarray:
        return self.into(t, np.zeros((3, 3)))

    def into(self, t: float, out: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError


class ComOffset(_Reference):
    """``c(t) − c(0)`` of the walk's CoM (W4, W6, W12) and its two derivatives."""

    def __init__(self, walk):
        self.walk = walk
        self._c0 = walk.com(0.0)[0]

    def into(self, t: float, out: np.ndarray) -> np.ndarray:
        c, v, a = self.walk.com(t)
        out[0], out[1], out[2] = c - self._c0, v, a
        return out


class HeadingOffset(_Reference):
    """The trunk's rotation-vector offset about world z: rows (0, 0, ψ(t) − ψ(0)), (0, 0, ψ̇), (0, 0, ψ̈)
    with ψ the walk's heading (W13): a rotation about a fixed axis, so ẋ, ẍ are ω, ω̇."""

    def __init__(self, walk):
        self.walk = walk
        self._psi0 = walk.heading(0.0)[0]

    def into(self, t: float, out: np.ndarray) -> np.ndarray:
        psi, dpsi, ddpsi = self.walk.heading(t)
        out[:] = 0.0
        out[0, 2], out[1, 2], out[2, 2] = psi - self._psi0, dpsi, ddpsi
        return out


class WalkingFrameOffset(_Reference):
    """A point held in the walking frame (origin the CoM reference, turning with the heading):
    ``p(t) = c(t) + R_z(ψ(t) − ψ(0)) r₀`` with ``r₀ = p(0) − c(0)``; the rows are ``p(t) − p(0)`` and

        ṗ = ċ + ψ̇ e_z × r,   p̈ = c̈ + ψ̈ e_z × r + ψ̇² e_z × (e_z × r),   r = R_z(ψ − ψ(0)) r₀.    (W14)
    """

    def __init__(self, walk, point0: np.ndarray):
        self.walk = walk
        self._c0 = walk.com(0.0)[0]
        self._psi0 = walk.heading(0.0)[0]
        self._p0 = np.array(point0, dtype=float)
        self._r0 = self._p0 - self._c0

    def _key(self) -> tuple:
        return (self.walk, tuple(self._p0))

    def into(self, t: float, out: np.ndarray) -> np.ndarray:
        c, v, a = self.walk.com(t)
        psi, dpsi, ddpsi = self.walk.heading(t)
        cs, sn = math.cos(psi - self._psi0), math.sin(psi - self._psi0)
        r0 = self._r0
        r = np.array([cs * r0[0] - sn * r0[1], sn * r0[0] + cs * r0[1], r0[2]])
        er = _skew_z(r)
        out[0] = c + r - self._p0
        out[1] = v + dpsi * er
        out[2] = a + ddpsi * er + dpsi * dpsi * _skew_z(er)
        return out
