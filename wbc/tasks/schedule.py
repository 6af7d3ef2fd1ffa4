"""The contact schedule: per foot, phases in time (stance, unload, swing, load).

A foot's schedule (:class:`FootPhases`) lists its non-stance phases in time order; every time
outside them is stance. A change of support is always the cycle ``unload → swing → load``, each
phase starting where the previous one ends: the sole's normal force is bounded by
``load · contact_force_max`` with ``load`` 1 in stance, ramping linearly 1 → 0 over ``unload``,
0 in ``swing``, 0 → 1 over ``load``. A contact is *active* (its wrench may be non-zero) in
stance, unload and load. Phases are half-open, ``[start, end)``.

Touch-down is by plan: the ``load`` phase begins at its planned time whether or not the sole
has met the floor (no measured contact event is used).

Swing poses: a swing goes from the foot's *planned lift-off pose* — its initial sole pose, or the
touch-down pose of its previous swing — to its target (:class:`SwingTarget`: relative to the
lift-off pose or absolute, world axes), along a :class:`~wbc.tasks.sole_trajectory.SwingTrajectory`
(or any :class:`~wbc.tasks.sole_trajectory.SoleTrajectory` given ready-made, e.g. by a walking
generator). After a touch-down the planned pose of the foot is the swing's end pose.
:class:`ContactSchedule` resolves the phases against the initial sole poses once; everything
it gives is a function of the scenario and the initial state only.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from wbc.tasks.base import constant
from wbc.tasks.sole_trajectory import SwingTrajectory

PHASES = ("stance", "unload", "swing", "load")
ACTIVE = frozenset({"stance", "unload", "load"})
NEXT = {"unload": "swing", "swing": "load"}       # a cycle: unload → swing → load


@dataclass(frozen=True)
class SwingTarget:
    """Where a swing ends: ``position`` [m] and ``rotation`` (rotation vector [rad], world axes)
    relative to the lift-off pose (``frame = "relative"``: ``p1 = p0 + position``,
    ``R1 = exp3(rotation) R0``) or absolute (``"absolute"``: ``p1 = position``,
    ``R1 = exp3(rotation)``); ``apex`` [m] above the higher end, ``hold`` [s] at the apex."""

    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frame: str = "relative"
    apex: float = 0.0
    hold: float = 0.0

    def end_pose(self, p0: np.ndarray, R0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Rt = pin.exp3(np.asarray(self.rotation, dtype=float))
        if self.frame == "absolute":
            return np.asarray(self.position, dtype=float), Rt
        return np.asarray(p0, dtype=float) + np.asarray(self.position, dtype=float), Rt @ np.asarray(R0)


@dataclass(frozen=True)
class PhaseSpec:
    """One non-stance phase of a foot: ``kind`` (``unload``, ``swing``, ``load``) over
    [``start``, ``end``) [s]; a swing has a ``target`` or a ready ``trajectory``."""

    kind: str
    start: float
    end: float
    target: SwingTarget | None = None
    trajectory: Any = None               # a SoleTrajectory (its start/end equal the phase's)


@dataclass(frozen=True)
class FootPhases:
    """The schedule of one foot (by its robot-description name): phases in time order."""

    foot: str
    phases: tuple[PhaseSpec, ...]


@dataclass(frozen=True)
class Interval:
    """A resolved phase: ``kind`` over [start, end) (end = inf for the last stance), the planned
    sole pose ``(pos, rot)`` (stance, unload, load: where the sole is; swing: the lift-off pose),
    and the swing's ``trajectory``."""

    kind: str
    start: float
    end: float
    pos: np.ndarray
    rot: np.ndarray
    trajectory: Any = None

    @property
    def active(self) -> bool:
        return self.kind in ACTIVE

    def load(self, t: float) -> float:
        """The normal-force fraction at ``t``: 1 stance, 1 → 0 unload, 0 swing, 0 → 1 load."""
        if self.kind == "stance":
            return 1.0
        if self.kind == "swing":
            return 0.0
        s = min(max((t - self.start) / (self.end - self.start), 0.0), 1.0)
        return 1.0 - s if self.kind == "unload" else s


class ContactSchedule:
    """The resolved schedule of every foot of a robot (feet in robot-description order):
    ``at(i, t)`` the :class:`Interval` of foot ``i`` at time ``t``. Feet not in ``feet`` are in
    stance for the whole run; so is every foot of ``ContactSchedule.always_stance``."""

    def __init__(self, foot_names, feet: tuple[FootPhases, ...], pos0: np.ndarray, rot0: np.ndarray):
        self.foot_names = tuple(foot_names)
        by_foot = {f.foot: f.phases for f in feet}
        unknown = set(by_foot) - set(self.foot_names)
        if unknown:
            raise ValueError(f"no foot named {sorted(unknown)[0]!r}")
        self.intervals: tuple[tuple[Interval, ...], ...] = tuple(
            self._resolve(by_foot.get(name, ()), pos0[i], rot0[i]) for i, name in enumerate(self.foot_names))
        self._starts = [[iv.start for iv in ivs] for ivs in self.intervals]
        self.swinging = tuple(i for i, ivs in enumerate(self.intervals) if any(iv.kind == "swing" for iv in ivs))

    @staticmethod
    def _resolve(phases, p0, R0) -> tuple[Interval, ...]:
        out, t, pos, rot = [], 0.0, constant(p0), constant(R0)
        for ph in phases:
            if ph.start > t:
                out.append(Interval("stance", t, ph.start, pos, rot))
            traj = None
            if ph.kind == "swing":
                traj = ph.trajectory
                if traj is None:
                    tg = ph.target or SwingTarget()
                    p1, R1 = tg.end_pose(pos, rot)
                    traj = SwingTrajectory(ph.start, ph.end, pos, rot, p1, R1, tg.apex, tg.hold)
                    out.append(Interval("swing", ph.start, ph.end, pos, rot, traj))
                else:
                    out.append(Interval("swing", ph.start, ph.end, pos, rot, traj))
                p_end, R_end = traj.pose(traj.end)
                pos, rot = constant(p_end), constant(R_end)
            else:
                out.append(Interval(ph.kind, ph.start, ph.end, pos, rot))
            t = ph.end
        out.append(Interval("stance", t, np.inf, pos, rot))
        return tuple(out)

    @classmethod
    def always_stance(cls, foot_names, pos0, rot0) -> ContactSchedule:
        return cls(foot_names, (), pos0, rot0)

    @property
    def changes(self) -> bool:
        """True if some foot leaves stance during the run."""
        return any(len(ivs) > 1 for ivs in self.intervals)

    def at(self, i: int, t: float) -> Interval:
        """The interval of foot ``i`` containing ``t`` ([start, end))."""
        k = bisect.bisect_right(self._starts[i], t) - 1
        return self.intervals[i][max(k, 0)]

    def boundaries(self) -> tuple[float, ...]:
        """Every phase boundary time of every foot, sorted."""
        return tuple(sorted({iv.start for ivs in self.intervals for iv in ivs[1:]}))
