"""Scenario files (TOML): load, validate, describe an experiment as data.

Every error is one line naming the file, the key path, what was expected and what was given
(:class:`wbc.errors.ScenarioError`). The format is documented in docs/scenario-format.md.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import mujoco

from wbc.scenario import checks
from wbc.controller import validate_settings
from wbc.errors import RobotDescriptionError, ScenarioError
from wbc.model.description import RobotDescription, load_description
from wbc.scenario.reader import Reader
from wbc.scenario.tasks import AXES, ComSpec, HandSpec, check_moved, parse_tasks

FEET_MODES = ("weld", "contact")
FRICTION_CONES = ("pyramidal", "elliptic")
WALL_KINDS = ("none", "spring", "geom")
NORMALS = ("x", "-x", "y", "-y", "z", "-z")


@dataclass(frozen=True)
class Initial:
    posture: str
    joints: dict[str, float]          # the full joint map (posture + overrides) [rad]


@dataclass(frozen=True)
class Feet:
    mode: str                         # "weld" (fixed, as in the paper) or "contact"
    friction: float                   # Coulomb μ for the controller's cones and for MuJoCo contact
    weld_solref: tuple[float, float]
    weld_solimp: tuple[float, float, float, float, float]
    cone: str = "pyramidal"           # MuJoCo friction cone of the contacts ("pyramidal" or "elliptic")
    impratio: float = 1.0             # MuJoCo frictional-to-normal impedance ratio (elliptic cones)


@dataclass(frozen=True)
class Wall:
    kind: str                         # "none", "spring" (virtual spring) or "geom" (MuJoCo contact)
    hand: str
    axis: int                         # world axis of the wall normal (0, 1, 2)
    sign: float                       # +1: the hand pushes towards +axis
    stiffness: float                  # [N/m] (spring)
    damping: float                    # [N s/m] (spring, only while in contact)
    gap: float                        # wall surface minus initial hand point along the normal [m]


@dataclass(frozen=True)
class Push:
    body: str
    start: float
    duration: float
    force: tuple[float, float, float]     # world frame [N], applied at the body origin + point
    point: tuple[float, float, float]     # in the body frame [m]


@dataclass(frozen=True)
class Noise:
    seed: int
    q_std: float                      # [rad] on the joint angles
    v_std: float                      # [rad/s]
    force_std: float                  # [N] measured hand force


@dataclass(frozen=True)
class Disturbances:
    pushes: tuple[Push, ...] = ()
    noise: Noise | None = None
    inertia_scale: dict[str, float] = field(default_factory=dict)   # controller model only


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    source: str
    robot: RobotDescription
    duration: float
    dt: float
    control_every: int
    torque_limit: float | None
    initial: Initial
    feet: Feet
    wall: Wall
    switch_time: float | None
    task_specs: tuple                 # one spec per task, in the task set's order (wbc.scenario.tasks)
    disturbances: Disturbances
    controllers: dict[str, dict[str, Any]]
    hash: str
    raw: dict[str, Any] = field(repr=False)

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.dt))

    def specs(self, kind: str) -> tuple:
        """The task specs of one kind (``"hand"``, ``"com"``, …), in order."""
        return tuple(s for s in self.task_specs if s.kind == kind)

    @property
    def com(self) -> ComSpec:
        return self.specs("com")[0]

    @property
    def hands(self) -> dict[str, HandSpec]:
        return {s.name: s for s in self.specs("hand")}

    def controller_config(self, name: str) -> dict[str, Any]:
        return dict(self.controllers.get(name, {}))


@lru_cache(maxsize=8)
def _mjcf_names(mjcf: str) -> tuple[frozenset[str], frozenset[str]]:
    m = mujoco.MjModel.from_xml_path(mjcf)
    bodies = frozenset(m.body(i).name for i in range(m.nbody))
    joints = frozenset(m.joint(i).name for i in range(m.njnt))
    return bodies, joints


TOP_KEYS = ("name", "description", "robot", "duration", "dt", "control_every", "torque_limit",
            "initial", "feet", "wall", "switch", "tasks", "disturbances", "controllers")


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Load a scenario by path, or by name from the shipped ``scenarios/`` folder."""
    return parse_scenario(*read_scenario_raw(path_or_name))


def read_scenario_raw(path_or_name: str | Path) -> tuple[dict[str, Any], str]:
    """(raw TOML dict, source path) of a scenario file or shipped name, not yet validated."""
    path = resolve_scenario_path(path_or_name)
    source = str(path)
    try:
        raw = tomllib.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, "<file>", "UTF-8 text", str(exc)) from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "<file>", "valid TOML", str(exc)) from None
    except OSError as exc:
        raise ScenarioError(source, "<file>", "a readable file", exc.strerror) from None
    return raw, source


def shipped_scenarios() -> list[str]:
    return sorted(p.stem for p in Path(str(resources.files("wbc.scenarios"))).glob("*.toml"))


def resolve_scenario_path(path_or_name: str | Path) -> Path:
    p = Path(path_or_name)
    try:
        exists = p.exists()
    except (OSError, ValueError) as exc:  # e.g. a name too long for the file system
        raise ScenarioError(str(path_or_name)[:80], "<file>", "a scenario name or path",
                            getattr(exc, "strerror", None) or str(exc)) from None
    if p.suffix == ".toml" or exists:
        if not exists:
            raise ScenarioError(str(p), "<file>", "an existing scenario file", str(p))
        return p
    shipped = Path(str(resources.files("wbc.scenarios"))) / f"{path_or_name}.toml"
    if not shipped.exists():
        raise ScenarioError("scenario", "name", f"one of {', '.join(shipped_scenarios())} or a .toml path",
                            str(path_or_name))
    return shipped


def parse_scenario(raw: dict[str, Any], source: str = "<scenario>") -> Scenario:
    r = Reader(source)
    r.keys(raw, TOP_KEYS, "")
    name = r.string(raw, "name", "")
    checks.check_name(name, source)
    description = r.string(raw, "description", "", default="")
    robot_ref = raw.get("robot", "hoap2")
    if not isinstance(robot_ref, dict):           # a table: the description a run folder embeds
        robot_ref = r.string(raw, "robot", "", default="hoap2")
    base = Path(source).parent if Path(source).is_file() else None
    try:
        robot = load_description(robot_ref, base)
    except RobotDescriptionError as exc:
        if exc.source != "robot" and Path(exc.source).is_file():   # inside the description: its file and key
            raise
        raise ScenarioError(source, "robot", exc.expected, exc.given) from None
    bodies, mj_joints = _mjcf_names(str(robot.mjcf))
    duration = r.number(raw, "duration", "", positive=True)
    dt = r.number(raw, "dt", "", positive=True, max=0.01)
    if duration < dt:
        r.fail("duration", f"a number >= dt ({dt})", duration)
    control_every = r.integer(raw, "control_every", "", 1, min=1)
    checks.check_timing(duration, dt, control_every, source)
    torque_limit = r.number(raw, "torque_limit", "", positive=True) if "torque_limit" in raw else None

    # initial posture
    t = r.table(raw, "initial", "", ("posture", "joints"))
    posture = r.string(t, "posture", "initial.", default="home")
    if posture not in robot.postures:
        r.fail("initial.posture", f"one of {', '.join(robot.postures)}", posture)
    joints = dict(robot.postures[posture])
    overrides = r.table(t, "joints", "initial.", None)
    for j in overrides:
        if j not in mj_joints or j == robot.free_joint:
            r.fail(f"initial.joints.{j}", "a hinge joint of the robot", "unknown joint")
        joints[j] = r.number(overrides, j, "initial.joints.")
    checks.check_posture(joints, overrides, posture, robot, mj_joints - {robot.free_joint}, source)

    # feet
    t = r.table(raw, "feet", "", ("mode", "friction", "weld_solref", "weld_solimp", "cone", "impratio"))
    feet = Feet(
        mode=r.string(t, "mode", "feet.", default="weld", choices=FEET_MODES),
        friction=r.number(t, "friction", "feet.", default=0.8, min=0.0),
        weld_solref=r.vector(t, "weld_solref", "feet.", 2, default=(max(0.002, 2 * dt), 1.0)),  # MuJoCo's floor  # type: ignore[arg-type]
        weld_solimp=r.vector(t, "weld_solimp", "feet.", 5,  # type: ignore[arg-type]
                             default=(0.999, 0.9999, 1e-4, 0.5, 2.0)),
        cone=r.string(t, "cone", "feet.", default="pyramidal", choices=FRICTION_CONES),
        impratio=r.number(t, "impratio", "feet.", default=1.0, min=1.0),
    )
    checks.check_solref(feet.weld_solref, dt, source)
    checks.check_solimp(feet.weld_solimp, source)

    # tasks (hands first: the wall names one)
    check_moved(raw, source)
    task_specs = parse_tasks(r, r.table(raw, "tasks", "", None), robot, feet,
                             len(mj_joints - {robot.free_joint}), duration, dt)
    hands = {s.name: s for s in task_specs if s.kind == "hand"}

    # wall
    t = r.table(raw, "wall", "", ("kind", "hand", "normal", "stiffness", "damping", "gap"))
    kind = r.string(t, "kind", "wall.", default="none", choices=WALL_KINDS)
    hand = r.string(t, "hand", "wall.", default=robot.hands[0].name, choices=tuple(h.name for h in robot.hands))
    normal = r.string(t, "normal", "wall.", default="x", choices=NORMALS)
    wall = Wall(kind=kind, hand=hand, axis=AXES.index(normal[-1]), sign=-1.0 if normal[0] == "-" else 1.0,
                stiffness=r.number(t, "stiffness", "wall.", default=2000.0, positive=True),
                damping=r.number(t, "damping", "wall.", default=0.0, min=0.0),
                gap=r.number(t, "gap", "wall.", default=0.0))
    for hname, htask in hands.items():
        if hname != hand and any(tr.segments for tr in htask.force):
            r.fail(f"tasks.hands.{hname}.force", f"no force trajectory (only the wall hand {hand!r} meets a wall)",
                   "a force trajectory")
    if kind == "none" and any(any(tr.segments) for h in hands.values() for tr in h.force):
        r.fail("wall.kind", "spring or geom (a hand task has a force trajectory)", kind)

    t = r.table(raw, "switch", "", ("time",))
    switch_time = r.number(t, "time", "switch.", min=0.0) if "time" in t else None
    if switch_time is not None and switch_time > duration:
        r.fail("switch.time", f"a time <= duration ({duration})", switch_time)

    # disturbances
    dt_ = r.table(raw, "disturbances", "", ("pushes", "noise", "model_mismatch"))
    pushes = []
    plist = dt_.get("pushes", [])
    if not isinstance(plist, list):
        r.fail("disturbances.pushes", "a list of push tables", plist)
    for i, pt in enumerate(plist):
        p = f"disturbances.pushes[{i}]."
        if not isinstance(pt, dict):
            r.fail(f"disturbances.pushes[{i}]", "a push table", pt)
        r.keys(pt, ("body", "start", "duration", "force", "point"), p)
        body = r.string(pt, "body", p, default=robot.base_body)
        if body not in bodies:
            r.fail(f"{p}body", "a body of the robot", body)
        start, length = r.number(pt, "start", p, min=0.0), r.number(pt, "duration", p, positive=True)
        checks.check_push(start, length, duration, source, p)
        pushes.append(Push(body=body, start=start, duration=length,
                           force=r.vector(pt, "force", p, 3),  # type: ignore[arg-type]
                           point=r.vector(pt, "point", p, 3, default=(0.0, 0.0, 0.0))))  # type: ignore[arg-type]
    noise = None
    if "noise" in dt_:
        nt = r.table(dt_, "noise", "disturbances.", ("seed", "q_std", "v_std", "force_std"))
        noise = Noise(seed=r.integer(nt, "seed", "disturbances.noise.", 0, min=0),
                      q_std=r.number(nt, "q_std", "disturbances.noise.", default=0.0, min=0.0),
                      v_std=r.number(nt, "v_std", "disturbances.noise.", default=0.0, min=0.0),
                      force_std=r.number(nt, "force_std", "disturbances.noise.", default=0.0, min=0.0))
    mm = r.table(dt_, "model_mismatch", "disturbances.", ("inertia_scale",))
    scale_t = r.table(mm, "inertia_scale", "disturbances.model_mismatch.", None)
    scale = {}
    for j in scale_t:
        if j != "*" and j not in mj_joints:
            r.fail(f"disturbances.model_mismatch.inertia_scale.{j}", "'*' or a joint name (root = trunk)",
                   "unknown joint")
        scale[j] = r.number(scale_t, j, "disturbances.model_mismatch.inertia_scale.", positive=True)

    controllers = r.table(raw, "controllers", "", None)
    for cname, ct in controllers.items():
        if not isinstance(ct, dict):
            r.fail(f"controllers.{cname}", "a table of controller settings", ct)
    validate_settings(controllers, source)

    # default=str: free-form [controllers.*] tables may hold TOML dates/times
    # The robot enters by content (its description's hash), not by how it was named.
    digest = hashlib.sha256(json.dumps({k: v for k, v in raw.items() if k != "robot"},
                                       sort_keys=True, default=str).encode())
    digest.update(robot.hash.encode())
    return Scenario(
        name=name, description=description, source=source, robot=robot, duration=duration, dt=dt,
        control_every=control_every, torque_limit=torque_limit,
        initial=Initial(posture=posture, joints=joints), feet=feet, wall=wall, switch_time=switch_time,
        task_specs=task_specs,
        disturbances=Disturbances(pushes=tuple(pushes), noise=noise, inertia_scale=scale),
        controllers={k: dict(v) for k, v in controllers.items()}, hash=digest.hexdigest()[:16], raw=raw,
    )
