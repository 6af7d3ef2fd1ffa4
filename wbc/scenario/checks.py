"""Checks of a scenario that span several keys or need the MJCF: the name (a slug: it becomes a
folder), the run length (a whole number of steps, a bounded log), MuJoCo's solver parameters
(``solref``/``solimp`` in the ranges MuJoCo documents), pushes inside the run and the initial
posture inside the joint limits. Each failure is one :class:`~wbc.errors.ScenarioError` line
naming the file and the key; the ranges are listed in docs/scenario-format.md.
"""

from __future__ import annotations

import math
from functools import lru_cache

from wbc.results import outputs
from wbc.errors import ConfigError, ScenarioError
from wbc.errors import RobotDescriptionError

MAX_DURATION = 600.0           # [s] longest scenario
MAX_LOG_ROWS = 200_000         # logged control steps (≈ 1.6 kB each: a log stays below ~320 MB)
STEP_TOL = 1e-9                # relative tolerance of "duration is a whole number of dt"
MIN_IMP, MAX_IMP = 1e-4, 0.9999   # MuJoCo's mjMINIMP / mjMAXIMP: the impedance range it uses


def check_name(name: str, source: str) -> None:
    try:
        outputs.check_slug(name, source, "name")
    except ConfigError as exc:
        raise ScenarioError(source, "name", exc.expected, name) from None
    if "@" in name:                   # '@' marks a variant: the scenario with --set overrides
        raise ScenarioError(source, "name", outputs.SLUG_RULE, name)


def check_timing(duration: float, dt: float, control_every: int, source: str) -> None:
    """duration ≤ MAX_DURATION, duration = n·dt (n integer), n/control_every ≤ MAX_LOG_ROWS."""
    if duration > MAX_DURATION:
        raise ScenarioError(source, "duration", f"a number of seconds <= {MAX_DURATION:g}", duration)
    n = duration / dt
    rows = n / control_every + 1
    if not rows <= MAX_LOG_ROWS:                      # also catches n = inf (dt = 5e-324)
        raise ScenarioError(source, "duration", f"at most {MAX_LOG_ROWS} logged control steps "
                            f"(duration / (dt * control_every)), here {rows:.3g}", duration)
    k = round(n)
    if abs(n - k) > STEP_TOL * max(1.0, n):
        lo, hi = max(1, math.floor(n)) * dt, math.ceil(n) * dt
        raise ScenarioError(source, "duration", f"a whole number of dt = {dt:g} s steps (e.g. {lo:.10g} or "
                            f"{hi:.10g})", duration)


def check_solref(solref: tuple[float, float], dt: float, source: str, key: str = "feet.weld_solref") -> None:
    """MuJoCo's two formats: (timeconst [s] ≥ 2 dt, dampratio > 0), or direct (−stiffness < 0,
    −damping ≤ 0). Mixed signs and zeros are refused."""
    tc, dr = solref
    if tc > 0 and dr > 0:
        if tc < 2 * dt:
            raise ScenarioError(source, key, f"timeconst >= 2 dt = {2 * dt:g} s (MuJoCo would clamp it)", list(solref))
        return
    if tc < 0 and dr <= 0:
        return
    raise ScenarioError(source, key, "[timeconst > 0, dampratio > 0] or direct [-stiffness < 0, -damping <= 0]",
                        list(solref))


def check_solimp(solimp: tuple[float, ...], source: str, key: str = "feet.weld_solimp") -> None:
    """[dmin, dmax, width, midpoint, power]: dmin, dmax in [1e-4, 0.9999], width > 0 [m],
    midpoint in (0, 1), power >= 1 (MuJoCo's solimp)."""
    dmin, dmax, width, mid, power = solimp
    if not (MIN_IMP <= dmin <= MAX_IMP and MIN_IMP <= dmax <= MAX_IMP and width > 0 and 0 < mid < 1
            and power >= 1):
        raise ScenarioError(source, key, f"[dmin, dmax in [{MIN_IMP:g}, {MAX_IMP:g}], width > 0, "
                            "midpoint in (0, 1), power >= 1]", list(solimp))


def check_push(start: float, length: float, duration: float, source: str, path: str) -> None:
    if start + length > duration + 1e-12:
        raise ScenarioError(source, f"{path}start", f"a push ending by the end of the run (start + duration <= "
                            f"{duration:g} s)", start)


@lru_cache(maxsize=8)
def joint_ranges(mjcf: str) -> dict[str, tuple[float, float]]:
    """Limited hinge joints of the MJCF -> (lower, upper) [rad]."""
    from wbc.model.mjcf_check import compile_mjcf

    m = compile_mjcf(mjcf)
    return {m.joint(i).name: (float(m.jnt_range[i, 0]), float(m.jnt_range[i, 1]))
            for i in range(m.njnt) if m.jnt_limited[i]}


def check_posture(joints: dict[str, float], overrides, posture: str, robot, hinges, source: str) -> None:
    """Every posture joint is a hinge of the MJCF (else an error naming the robot description's
    ``postures.<posture>.<joint>``); every initial angle lies inside its MJCF range (key: the
    override ``initial.joints.<joint>``, else the description's posture)."""
    for j in robot.postures[posture]:
        if j not in hinges:
            raise RobotDescriptionError(robot.source, f"postures.{posture}.{j}", "a hinge joint of the MJCF",
                                        "unknown joint")
    for j, angle in joints.items():
        lo, hi = joint_ranges(str(robot.mjcf)).get(j, (-math.inf, math.inf))
        if not lo <= angle <= hi:
            if j in overrides:
                raise ScenarioError(source, f"initial.joints.{j}", f"an angle inside the joint limits "
                                    f"[{lo:g}, {hi:g}] rad", angle)
            raise RobotDescriptionError(robot.source, f"postures.{posture}.{j}", f"an angle inside the joint "
                                        f"limits [{lo:g}, {hi:g}] rad", angle)
