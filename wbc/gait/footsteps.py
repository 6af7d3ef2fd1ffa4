"""Footstep plans: where each foot lands, when, and whether the robot can take the step.

A plan alternates the two feet, starting with ``first``. It is given either by parameters
(number of steps, step length and width, total turn; docs/walking.md, "Footholds") or as an explicit
list of footholds ``[x, y, yaw]`` in world axes. Every foothold is checked against the robot's leg
geometry (:class:`Reach`) and refused with one line naming the file and key
(:class:`~wbc.errors.ScenarioError`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from wbc.errors import ScenarioError

MAX_STEP_YAW = math.pi / 4        # [rad] largest change of heading between the stance and the landing foot


@dataclass(frozen=True)
class Pose2:
    """A sole on the ground: centre (x, y, z) [m] and heading ``yaw`` [rad] about world z."""

    x: float
    y: float
    z: float
    yaw: float

    def relative(self, other: Pose2) -> tuple[float, float, float, float]:
        """``other`` in this sole's frame: (dx, dy, dz, dyaw), dyaw wrapped to (−π, π]."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        ex, ey = other.x - self.x, other.y - self.y
        dyaw = math.remainder(other.yaw - self.yaw, 2.0 * math.pi)
        return c * ex + s * ey, -s * ex + c * ey, other.z - self.z, dyaw


@dataclass(frozen=True)
class Reach:
    """The leg geometry a plan is checked against (docs/walking.md, "What the robot can take").

    ``leg_length``: hip joint to sole centre with the leg straight [m]; ``hip_height``: hip joint
    above the sole in the initial posture [m]; ``hip_width``: distance between the two hip joints
    [m]; ``sole_width``: the sole's width [m]. One leg reaches ``sqrt(leg² − hip_height²)``
    horizontally from under its hip.
    """

    leg_length: float
    hip_height: float
    hip_width: float
    sole_width: float

    @property
    def horizontal(self) -> float:
        return math.sqrt(max(self.leg_length**2 - self.hip_height**2, 0.0))


@dataclass(frozen=True)
class Footstep:
    """One step: ``foot`` leaves ``start`` and lands on ``target`` while the other foot stands on
    ``stance``; ``keys`` names the scenario key and its value behind each check of the target
    (``"side"``, ``"reach"``, ``"yaw"``), for the error message."""

    foot: str
    start: Pose2
    target: Pose2
    stance: Pose2
    keys: dict[str, tuple[str, object]]


@dataclass(frozen=True)
class StepParameters:
    """A parametric plan (docs/walking.md, "Footholds"): ``steps`` footholds, each ``length`` ahead of
    the previous one along the walking path and ``width`` apart laterally; the heading turns by
    ``turn`` [rad] over the walk, in equal parts; ``close``: the last step lands beside the
    other foot instead of ahead of it (the walk ends in double support, feet side by side)."""

    steps: int
    length: float
    width: float
    turn: float = 0.0
    close: bool = True


def _side(initial: dict[str, Pose2], feet: Sequence[str]) -> dict[str, float]:
    """+1 for the foot on the left of the initial heading, −1 for the other."""
    a, b = (initial[f] for f in feet)
    yaw = math.atan2(math.sin(a.yaw) + math.sin(b.yaw), math.cos(a.yaw) + math.cos(b.yaw))
    lateral = -math.sin(yaw) * (a.x - b.x) + math.cos(yaw) * (a.y - b.y)
    return {feet[0]: 1.0 if lateral > 0 else -1.0, feet[1]: -1.0 if lateral > 0 else 1.0}


def _order(feet: Sequence[str], first: str, n: int) -> list[str]:
    other = feet[1] if first == feet[0] else feet[0]
    return [first if i % 2 == 0 else other for i in range(n)]


Targets = list[tuple[Pose2, dict[str, tuple[str, object]]]]


def parametric_footholds(initial: dict[str, Pose2], feet: Sequence[str], first: str, p: StepParameters,
                         ground: Callable[[float, float], float] | None = None) -> Targets:
    """(foothold, keys) of each step of a parametric plan (docs/walking.md, eq. (W7)).

    The path starts at the midpoint of the initial soles with their mean heading θ₀; step k
    (1 … n) turns the heading to θ_k = θ₀ + k δ (δ = turn / n, or turn / (n − 1) when ``close``: the
    closing step keeps the heading) and advances the path centre by ``length`` along it
    (``close``: not the last step); the foot lands at the centre plus ``±width/2`` across the heading
    (its own side), at the ground's height there.
    """
    side = _side(initial, feet)
    a, b = (initial[f] for f in feet)
    yaw = math.atan2(math.sin(a.yaw) + math.sin(b.yaw), math.cos(a.yaw) + math.cos(b.yaw))
    cx, cy = (a.x + b.x) / 2.0, (a.y + b.y) / 2.0
    z0 = (a.z + b.z) / 2.0
    turning = p.steps - 1 if p.close and p.steps > 1 else p.steps
    delta = p.turn / turning if turning else 0.0
    out = []
    for k, foot in enumerate(_order(feet, first, p.steps)):
        closing = p.close and k == p.steps - 1 and p.steps > 1
        if not closing:
            yaw += delta
            cx, cy = cx + p.length * math.cos(yaw), cy + p.length * math.sin(yaw)
        s = side[foot] * p.width / 2.0
        x, y = cx - s * math.sin(yaw), cy + s * math.cos(yaw)
        z = z0 + (ground(x, y) if ground is not None else 0.0)
        keys = {"side": ("walk.step_width", p.width),
                "reach": ("walk.step_length", p.length) if p.length else ("walk.step_width", p.width),
                "yaw": ("walk.turn", p.turn)}
        out.append((Pose2(x, y, z, yaw), keys))
    return out


def explicit_footholds(initial: dict[str, Pose2], feet: Sequence[str], points: Sequence[Sequence[float]],
                       ground: Callable[[float, float], float] | None = None) -> Targets:
    """(foothold, keys) of an explicit list of ``[x, y, yaw]``: every check names ``walk.footholds[i]``."""
    z0 = sum(initial[f].z for f in feet) / 2.0
    out: Targets = []
    for i, (x, y, yaw) in enumerate(points):
        key = (f"walk.footholds[{i}]", [float(x), float(y), float(yaw)])
        z = z0 + (ground(x, y) if ground is not None else 0.0)
        out.append((Pose2(float(x), float(y), z, float(yaw)), {"side": key, "reach": key, "yaw": key}))
    return out


def footsteps(initial: dict[str, Pose2], feet: Sequence[str], first: str,
              targets: Targets) -> list[Footstep]:
    """The steps of a plan: step i moves the foot of the alternation starting at ``first`` from
    where it stands to ``targets[i]`` while the other foot stands."""
    where = dict(initial)
    steps = []
    for foot, (target, keys) in zip(_order(feet, first, len(targets)), targets):
        other = feet[1] if foot == feet[0] else feet[0]
        steps.append(Footstep(foot=foot, start=where[foot], target=target, stance=where[other], keys=keys))
        where[foot] = target
    return steps


def check_reach(steps: Sequence[Footstep], initial: dict[str, Pose2], feet: Sequence[str], reach: Reach,
                source: str) -> None:
    """Refuse a step the robot cannot take (docs/walking.md, (W8)), naming its key:

    - its heading within ±45° of the stance foot's;
    - the landing foot on its own side of the stance foot, the sole centres at least one sole
      width apart across the stance heading (the soles do not overlap);
    - its horizontal offset from under its hip, both hips at ``hip_height`` over the stance sole,
      within the two legs' reach: ‖(dx, dy ∓ hip_width, dz)‖ ≤ 2 √(leg² − hip_height²).
    """
    side = _side(initial, feet)
    for i, st in enumerate(steps):
        dx, dy, dz, dyaw = st.stance.relative(st.target)
        s = side[st.foot]
        where = f"step {i + 1} ({st.foot} to x = {st.target.x:.4g}, y = {st.target.y:.4g} m)"
        if abs(dyaw) > MAX_STEP_YAW + 1e-12:
            key, given = st.keys["yaw"]
            raise ScenarioError(source, key, f"a heading change per step within +-{MAX_STEP_YAW:.4g} rad; {where} "
                                f"turns {dyaw:.4g} rad", given)
        if s * dy < reach.sole_width:
            key, given = st.keys["side"]
            raise ScenarioError(source, key, f"footholds on the foot's own side of the stance sole, at least the "
                                f"sole width {reach.sole_width:g} m across; {where} is {s * dy:.4g} m across",
                                given)
        offset = math.hypot(dx, dy - s * reach.hip_width, dz)      # (no overflow for huge offsets)
        if offset > 2.0 * reach.horizontal:
            key, given = st.keys["reach"]
            raise ScenarioError(source, key, f"footholds within the legs' reach 2 sqrt(leg^2 - hip_height^2) = "
                                f"{2 * reach.horizontal:.4g} m of the stance hip; {where} is {offset:.4g} m "
                                "from it", given)
