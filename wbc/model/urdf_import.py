"""URDF -> MJCF + robot description, with MuJoCo's own compiler (``mujoco.MjSpec``).

``convert_urdf(urdf, config)`` loads the URDF with ``MjSpec.from_file`` and edits the spec:

* ``fusestatic`` off: fixed links stay bodies (Pinocchio's MJCF reader keeps them as frames;
  with fusing on MuJoCo emits ``<frame>`` elements that Pinocchio drops);
* a free joint ``root`` on the root link, placed at the origin (the robot description's
  postures put the soles on the floor);
* one torque motor per hinge/slide joint, ``ctrlrange`` = ± the URDF effort limit (a joint
  without one is refused);
* URDF joint damping and friction dropped (set to 0), armature 0: the MJCF is then the exact
  model of both MuJoCo and Pinocchio, whose M and nle know neither;
* collision geometry as primitives only: every mesh geom becomes the box MuJoCo fits to the
  mesh's axis-aligned bounding box (``fitaabb``), so the written MJCF needs no mesh file;
  visual-only geoms are dropped; robot geoms collide with the world only unless
  ``self_collision``;
* sites for the hands (body + offset) and soles (centre of the lowest face of the foot's
  collision geometry at the neutral pose, axes world-aligned there), a floor plane.

The compiled model is then checked against Pinocchio's (mass, M, nle, site frames) at random
states; any difference beyond ``TOL`` is refused with one line naming it.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from wbc.errors import RobotDescriptionError
from wbc.model.base_frame import anchor_free_joint
from wbc.model.bridge import Bridge
from wbc.model.description import load_description
from wbc.model.robot import Robot
from wbc.textfile import load_toml

TOL = 1e-9                 # relative agreement required of Pinocchio and MuJoCo on import
CONVERSION_NOTE = ("Converted with MuJoCo's compiler (wbc.model.urdf_import): URDF joint damping, friction and "
                   "armature set to 0 (not in Pinocchio's M/nle); collision meshes replaced by fitted boxes; "
                   "motors = URDF effort limits.")
FLOOR_SIZE = 5.0           # [m] half size of the floor plane


@dataclass
class ImportConfig:
    """What a URDF does not say: names of the hands and feet, limbs, postures."""

    name: str
    source: str                                    # the config file (for error messages)
    hands: dict[str, dict] = field(default_factory=dict)    # name -> {body, offset}
    feet: dict[str, dict] = field(default_factory=dict)     # name -> {body, sole?, offset?}
    limbs: dict[str, list[str]] = field(default_factory=dict)
    postures: dict[str, dict[str, float]] = field(default_factory=dict)
    self_collision: bool = False
    header: str = ""                               # provenance lines for the MJCF comment


def load_import_config(path: Path | str, name: str | None = None) -> ImportConfig:
    """Read an import config TOML: ``[hands.<n>] body, offset``, ``[feet.<n>] body (, sole, offset)``,
    ``[limbs]``, ``[postures.<n>]``, ``self_collision``, ``header``."""
    source = str(path)
    data = load_toml(path, RobotDescriptionError, source)
    allowed = ("name", "hands", "feet", "limbs", "postures", "self_collision", "header")
    for k in data:
        if k not in allowed:
            raise RobotDescriptionError.unknown_key(source, k, k, allowed)
    for group in ("hands", "feet"):
        if not data.get(group):
            raise RobotDescriptionError(source, group, "a table of <name> = {body = ...}", missing=True)
        if not isinstance(data[group], dict):
            raise RobotDescriptionError(source, group, "a table of <name> = {body = ...}", data[group])
        for n, t in data[group].items():
            if not isinstance(t, dict) or not isinstance(t.get("body"), str):
                raise RobotDescriptionError(source, f"{group}.{n}.body", "a link name of the URDF", t)
            allowed = ("body", "offset") + (("sole",) if group == "feet" else ())
            for k in t:
                if k not in allowed:
                    raise RobotDescriptionError(source, f"{group}.{n}.{k}", f"a known key ({', '.join(allowed)})",
                                                "unknown key")
            for key, size in (("offset", 3), ("sole", 2)):
                if key in t and not _numbers(t[key], size):
                    raise RobotDescriptionError(source, f"{group}.{n}.{key}", f"a list of {size} finite numbers [m]",
                                                t[key])
    limbs = data.get("limbs", {})
    if not isinstance(limbs, dict):
        raise RobotDescriptionError(source, "limbs", "a table of <limb> = [joint names]", limbs)
    for k, v in limbs.items():
        if not isinstance(v, list) or not all(isinstance(j, str) for j in v):
            raise RobotDescriptionError(source, f"limbs.{k}", "a list of joint names", v)
    postures = data.get("postures", {})
    if not isinstance(postures, dict):
        raise RobotDescriptionError(source, "postures", "a table of [postures.<name>] tables", postures)
    for p, joints in postures.items():
        if not isinstance(joints, dict):
            raise RobotDescriptionError(source, f"postures.{p}", "a table of <joint> = angle [rad]", joints)
        for j, a in joints.items():
            if not _numbers([a], 1):
                raise RobotDescriptionError(source, f"postures.{p}.{j}", "a finite joint angle [rad]", a)
    for key, kind in (("self_collision", bool), ("header", str), ("name", str)):
        if key in data and not isinstance(data[key], kind):
            raise RobotDescriptionError(source, key, "true or false" if kind is bool else "a string", data[key])
    return ImportConfig(name=name or data.get("name") or Path(path).stem, source=source,
                        hands=data["hands"], feet=data["feet"], limbs=data.get("limbs", {}),
                        postures=data.get("postures", {}), self_collision=bool(data.get("self_collision")),
                        header=data.get("header", ""))


def _numbers(value, n: int) -> bool:
    """``value`` is a list of ``n`` finite numbers (not bools)."""
    if not isinstance(value, list) or len(value) != n:
        return False
    try:
        return all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in value)
    except OverflowError:                           # a TOML integer beyond float range
        return False


# -- meshes -----------------------------------------------------------------------------------
def _resolve_mesh(file: str, urdf: Path) -> str:
    """``package://PKG/rest``: ``rest`` under the nearest ancestor folder of the URDF named PKG
    (or containing ``rest``); a plain path is relative to the URDF's folder."""
    if not file.startswith("package://"):
        p = Path(file)
        return str(p if p.is_absolute() else urdf.parent / p)
    pkg, _, rest = file[len("package://"):].partition("/")
    for d in urdf.resolve().parents:
        if d.name == pkg and (d / rest).exists():
            return str(d / rest)
        if (d / pkg / rest).exists():
            return str(d / pkg / rest)
        if (d / rest).exists():
            return str(d / rest)
    raise RobotDescriptionError(str(urdf), "mesh", "a mesh file found beside the URDF", file)


def _replace_meshes_by_boxes(spec: mujoco.MjSpec, urdf: Path) -> None:
    """Every mesh geom -> the box MuJoCo fits to the mesh's bounding box; meshes removed."""
    mesh_geoms = [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH]
    if not mesh_geoms:
        return
    for mesh in spec.meshes:
        mesh.file = _resolve_mesh(mesh.file, urdf)
    spec.compiler.fitaabb = True
    for g in mesh_geoms:
        g.type = mujoco.mjtGeom.mjGEOM_BOX
    m = spec.compile()
    for g in mesh_geoms:
        k = m.geom(g.name).id if g.name else None
        if k is None:
            raise RobotDescriptionError(str(urdf), "geom", "named geoms", "an unnamed mesh geom")
        g.meshname = ""
        g.size = m.geom_size[k].copy()
        g.pos = m.geom_pos[k].copy()
        g.quat = m.geom_quat[k].copy()
    for mesh in list(spec.meshes):
        spec.delete(mesh)


# -- the import -------------------------------------------------------------------------------
def _effort_limits(spec: mujoco.MjSpec, urdf: Path) -> dict[str, float]:
    out = {}
    for j in spec.joints:
        if j.type == mujoco.mjtJoint.mjJNT_FREE:
            continue
        lo, hi = j.actfrcrange
        if not hi > 0 or not lo < 0:
            raise RobotDescriptionError(str(urdf), f"joint {j.name}: limit.effort",
                                        "a positive effort limit [N m] for every actuated joint", float(hi))
        out[j.name] = float(min(-lo, hi))
    return out


def _name_geoms(spec: mujoco.MjSpec) -> None:
    count: dict[str, int] = {}
    for g in spec.geoms:
        if not g.name:
            body = g.parent.name
            count[body] = count.get(body, -1) + 1
            g.name = f"{body}_geom{count[body]}"


def _neutral(spec: mujoco.MjSpec):
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    return m, d


def _support_points(m, d, body: int) -> np.ndarray:
    """World points bounding the collision geoms of ``body`` (box corners, sphere/capsule bottoms)."""
    pts = []
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    for g in np.nonzero((m.geom_bodyid == body) & (m.geom_contype > 0))[0]:
        R, c = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g]
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            pts.extend(c + (signs * m.geom_size[g]) @ R.T)
        elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
            pts.append(c - [0, 0, m.geom_size[g][0]])
        else:
            pts.append(c - [0, 0, m.geom_rbound[g]])
    return np.array(pts)


def _moving_ancestor(m, b: int) -> int:
    """``b`` or its nearest ancestor with a joint: sites go there, since Pinocchio's MJCF reader
    misplaces a site of a jointless (fixed) body nested under other fixed bodies (measured: 53 mm
    on Talos' gripper bases)."""
    while b > 0 and m.body_jntnum[b] == 0:
        b = int(m.body_parentid[b])
    return b


def _add_site(spec, m, d, b: int, name: str, pos_world, R_world, rgba) -> None:
    a = _moving_ancestor(m, b)
    Ra = d.xmat[a].reshape(3, 3)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (Ra.T @ R_world).ravel())
    spec.body(m.body(a).name).add_site(name=name, pos=Ra.T @ (pos_world - d.xpos[a]), quat=quat,
                                       size=[0.01] * 3, group=3, rgba=rgba)


def _add_sites(spec: mujoco.MjSpec, cfg: ImportConfig) -> dict[str, list[float]]:
    """Hand sites at body + offset (body axes); sole sites at the centre of the lowest face of the
    foot geometry at the neutral pose, world-aligned there. Returns the sole sizes [m]."""
    m, d = _neutral(spec)
    soles = {}
    for n, t in cfg.hands.items():
        _body(spec, t["body"], cfg.source, f"hands.{n}.body")
        b = m.body(t["body"]).id
        R = d.xmat[b].reshape(3, 3)
        _add_site(spec, m, d, b, f"{n}_site", d.xpos[b] + R @ np.array(t.get("offset", [0, 0, 0]), float), R,
                  [1, 0.2, 0.2, 1])
    for n, t in cfg.feet.items():
        _body(spec, t["body"], cfg.source, f"feet.{n}.body")
        b = m.body(t["body"]).id
        pts = _support_points(m, d, b)
        if not len(pts):
            raise RobotDescriptionError(cfg.source, f"feet.{n}.body", "a link with collision geometry", t["body"])
        low = pts[pts[:, 2] < pts[:, 2].min() + 1e-3]
        lo, hi = low[:, :2].min(axis=0), low[:, :2].max(axis=0)
        centre = np.array([*(lo + hi) / 2, pts[:, 2].min()]) + np.array(t.get("offset", [0, 0, 0]), float)
        _add_site(spec, m, d, b, f"{n}_sole", centre, np.eye(3), [0.2, 0.2, 1, 1])
        soles[n] = [float(x) for x in t.get("sole", hi - lo)]
        if min(soles[n]) <= 0:
            raise RobotDescriptionError(cfg.source, f"feet.{n}.sole", "two positive lengths [m]", soles[n])
    return soles


def _body(spec, name: str, source: str, key: str):
    body = spec.body(name)
    if body is None:
        raise RobotDescriptionError(source, key, "a link of the URDF", name)
    return body


def build_spec(urdf: Path | str, cfg: ImportConfig) -> tuple[mujoco.MjSpec, dict[str, list[float]]]:
    """The edited MjSpec of ``urdf`` (see the module docstring) and the sole sizes."""
    urdf = Path(urdf)
    try:
        spec = mujoco.MjSpec.from_file(str(urdf))
    except Exception as exc:  # noqa: BLE001 - MuJoCo's parser error, as one line
        raise RobotDescriptionError(str(urdf), "<file>", "a URDF MuJoCo can read", str(exc).splitlines()[0]) from None
    for j in spec.joints:
        if j.type == mujoco.mjtJoint.mjJNT_FREE:
            raise RobotDescriptionError(str(urdf), f"joint {j.name}", "revolute, continuous, prismatic or fixed "
                                        "joints (the free joint at the root is added by the import)", "floating")
    spec.modelname = cfg.name
    spec.compiler.fusestatic = False
    spec.compiler.discardvisual = False
    spec.compiler.autolimits = True
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    efforts = _effort_limits(spec, urdf)
    for g in [g for g in spec.geoms if g.contype == 0 and g.conaffinity == 0]:
        spec.delete(g)                                      # visual-only geoms
    _name_geoms(spec)
    _replace_meshes_by_boxes(spec, urdf)
    for g in spec.geoms:
        g.contype, g.conaffinity = 1, (1 if cfg.self_collision else 0)
        g.condim = 3
        g.friction = [0.8, 0.005, 0.0001]
        g.rgba = [0.75, 0.75, 0.8, 1]
    root = spec.worldbody.first_body()
    root.pos, root.quat = [0, 0, 0], [1, 0, 0, 0]
    root.add_freejoint(name="root")
    for j in spec.joints:
        if j.type == mujoco.mjtJoint.mjJNT_FREE:
            continue
        j.damping = np.zeros_like(np.atleast_1d(j.damping)) if np.ndim(j.damping) else 0.0
        j.frictionloss, j.armature = 0.0, 0.0
        act = spec.add_actuator(name=j.name, target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gainprm[0] = 1.0
        act.ctrlrange = [-efforts[j.name], efforts[j.name]]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[FLOOR_SIZE, FLOOR_SIZE, 0.05],
                            contype=0, conaffinity=1, condim=3, rgba=[0.85, 0.85, 0.85, 1])
    soles = _add_sites(spec, cfg)
    return spec, soles


def check_agreement(xml_path: Path | str, rng_seed: int = 0, n: int = 5) -> None:
    """Refuse (one line) an MJCF whose Pinocchio model differs from MuJoCo's: total mass, M and
    nle at ``n`` random states (through :class:`~wbc.model.bridge.Bridge`), site positions."""
    src = str(xml_path)
    m = mujoco.MjModel.from_xml_path(src)
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    try:
        model = pin.buildModelFromMJCF(src)
    except ValueError as exc:         # Pinocchio's parser: the last line is the message
        raise RobotDescriptionError(src, "<file>", "an MJCF Pinocchio can read",
                                    str(exc).strip().splitlines()[-1]) from None
    anchor_free_joint(model, m.body(int(m.jnt_bodyid[m.joint("root").id])).name)   # base_frame.py
    data = model.createData()
    bridge = Bridge(m, model, "root", src, check_neutral=False)    # the checks below name what differs
    mass_mj, mass_pin = float(m.body_subtreemass[0]), float(pin.computeTotalMass(model))
    if abs(mass_mj - mass_pin) > TOL * mass_mj:
        raise RobotDescriptionError(src, "mass", f"Pinocchio's total mass = MuJoCo's ({mass_mj:.9g} kg)", mass_pin)
    rng = np.random.default_rng(rng_seed)
    d = mujoco.MjData(m)
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    for _ in range(n):
        q = pin.neutral(model)
        q[:3] = rng.normal(size=3)
        q[3:7] = pin.Quaternion(pin.SE3.Random().rotation).coeffs()
        q[7:] = rng.uniform(np.maximum(lo, -3), np.minimum(hi, 3))
        v = rng.normal(size=model.nv)
        d.qpos[:], d.qvel[:] = bridge.q_to_mj(q), bridge.v_to_mj(q, v)
        mujoco.mj_forward(m, d)
        # M_pin = Tᵀ M_mj T and nle_pin = Tᵀ (M_mj Ṫ v + bias_mj), with v_mj = T v_pin (bridge.py)
        M_mj = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M_mj)
        T = np.zeros((m.nv, model.nv))
        for k in range(model.nv):
            e = np.zeros(model.nv)
            e[k] = 1.0
            T[:, k] = bridge.v_to_mj(q, e)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        nle_mj = bridge.force_to_pin(d.qpos, M_mj @ bridge.a_to_mj(q, v, np.zeros(model.nv)) + d.qfrc_bias)
        for what, pin_x, mj_x in (("M", M, T.T @ M_mj @ T), ("nle", pin.nonLinearEffects(model, data, q, v), nle_mj)):
            err = np.max(np.abs(pin_x - mj_x)) / max(1.0, np.max(np.abs(mj_x)))
            if err > TOL:
                raise RobotDescriptionError(src, what, f"Pinocchio's {what} = MuJoCo's (relative {TOL:g})",
                                            f"relative difference {err:.2e}")
        pin.framesForwardKinematics(model, data, q)
        for s in range(m.nsite):
            name = m.site(s).name
            fid = model.getFrameId(name, pin.FrameType.OP_FRAME)
            dx = np.max(np.abs(data.oMf[fid].translation - d.site_xpos[s]))
            if dx > 1e-9:
                raise RobotDescriptionError(src, f"site {name}", "the same frame in Pinocchio and MuJoCo",
                                            f"{dx:.2e} m apart")


def description_toml(cfg: ImportConfig, mjcf_name: str, base_body: str, soles: dict, header: str) -> str:
    """The robot description TOML (format of ``models/hoap2.toml``) for the imported model."""
    lines = [f"# {line}" for line in header.splitlines()]
    lines += [f'name = "{cfg.name}"', f'mjcf = "{mjcf_name}"', f'base_body = "{base_body}"', 'free_joint = "root"', ""]
    for n, t in cfg.hands.items():
        lines += [f"[hands.{n}]", f'site = "{n}_site"', f'body = "{t["body"]}"']
    lines.append("")
    for n, t in cfg.feet.items():
        lines += [f"[feet.{n}]", f'site = "{n}_sole"', f'body = "{t["body"]}"',
                  f"sole = [{soles[n][0]:.4f}, {soles[n][1]:.4f}]"]
    lines += ["", "[limbs]"]
    lines += [f"{k} = [{', '.join(repr(j).replace(chr(39), chr(34)) for j in v)}]" for k, v in cfg.limbs.items()]
    for p, joints in cfg.postures.items():
        lines += ["", f"[postures.{p}]"] + [f"{j} = {float(a)!r}" for j, a in joints.items()]
    return "\n".join(lines) + "\n"


def convert_urdf(urdf: Path | str, cfg: ImportConfig, header: str = "") -> dict[str, str]:
    """``{"<name>.xml": MJCF, "<name>.toml": robot description}`` from ``urdf``, checked (Pinocchio
    and MuJoCo agree, every posture and limb names joints of the robot) before they are returned."""
    try:
        spec, soles = build_spec(urdf, cfg)
    except ValueError as exc:           # MuJoCo's compiler (bad inertia, unreadable mesh, ...)
        raise RobotDescriptionError(str(urdf), "<file>", "a URDF MuJoCo compiles",
                                    "; ".join(ln.strip() for ln in str(exc).splitlines() if ln.strip())) from None
    xml = spec.to_xml()
    header = "\n".join(filter(None, [header, cfg.header.strip(), CONVERSION_NOTE]))
    comment = "<!--\n" + "\n".join(f"  {ln}" for ln in header.splitlines()) + "\n-->\n" if header else ""
    base_body = spec.worldbody.first_body().name
    toml = description_toml(cfg, f"{cfg.name}.xml", base_body, soles, header)
    hinges = [j.name for j in spec.joints if j.type != mujoco.mjtJoint.mjJNT_FREE]
    named = [(f"postures.{p}.{j}", j) for p, joints in cfg.postures.items() for j in joints]
    named += [(f"limbs.{limb}", j) for limb, joints in cfg.limbs.items() for j in joints]
    for key, j in named:                            # the config's file named, not a temporary copy
        if j not in hinges:
            raise RobotDescriptionError(cfg.source, key, f"a joint name ({', '.join(hinges)})", j)
    with tempfile.TemporaryDirectory() as tmp:      # check before anything is written
        (Path(tmp) / f"{cfg.name}.xml").write_text(comment + xml)
        (Path(tmp) / f"{cfg.name}.toml").write_text(toml)
        check_agreement(Path(tmp) / f"{cfg.name}.xml")
        Robot(load_description(Path(tmp) / f"{cfg.name}.toml"))
    return {f"{cfg.name}.xml": comment + xml, f"{cfg.name}.toml": toml}


# -- provenance -------------------------------------------------------------------------------
ERD = "example-robot-data"


def example_robot_data_dir() -> Path | None:
    """``…/cmeel.prefix/share/example-robot-data/robots`` of the installed package, or None
    (``import example_robot_data`` needs optional dependencies: the files are found by path)."""
    from importlib import metadata

    try:
        dist = metadata.distribution(ERD)
    except metadata.PackageNotFoundError:
        return None
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    return path if path.is_dir() else None


def provenance(urdf: Path | str) -> str:
    """One line naming the source file (and the package version, for example-robot-data's)."""
    import hashlib
    from importlib import metadata

    urdf = Path(urdf).resolve()
    digest = hashlib.sha256(urdf.read_bytes()).hexdigest()[:16]
    root = example_robot_data_dir()
    if root is not None and root.resolve() in urdf.parents:
        rel = urdf.relative_to(root.resolve())
        return f"Source: {ERD} {metadata.version(ERD)} (BSD-3-Clause), robots/{rel} (sha256 {digest})."
    return f"Source: {urdf.name} (sha256 {digest})."
