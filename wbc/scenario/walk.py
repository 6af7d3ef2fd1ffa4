"""The ``[walk]`` table of a scenario: a footstep plan and the generator's settings, compiled
into the walk's references (docs/walking.md, docs/scenario-format.md "[walk]").

The plan and its timing are checked against the robot's legs in the initial posture
(:func:`wbc.model.legs.leg_geometry`) by :func:`wbc.gait.build_walk`: every refusal is one line
naming the file and the key. The walk gives the CoM task its reference (the preview-controlled
CoM), the trunk task its heading and, with ``hands = "com"``, the hands a point held in the
walking frame.
"""

from __future__ import annotations

import dataclasses
import math

from wbc.gait import (Generator, Pose2, Reach, StepParameters, Timing, Walk, build_walk, explicit_footholds,
                      footsteps, parametric_footholds)
from wbc.gait.references import ComOffset, HeadingOffset, WalkingFrameOffset
from wbc.model.legs import LegGeometry

WALK_KEYS = ("first_foot", "steps", "step_length", "step_width", "turn", "close", "footholds", "start",
             "shift_time", "step_time", "double_support", "apex_height", "hands", "preview")
PARAMETRIC = ("steps", "step_length", "step_width", "turn", "close")
PREVIEW_KEYS = ("period", "horizon", "q_zmp", "r_jerk")
MAX_STEPS = 1000                  # footholds of one walk
MAX_HORIZON = 10.0                # [s] preview horizon
HAND_FRAMES = ("world", "com")


@dataclasses.dataclass(frozen=True)
class WalkSetup:
    """A scenario's walk: the references (:class:`wbc.gait.Walk`), the hands' frame and the leg
    geometry it was checked against."""

    walk: Walk = dataclasses.field(compare=False)
    hands: str
    geometry: LegGeometry


_GEOMETRY: dict[tuple, LegGeometry] = {}
_WALKS: dict[tuple, Walk] = {}


def _geometry(description, joints: dict[str, float]) -> LegGeometry:
    """The leg geometry of the robot in the initial posture, once per robot version and posture."""
    from wbc.model.legs import leg_geometry
    from wbc.model.robot import Robot

    key = (description.hash, str(description.mjcf), tuple(sorted(joints.items())))
    if key not in _GEOMETRY:
        if len(_GEOMETRY) >= 8:
            _GEOMETRY.pop(next(iter(_GEOMETRY)))
        robot = Robot(description)
        _GEOMETRY[key] = leg_geometry(robot, robot.configuration(joints))
    return _GEOMETRY[key]


def _bool(r, table: dict, key: str, path: str, default: bool) -> bool:
    v = table.get(key, r.default(f"{path}{key}", default))
    if not isinstance(v, bool):
        r.fail(f"{path}{key}", "true or false", v)
    return v


def _footholds(r, table: dict, path: str) -> list[list[float]]:
    v = table["footholds"]
    if not isinstance(v, list) or not v or len(v) > MAX_STEPS:
        r.fail(f"{path}footholds", f"a list of 1 to {MAX_STEPS} footholds [x, y, yaw]", v)
    out = []
    for i, point in enumerate(v):
        if (not isinstance(point, list) or len(point) != 3
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                           for x in point)):
            r.fail(f"{path}footholds[{i}]", "a list of 3 finite numbers [x, y, yaw]", point)
        out.append([float(x) for x in point])
    return out


def _steps(r, table: dict, path: str) -> int:
    n = r.integer(table, "steps", path, 1, min=1)
    if n > MAX_STEPS:
        r.fail(f"{path}steps", f"an integer in [1, {MAX_STEPS}]", n)
    return n


def parse_walk(r, raw: dict, robot, joints: dict[str, float], duration: float, dt: float) -> WalkSetup | None:
    """The walk of ``raw``'s ``[walk]`` table (None without one); ``r``: the scenario's reader."""
    if "walk" not in raw:
        return None
    table = r.table(raw, "walk", "", WALK_KEYS)
    p = "walk."
    if len(robot.feet) != 2:
        r.fail("walk", "a robot with two feet", f"{len(robot.feet)} feet")
    geo = _geometry(robot, joints)
    feet = tuple(f.name for f in robot.feet)
    initial = {f: Pose2(*geo.soles[f]) for f in feet}
    first = r.string(table, "first_foot", p, default=feet[0], choices=feet)
    if "footholds" in table:
        for k in PARAMETRIC:
            if k in table:
                r.fail(f"{p}{k}", "no parametric key beside walk.footholds", table[k])
        targets = explicit_footholds(initial, feet, _footholds(r, table, p))
    else:
        a, b = initial[feet[0]], initial[feet[1]]
        width0 = float(((a.x - b.x) ** 2 + (a.y - b.y) ** 2) ** 0.5)
        params = StepParameters(steps=_steps(r, table, p),
                                length=r.number(table, "step_length", p, default=0.0),
                                width=r.number(table, "step_width", p, default=width0, positive=True),
                                turn=r.number(table, "turn", p, default=0.0),
                                close=_bool(r, table, "close", p, True))
        targets = parametric_footholds(initial, feet, first, params)
    step_time = r.number(table, "step_time", p, positive=True)
    timing = Timing(start=r.number(table, "start", p, default=0.5, min=0.0),
                    shift_time=r.number(table, "shift_time", p, default=step_time, positive=True),
                    step_time=step_time,
                    double_support=r.number(table, "double_support", p, positive=True),
                    apex=r.number(table, "apex_height", p, positive=True))
    pt = r.table(table, "preview", p, PREVIEW_KEYS)
    pp = f"{p}preview."
    generator = Generator(period=r.number(pt, "period", pp, default=0.005, min=dt, max=0.05),
                          horizon=r.number(pt, "horizon", pp, default=1.6, positive=True, max=MAX_HORIZON),
                          q_zmp=r.number(pt, "q_zmp", pp, default=1.0, positive=True),
                          r_jerk=r.number(pt, "r_jerk", pp, default=1e-6, positive=True))
    hands = r.string(table, "hands", p, default="world", choices=HAND_FRAMES)
    reach = Reach(leg_length=geo.leg_length, hip_height=geo.hip_height, hip_width=geo.hip_width,
                  sole_width=geo.sole_width)
    key = (r.source, repr(initial), feet, first, repr(targets), geo.com, timing, generator, reach, duration)
    walk = _WALKS.get(key)
    if walk is None:                # a walk is pure data of its inputs: built once per process for them
        walk = build_walk(initial, feet, footsteps(initial, feet, first, targets), geo.com, timing, generator,
                          reach, duration, r.source)
        if len(_WALKS) >= 16:
            _WALKS.pop(next(iter(_WALKS)))
        _WALKS[key] = walk
    return WalkSetup(walk=walk, hands=hands, geometry=geo)


def attach_walk(r, specs: tuple, setup: WalkSetup) -> tuple:
    """The task specs with the walk's references: the CoM's (the CoM table then takes no
    trajectory), the trunk's heading, and with ``hands = "com"`` each hand held in the walking frame
    (its table then takes no position trajectory)."""
    out = []
    for s in specs:
        if s.kind == "com":
            if any(tr.segments for tr in s.trajectory):
                r.fail("tasks.com.trajectory", "no trajectory (the walk gives the CoM's reference)", "a trajectory")
            s = dataclasses.replace(s, reference=ComOffset(setup.walk))
        elif s.kind == "trunk":
            s = dataclasses.replace(s, reference=HeadingOffset(setup.walk))
        elif s.kind == "hand" and setup.hands == "com":
            if any(tr.segments for tr in s.position):
                r.fail(f"tasks.hands.{s.name}.position", 'no trajectory with walk.hands = "com" (the hand is held '
                       "in the walking frame)", "a trajectory")
            s = dataclasses.replace(s, reference=WalkingFrameOffset(setup.walk, setup.geometry.hands[s.name]))
        out.append(s)
    return tuple(out)


def walk_contacts(r, contacts: tuple, setup: WalkSetup) -> tuple:
    """The contact schedule of the walk (``FootPhases`` per foot, robot-description order): its
    unload, swing (the walk's sole trajectory) and load phases. A ``[contacts]`` schedule beside
    ``[walk]`` is refused: the walk gives it."""
    from wbc.tasks.schedule import FootPhases, PhaseSpec

    if contacts:
        r.fail(f"contacts.{contacts[0].foot}.phases", "no phases beside [walk] (the walk gives the schedule)",
               "a schedule")
    out = []
    for foot, sched in setup.walk.schedules.items():
        phases = tuple(PhaseSpec(ph.kind, ph.start, ph.end, trajectory=ph.swing)
                       for ph in sched.phases if ph.kind != "stance")
        if phases:
            out.append(FootPhases(foot, phases))
    return tuple(out)
