"""Sole trajectories of a swinging foot: pose, velocity and acceleration at any time.

Anything with ``pose(t) -> (p, R)``, ``velocity(t) -> (6,)`` and ``acceleration(t) -> (6,)``
([linear; angular], world axes at the sole centre, [m, m/s, m/s², rad/s, rad/s²]) and the times
``start``, ``end`` [s] is a sole trajectory (:class:`SoleTrajectory`); a walking generator may
produce its own. :class:`SwingTrajectory` is the scenario's: from the lift-off pose
``(p0, R0)`` at ``start`` to the touch-down pose ``(p1, R1)`` at ``end``, with

* horizontal position ``p_xy = (1 − s) p0 + s p1``, ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` (minimum jerk,
  τ = (t − start)/T);
* height: quintic rise from ``z0`` to the apex ``z_a = max(z0, z1) + apex`` over the first
  ``(T − hold)/2``, ``hold`` [s] at the apex, quintic descent to ``z1`` (zero velocity and
  acceleration at both ends of each piece, so position, velocity and acceleration are
  continuous); without apex and hold the height is the quintic ``z0 → z1`` over T;
* orientation ``R = R0 Exp(s u)``, ``u = log3(R0ᵀ R1)``: the world angular velocity is
  ``ω = ṡ R0 u`` and the acceleration ``ω̇ = s̈ R0 u`` (``Exp(s u) u = u``).

Before ``start`` it holds ``(p0, R0)``, after ``end`` ``(p1, R1)``, at rest.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import pinocchio as pin

from wbc.tasks.base import constant


class SoleTrajectory(Protocol):
    """What a swing task follows (world axes at the sole centre)."""

    start: float
    end: float

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]: ...          # (p (3), R (3×3))

    def velocity(self, t: float) -> np.ndarray: ...                        # (6) [v; ω]

    def acceleration(self, t: float) -> np.ndarray: ...                    # (6) [a; ω̇]


def quintic(t: float, t0: float, t1: float) -> tuple[float, float, float]:
    """``s, ṡ, s̈`` of the minimum-jerk blend 0 → 1 over [t0, t1] (0 before, 1 after)."""
    T = t1 - t0
    if T <= 0.0 or t >= t1:
        return (1.0, 0.0, 0.0) if t >= t1 else (0.0, 0.0, 0.0)
    if t <= t0:
        return 0.0, 0.0, 0.0
    tau = (t - t0) / T
    return (tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2), 30.0 * tau**2 * (1.0 - tau) ** 2 / T,
            60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T**2)


class SwingTrajectory:
    """The sole path of one swing (module docstring): ``p0, R0`` → ``p1, R1`` over
    [``start``, ``end``] with ``apex`` [m] above the higher end and ``hold`` [s] at the apex."""

    def __init__(self, start: float, end: float, p0, R0, p1, R1, apex: float = 0.0, hold: float = 0.0):
        if not end > start:
            raise ValueError("a swing ends after it starts")
        if not 0.0 <= hold < end - start:
            raise ValueError("the hold at the apex is shorter than the swing")
        self.start, self.end, self.apex, self.hold = float(start), float(end), float(apex), float(hold)
        self.p0, self.p1 = constant(p0), constant(p1)
        self.R0, self.R1 = constant(R0), constant(R1)
        self._u_world = constant(self.R0 @ pin.log3(self.R0.T @ self.R1))        # R0 u
        self.z_apex = max(self.p0[2], self.p1[2]) + self.apex
        rise = 0.5 * (self.end - self.start - self.hold)
        self._rise_end, self._fall_start = self.start + rise, self.end - rise
        self._vertical = bool(self.apex or self.hold)

    def _blend(self, t: float):
        return quintic(t, self.start, self.end)

    def _height(self, t: float) -> tuple[float, float, float]:
        z0, z1 = float(self.p0[2]), float(self.p1[2])
        if not self._vertical:
            s, ds, dds = self._blend(t)
            return (1.0 - s) * z0 + s * z1, ds * (z1 - z0), dds * (z1 - z0)
        za = self.z_apex
        if t < self._fall_start:
            s, ds, dds = quintic(t, self.start, self._rise_end)
            return (1.0 - s) * z0 + s * za, ds * (za - z0), dds * (za - z0)
        s, ds, dds = quintic(t, self._fall_start, self.end)
        return (1.0 - s) * za + s * z1, ds * (z1 - za), dds * (z1 - za)

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        s = self._blend(t)[0]
        p = (1.0 - s) * self.p0 + s * self.p1
        p[2] = self._height(t)[0]
        return p, self.R0 @ pin.exp3(s * pin.log3(self.R0.T @ self.R1))

    def velocity(self, t: float) -> np.ndarray:
        ds = self._blend(t)[1]
        out = np.empty(6)
        out[:3] = ds * (self.p1 - self.p0)
        out[2] = self._height(t)[1]
        out[3:] = ds * self._u_world
        return out

    def acceleration(self, t: float) -> np.ndarray:
        dds = self._blend(t)[2]
        out = np.empty(6)
        out[:3] = dds * (self.p1 - self.p0)
        out[2] = self._height(t)[2]
        out[3:] = dds * self._u_world
        return out
