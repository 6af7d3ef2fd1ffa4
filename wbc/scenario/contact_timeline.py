"""A scenario's contact schedule as what figures and videos draw: per foot, its phases as time
intervals over the run (stance filling the gaps), which soles are active at a time, and the
swing soles' reference positions.

Everything here is a function of the scenario (its ``contacts`` schedule, ``duration``) and, for
the swing references, the soles' initial poses of the plant — never of a controller. The phases
follow :mod:`wbc.tasks.schedule`: half-open ``[start, end)``, a contact active in stance, unload
and load, every time outside the listed phases stance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PHASE_ORDER = ("stance", "unload", "swing", "load")


@dataclass(frozen=True)
class PhaseInterval:
    """Foot ``foot`` (index ``index`` in robot-description order) is in phase ``kind`` over
    [``start``, ``end``) [s]."""

    foot: str
    index: int
    kind: str
    start: float
    end: float


def phase_timeline(contacts, foot_names, duration: float) -> tuple[PhaseInterval, ...]:
    """Every foot's phases over [0, ``duration``] in foot order then time: ``contacts`` is the
    scenario's schedule (``FootPhases``: ``.foot``, ``.phases`` of ``.kind``, ``.start``,
    ``.end``); a foot it does not list stands for the whole run."""
    by_foot = {f.foot: tuple(f.phases) for f in contacts or ()}
    out = []
    for i, foot in enumerate(foot_names):
        t = 0.0
        for ph in by_foot.get(foot, ()):
            if ph.start > t:
                out.append(PhaseInterval(foot, i, "stance", t, float(ph.start)))
            out.append(PhaseInterval(foot, i, ph.kind, float(ph.start), float(min(ph.end, duration))))
            t = float(ph.end)
        if t < duration:
            out.append(PhaseInterval(foot, i, "stance", t, float(duration)))
    return tuple(out)


def phase_at(timeline, index: int, t: float) -> str:
    """The phase of foot ``index`` at time ``t`` (the last interval's after the run's end)."""
    last = "stance"
    for iv in timeline:
        if iv.index != index:
            continue
        last = iv.kind
        if iv.start <= t < iv.end:
            return iv.kind
    return last


def active_soles(timeline, n_feet: int, t: float) -> np.ndarray:
    """(n_feet,) bool: the soles whose contact is active at ``t`` (not in swing)."""
    return np.array([phase_at(timeline, i, t) != "swing" for i in range(n_feet)])


def contact_schedule(scenario, foot_names, pos0, rot0):
    """The resolved :class:`wbc.tasks.schedule.ContactSchedule` of ``scenario`` from the soles'
    initial poses ``pos0`` (nf, 3), ``rot0`` (nf, 3, 3) (e.g. the plant's sole sites at t = 0)."""
    from wbc.tasks.schedule import ContactSchedule

    return ContactSchedule(foot_names, tuple(getattr(scenario, "contacts", ()) or ()), pos0, rot0)


def swing_paths(schedule, samples: int = 60) -> dict[int, np.ndarray]:
    """Foot index → (k, 3) reference sole positions [m] of all its swings (each sampled at
    ``samples`` + 1 times from lift-off to touch-down, swings one after the other)."""
    out: dict[int, list] = {}
    for i, ivs in enumerate(schedule.intervals):
        for iv in ivs:
            if iv.kind == "swing" and iv.trajectory is not None:
                ts = np.linspace(iv.start, iv.end, samples + 1)
                out.setdefault(i, []).extend(np.asarray(iv.trajectory.pose(t)[0], dtype=float) for t in ts)
    return {i: np.array(p) for i, p in out.items()}


def swing_references(schedule, t: float) -> dict[int, np.ndarray]:
    """Foot index → reference sole position [m] at ``t`` of every foot in swing at ``t``."""
    out = {}
    for i in range(len(schedule.intervals)):
        iv = schedule.at(i, t)
        if iv.kind == "swing" and iv.trajectory is not None:
            out[i] = np.asarray(iv.trajectory.pose(t)[0], dtype=float)
    return out
