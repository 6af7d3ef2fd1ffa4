"""The contact schedule of a walk: per foot, phases in time (docs/walking.md, "Schedule").

A foot stands (``stance``), hands its load over during the double support before lift-off
(``unload``: its normal-force bound ramps 1 → 0), swings, and takes the load back during the double
support after touch-down (``load``: 0 → 1). The phases of a foot tile [0, ∞).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wbc.gait.footsteps import Pose2
from wbc.gait.swing import SwingTrajectory, yaw_matrix

PHASES = ("stance", "unload", "swing", "load")


@dataclass(frozen=True)
class Phase:
    kind: str                         # one of PHASES
    start: float                      # [s]
    end: float                        # [s]; math.inf for the last phase
    swing: SwingTrajectory | None = None   # the sole's trajectory of a swing phase


@dataclass(frozen=True)
class FootSchedule:
    foot: str
    initial: Pose2                    # where the foot stands at t = 0
    phases: tuple[Phase, ...]

    def sole(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The planned sole at ``t`` (position, rotation, velocity, acceleration; see
        :meth:`SwingTrajectory.sample`): on its swing trajectory, else where it last landed."""
        where = self.initial
        for ph in self.phases:
            if ph.swing is None:
                continue
            if t < ph.swing.t0:
                break
            if t < ph.swing.t1:
                return ph.swing.sample(t)
            where = ph.swing.target
        return (np.array([where.x, where.y, where.z]), yaw_matrix(where.yaw), np.zeros(6), np.zeros(6))

    def phase_at(self, t: float) -> Phase:
        """The phase holding ``t`` (phases are half-open [start, end))."""
        for ph in self.phases:
            if t < ph.end:
                return ph
        return self.phases[-1]

    def load_at(self, t: float) -> float:
        """The normal-force bound's fraction at ``t``: 1 stance, 0 swing, linear ramps between."""
        ph = self.phase_at(t)
        if ph.kind == "stance":
            return 1.0
        if ph.kind == "swing":
            return 0.0
        r = min(max((t - ph.start) / (ph.end - ph.start), 0.0), 1.0)
        return 1.0 - r if ph.kind == "unload" else r


def foot_schedule(foot: str, initial: Pose2, swings: list[tuple[float, SwingTrajectory, float]]) -> FootSchedule:
    """The phases of ``foot`` from its swings in time order, each ``(unload start, swing, load
    end)``: unload from the first time to the swing's lift-off, the swing, load from its
    touch-down to the last time; stance in between and around."""
    phases: list[Phase] = []
    t = 0.0
    for unload, sw, load_end in swings:
        if unload > t:
            phases.append(Phase("stance", t, unload))
        phases.append(Phase("unload", unload, sw.t0))
        phases.append(Phase("swing", sw.t0, sw.t1, sw))
        phases.append(Phase("load", sw.t1, load_end))
        t = load_end
    phases.append(Phase("stance", t, math.inf))
    return FootSchedule(foot, initial, tuple(phases))
