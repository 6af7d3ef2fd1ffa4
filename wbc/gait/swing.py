"""Swing-sole trajectories (docs/walking.md, eqs. (W9)–(W10)).

Over the single support [t_0, t_1] (τ = (t − t_0)/(t_1 − t_0)) the sole moves from its lift-off
pose to its foothold along the minimum-jerk blend ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` in x, y and yaw,
and rises by the bump ``b(τ) = 64 τ³ (1 − τ)³`` (b(½) = 1) scaled to reach ``apex`` above the
higher of the two soles at mid-swing:

    p(τ) = p_0 + (p_1 − p_0) s(τ) + e_z (apex + |z_1 − z_0|/2) b(τ),   yaw(τ) = yaw_0 + Δyaw s(τ).

s and b have zero first and second derivatives at τ = 0 and 1: position, velocity and
acceleration are continuous at lift-off and touch-down (zero there), and the sole stays level
(roll = pitch = 0) with its angular velocity about world z only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wbc.gait.footsteps import Pose2


def blend(tau: float) -> tuple[float, float, float]:
    """s, ds/dτ, d²s/dτ² of the minimum-jerk blend on [0, 1] (clamped outside)."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    return (tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau), 30.0 * tau * tau * (1.0 - tau) ** 2,
            60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau))


def bump(tau: float) -> tuple[float, float, float]:
    """b, db/dτ, d²b/dτ² of b(τ) = 64 τ³ (1 − τ)³ on [0, 1] (0 outside)."""
    if tau <= 0.0 or tau >= 1.0:
        return 0.0, 0.0, 0.0
    u = 1.0 - tau
    return (64.0 * tau**3 * u**3, 192.0 * tau * tau * u * u * (u - tau),
            384.0 * tau * u * (u * u - 3.0 * tau * u + tau * tau))


def yaw_matrix(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class SwingTrajectory:
    """The sole of one swing (W9): from ``origin`` at ``t0`` to ``target`` at ``t1``, ``apex`` [m].

    Also a sole trajectory for a swing task: ``start``/``end`` (= t0, t1), ``pose(t)`` → (p, R),
    ``velocity(t)`` and ``acceleration(t)`` → (6,) [linear; angular], world axes at the sole centre."""

    origin: Pose2
    target: Pose2
    t0: float
    t1: float
    apex: float

    @property
    def start(self) -> float:
        return self.t0

    @property
    def end(self) -> float:
        return self.t1

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        p, R, _, _ = self.sample(t)
        return p, R

    def velocity(self, t: float) -> np.ndarray:
        return self.sample(t)[2]

    def acceleration(self, t: float) -> np.ndarray:
        return self.sample(t)[3]

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(position (3,), rotation (3, 3), velocity (6,), acceleration (6,)) at ``t``: velocity and
        acceleration are [linear; angular] in world axes at the sole centre (held before ``t0``
        and after ``t1``)."""
        T = self.t1 - self.t0
        tau = (t - self.t0) / T
        s, ds, dds = blend(tau)
        b, db, ddb = bump(tau)
        p0 = np.array([self.origin.x, self.origin.y, self.origin.z])
        p1 = np.array([self.target.x, self.target.y, self.target.z])
        d = p1 - p0
        h = self.apex + abs(d[2]) / 2.0
        dyaw = math.remainder(self.target.yaw - self.origin.yaw, 2.0 * math.pi)
        ez = np.array([0.0, 0.0, 1.0])
        pos = (1.0 - s) * p0 + s * p1 + ez * h * b          # exactly p0 at lift-off, p1 at touch-down
        vel = np.concatenate((d * ds + ez * h * db, ez * dyaw * ds)) / T
        acc = np.concatenate((d * dds + ez * h * ddb, ez * dyaw * dds)) / (T * T)
        yaw = self.target.yaw if tau >= 1.0 else self.origin.yaw + dyaw * s
        return pos, yaw_matrix(yaw), vel, acc
