"""Scenario files (TOML): load, validate, describe an experiment as data.

Every error is one line naming the file, the key path, what was expected and what was given
(:class:`wbc.errors.ScenarioError`). The format is documented in docs/scenario-format.md.
"""

from __future__ import annotations

import hashlib
import json
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from wbc.controller import validate_settings
from wbc.errors import RobotDescriptionError, ScenarioError
from wbc.model.description import load_description
from wbc.model.mjcf_check import compile_mjcf
from wbc.scenario import checks
from wbc.scenario.contacts import parse_contacts
from wbc.scenario.reader import Reader
from wbc.scenario.spec import Disturbances, Feet, Initial, Noise, Payload, Push, Scenario, TerrainBox, Wall
from wbc.scenario.tasks import check_moved, controller_task_table, parse_tasks
from wbc.scenario.walk import attach_walk, parse_walk, walk_contacts
from wbc.tasks.base import AXES
from wbc.textfile import load_toml
from wbc.time_limit import default_limit

FEET_MODES = ("weld", "contact")
FRICTION_CONES = ("pyramidal", "elliptic")
WALL_KINDS = ("none", "spring", "geom")
NORMALS = ("x", "-x", "y", "-y", "z", "-z")


def _mjcf_names(mjcf: str) -> tuple[frozenset[str], frozenset[str]]:
    """The body and joint names of an MJCF file, compiled once per file version (path, size,
    mtime): an edited file is read again."""
    st = Path(mjcf).stat()
    return _compiled_names(mjcf, st.st_size, st.st_mtime_ns)


@lru_cache(maxsize=8)
def _compiled_names(mjcf: str, size: int, mtime_ns: int) -> tuple[frozenset[str], frozenset[str]]:
    m = compile_mjcf(mjcf)                  # refused here, with one line, if MuJoCo rejects it
    bodies = frozenset(m.body(i).name for i in range(m.nbody))
    joints = frozenset(m.joint(i).name for i in range(m.njnt))
    return bodies, joints


TOP_KEYS = ("name", "description", "robot", "duration", "dt", "control_every", "torque_limit", "time_limit",
            "initial", "feet", "wall", "switch", "tasks", "contacts", "terrain", "disturbances",
            "controllers", "walk")


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Load a scenario by path, or by name from the shipped ``scenarios/`` folder."""
    return parse_scenario(*read_scenario_raw(path_or_name))


def read_scenario_raw(path_or_name: str | Path) -> tuple[dict[str, Any], str]:
    """(raw TOML dict, source path) of a scenario file or shipped name, not yet validated."""
    path = resolve_scenario_path(path_or_name)
    source = str(path)
    return load_toml(path, ScenarioError, source), source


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


def parse_scenario(raw: dict[str, Any], source: str = "<scenario>", reader: Reader | None = None) -> Scenario:
    """The validated scenario of a raw TOML dict (``reader``: the typed reader to use, by default
    a plain :class:`~wbc.scenario.reader.Reader` of ``source``)."""
    r = reader or Reader(source)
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
        if exc.source != "robot" and Path(exc.source).exists():    # inside the description: its file and key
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
    time_limit = (r.number(raw, "time_limit", "", positive=True) if "time_limit" in raw
                  else default_limit(duration))

    # initial posture
    table = r.table(raw, "initial", "", ("posture", "joints"))
    posture = r.string(table, "posture", "initial.", default="home")
    if posture not in robot.postures:
        r.fail("initial.posture", f"one of {', '.join(robot.postures)}", posture)
    joints = dict(robot.postures[posture])
    overrides = r.table(table, "joints", "initial.", None)
    for j in overrides:
        if j not in mj_joints or j == robot.free_joint:
            r.fail(f"initial.joints.{j}", "a hinge joint of the robot", "unknown joint")
        joints[j] = r.number(overrides, j, "initial.joints.")
    checks.check_posture(joints, overrides, posture, robot, mj_joints - {robot.free_joint}, source)

    # feet
    table = r.table(raw, "feet", "", ("mode", "friction", "weld_solref", "weld_solimp", "cone", "impratio"))
    feet = Feet(
        mode=r.string(table, "mode", "feet.", default="weld", choices=FEET_MODES),
        friction=r.number(table, "friction", "feet.", default=0.8, min=0.0),
        weld_solref=r.vector(table, "weld_solref", "feet.", 2, default=(max(0.002, 2 * dt), 1.0)),  # MuJoCo's floor  # type: ignore[arg-type]
        weld_solimp=r.vector(table, "weld_solimp", "feet.", 5,  # type: ignore[arg-type]
                             default=(0.999, 0.9999, 1e-4, 0.5, 2.0)),
        cone=r.string(table, "cone", "feet.", default="pyramidal", choices=FRICTION_CONES),
        impratio=r.number(table, "impratio", "feet.", default=1.0, min=1.0),
    )
    checks.check_solref(feet.weld_solref, dt, source)
    checks.check_solimp(feet.weld_solimp, source)

    # the contact schedule, then the tasks (hands first: the wall names one)
    contacts, force_max = parse_contacts(r, raw, robot, duration)
    walk = parse_walk(r, raw, robot, joints, duration, dt)
    if walk is not None:                          # the walk's schedule (wbc.scenario.walk)
        contacts = walk_contacts(r, contacts, walk)
    swinging = tuple(f.foot for f in contacts if any(p.kind == "swing" for p in f.phases))
    check_moved(raw, source)
    task_specs = parse_tasks(r, r.table(raw, "tasks", "", None), robot, feet,
                             len(mj_joints - {robot.free_joint}), duration, dt, swinging)
    if walk is not None:
        task_specs = attach_walk(r, task_specs, walk)
    hands = {s.name: s for s in task_specs if s.kind == "hand"}

    # wall
    table = r.table(raw, "wall", "", ("kind", "hand", "normal", "stiffness", "damping", "gap"))
    kind = r.string(table, "kind", "wall.", default="none", choices=WALL_KINDS)
    hand = r.string(table, "hand", "wall.", default=robot.hands[0].name, choices=tuple(h.name for h in robot.hands))
    normal = r.string(table, "normal", "wall.", default="x", choices=NORMALS)
    wall = Wall(kind=kind, hand=hand, axis=AXES.index(normal[-1]), sign=-1.0 if normal[0] == "-" else 1.0,
                stiffness=r.number(table, "stiffness", "wall.", default=2000.0, positive=True),
                damping=r.number(table, "damping", "wall.", default=0.0, min=0.0),
                gap=r.number(table, "gap", "wall.", default=0.0))
    for hname, htask in hands.items():
        if hname != hand and any(tr.segments for tr in htask.force):
            r.fail(f"tasks.hands.{hname}.force", f"no force trajectory (only the wall hand {hand!r} meets a wall)",
                   "a force trajectory")
    if kind == "none" and any(any(tr.segments) for h in hands.values() for tr in h.force):
        r.fail("wall.kind", "spring or geom (a hand task has a force trajectory)", kind)

    terrain = []
    for p, tt in r.table_list(raw, "terrain", "", ("kind", "center", "half_size", "rotation"),
                              "a list of terrain tables ([[terrain]])", "a terrain table"):
        r.string(tt, "kind", p, default="box", choices=("box",))
        half = r.vector(tt, "half_size", p, 3)
        if min(half) <= 0:
            r.fail(f"{p}half_size", "3 numbers > 0 [m]", tt["half_size"])
        terrain.append(TerrainBox(center=r.vector(tt, "center", p, 3), half_size=half,  # type: ignore[arg-type]
                                  rotation=r.vector(tt, "rotation", p, 3, default=(0.0, 0.0, 0.0))))  # type: ignore[arg-type]

    table = r.table(raw, "switch", "", ("time",))
    switch_time = r.number(table, "time", "switch.", min=0.0) if "time" in table else None
    if switch_time is not None and switch_time > duration:
        r.fail("switch.time", f"a time <= duration ({duration})", switch_time)

    # disturbances
    dist = r.table(raw, "disturbances", "", ("pushes", "noise", "model_mismatch", "payload"))
    payload = None
    if "payload" in dist:
        pt = r.table(dist, "payload", "disturbances.", ("body", "mass", "point"))
        pbody = r.string(pt, "body", "disturbances.payload.", default=robot.base_body)
        if pbody not in bodies:
            r.fail("disturbances.payload.body", "a body of the robot", pbody)
        payload = Payload(body=pbody, mass=r.number(pt, "mass", "disturbances.payload.", positive=True),
                          point=r.vector(pt, "point", "disturbances.payload.", 3, default=(0.0, 0.0, 0.0)))  # type: ignore[arg-type]
    pushes = []
    for p, pt in r.table_list(dist, "pushes", "disturbances.", ("body", "start", "duration", "force", "point"),
                              "a list of push tables", "a push table"):
        body = r.string(pt, "body", p, default=robot.base_body)
        if body not in bodies:
            r.fail(f"{p}body", "a body of the robot", body)
        start, length = r.number(pt, "start", p, min=0.0), r.number(pt, "duration", p, positive=True)
        checks.check_push(start, length, duration, source, p)
        pushes.append(Push(body=body, start=start, duration=length,
                           force=r.vector(pt, "force", p, 3),  # type: ignore[arg-type]
                           point=r.vector(pt, "point", p, 3, default=(0.0, 0.0, 0.0))))  # type: ignore[arg-type]
    noise = None
    if "noise" in dist:
        nt = r.table(dist, "noise", "disturbances.", ("seed", "q_std", "v_std", "force_std"))
        noise = Noise(seed=r.integer(nt, "seed", "disturbances.noise.", 0, min=0),
                      q_std=r.number(nt, "q_std", "disturbances.noise.", default=0.0, min=0.0),
                      v_std=r.number(nt, "v_std", "disturbances.noise.", default=0.0, min=0.0),
                      force_std=r.number(nt, "force_std", "disturbances.noise.", default=0.0, min=0.0))
    mm = r.table(dist, "model_mismatch", "disturbances.", ("inertia_scale",))
    scale_t = r.table(mm, "inertia_scale", "disturbances.model_mismatch.", None)
    scale = {}
    for j in scale_t:
        if j != "*" and j not in mj_joints:
            r.fail(f"disturbances.model_mismatch.inertia_scale.{j}", "'*' or a joint name (root = trunk)",
                   "unknown joint")
        scale[j] = r.number(scale_t, j, "disturbances.model_mismatch.inertia_scale.", positive=True)

    controllers = dict(r.table(raw, "controllers", "", None))
    controller_tasks = {}
    for cname, ct in controllers.items():
        if not isinstance(ct, dict):
            r.fail(f"controllers.{cname}", "a table of controller settings", ct)
        if "tasks" in ct:               # that controller's own gains and weights (docs/tuning.md)
            own = controller_task_table(r, r.table(ct, "tasks", f"controllers.{cname}.", None), cname,
                                        r.table(raw, "tasks", "", None), tuple(h.name for h in robot.hands))
            controller_tasks[cname] = parse_tasks(Reader(source), own, robot, feet,
                                                  len(mj_joints - {robot.free_joint}), duration, dt, swinging)
            if walk is not None:        # the same walking references as the scenario's tasks
                controller_tasks[cname] = attach_walk(Reader(source), controller_tasks[cname], walk)
            controllers[cname] = {k: v for k, v in ct.items() if k != "tasks"}
    validate_settings(controllers, source)

    # default=str: free-form [controllers.*] tables may hold TOML dates/times
    # The robot enters by content (its description's hash), not by how it was named; the
    # wall-clock time_limit is not part of the experiment (it never changes a number).
    digest = hashlib.sha256(json.dumps({k: v for k, v in raw.items() if k not in ("robot", "time_limit")},
                                       sort_keys=True, default=str).encode())
    digest.update(robot.hash.encode())
    return Scenario(
        name=name, description=description, source=source, robot=robot, duration=duration, dt=dt,
        control_every=control_every, torque_limit=torque_limit,
        initial=Initial(posture=posture, joints=joints), feet=feet, wall=wall, switch_time=switch_time,
        task_specs=task_specs,
        disturbances=Disturbances(pushes=tuple(pushes), noise=noise, inertia_scale=scale, payload=payload),
        controllers={k: dict(v) for k, v in controllers.items()}, hash=digest.hexdigest()[:16], raw=raw,
        time_limit=time_limit, contacts=contacts, contact_force_max=force_max,
        terrain=tuple(terrain), walk=walk, controller_tasks=controller_tasks,
    )
