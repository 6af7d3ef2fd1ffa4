"""A humanoid the controllers were not tuned for, built with ``mujoco.MjSpec``: the shape of
MuJoCo's classic ``humanoid.xml`` (capsule limbs, density 1000, motors with gear 40–120 and
``ctrlrange ±1``, 21 hinges: abdomen z/y/x, per leg hip x/z/y, knee, ankle y/x, per arm two
shoulders and an elbow), converted as a user would: one hinge per body (a multi-joint body
becomes a chain of small bodies, 0.05 kg each), every joint at its body's origin, the inertias
MuJoCo computes from the geoms written out explicitly (Pinocchio reads them), no joint
stiffness or damping.

    python -m tests.capsule_humanoid DIR     # writes DIR/humanoid.xml and DIR/humanoid.toml
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import mujoco
import numpy as np

LINK_MASS = 0.05                   # [kg] a body added to split a multi-joint body
LINK_INERTIA = 1e-5                # [kg m²] its principal moments


def _deg(a: float) -> float:
    return math.radians(a)


def _capsule(body, name: str, a, b, r: float) -> None:
    body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[*a, *b], size=[r, 0, 0])


def _chain(parent, name: str, pos, joints):
    """Bodies ``name_<joint>`` … ``name``, one hinge each (``joints``: (joint, axis, range [deg]));
    the last body is returned (it takes the geoms)."""
    body = parent
    for i, (joint, axis, rng) in enumerate(joints):
        last = i == len(joints) - 1
        body = body.add_body(name=name if last else f"{name}_{joint}", pos=pos if i == 0 else [0, 0, 0])
        body.add_joint(name=joint, type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis,
                       range=[_deg(rng[0]), _deg(rng[1])])
        if not last:
            body.explicitinertial = True
            body.mass, body.inertia = LINK_MASS, [LINK_INERTIA] * 3
    return body


def build_spec() -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.modelname = "humanoid"
    spec.compiler.degree = False
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.05], contype=0,
                            conaffinity=1, condim=3)
    torso = spec.worldbody.add_body(name="torso", pos=[0, 0, 1.282])
    torso.add_freejoint(name="root")
    _capsule(torso, "torso", [0, -0.07, 0], [0, 0.07, 0], 0.07)
    _capsule(torso, "waist_upper", [-0.01, -0.06, -0.12], [-0.01, 0.06, -0.12], 0.06)
    torso.add_geom(name="head", type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=[0, 0, 0.19], size=[0.09, 0, 0])
    waist = _chain(torso, "waist_lower", [-0.01, 0, -0.26],
                   [("abdomen_z", [0, 0, 1], (-45, 45)), ("abdomen_y", [0, 1, 0], (-75, 30))])
    _capsule(waist, "waist_lower", [0, -0.06, 0], [0, 0.06, 0], 0.06)
    pelvis = _chain(waist, "pelvis", [0, 0, -0.165], [("abdomen_x", [1, 0, 0], (-35, 35))])
    _capsule(pelvis, "butt", [-0.02, -0.07, 0], [-0.02, 0.07, 0], 0.09)
    for side, s in (("right", -1), ("left", 1)):
        thigh = _chain(pelvis, f"thigh_{side}", [0, 0.1 * s, -0.04],
                       [(f"hip_x_{side}", [1, 0, 0], (-25, 5) if s < 0 else (-5, 25)),
                        (f"hip_z_{side}", [0, 0, 1], (-60, 35) if s < 0 else (-35, 60)),
                        (f"hip_y_{side}", [0, 1, 0], (-110, 20))])
        _capsule(thigh, f"thigh_{side}", [0, 0, 0], [0, -0.01 * s, -0.34], 0.06)
        shin = _chain(thigh, f"shin_{side}", [0, -0.01 * s, -0.403], [(f"knee_{side}", [0, -1, 0], (-160, 2))])
        _capsule(shin, f"shin_{side}", [0, 0, 0], [0, 0, -0.3], 0.049)
        foot = _chain(shin, f"foot_{side}", [0, 0, -0.39],
                      [(f"ankle_y_{side}", [0, 1, 0], (-50, 50)), (f"ankle_x_{side}", [1, 0, 0], (-50, 50))])
        _capsule(foot, f"foot1_{side}", [-0.07, -0.02, 0], [0.14, -0.02, 0], 0.027)
        _capsule(foot, f"foot2_{side}", [-0.07, 0.02, 0], [0.14, 0.02, 0], 0.027)
        foot.add_site(name=f"{side}_sole", pos=[0.035, 0, -0.027], size=[0.01, 0, 0])
        arm = _chain(torso, f"upper_arm_{side}", [0, 0.17 * s, 0.06],
                     [(f"shoulder1_{side}", [2, -s, 1], (-85, 60)), (f"shoulder2_{side}", [0, s, 1], (-85, 60))])
        _capsule(arm, f"upper_arm_{side}", [0, 0, 0], [0.16, 0.16 * s, -0.16], 0.04)
        lower = _chain(arm, f"lower_arm_{side}", [0.18, 0.18 * s, -0.18], [(f"elbow_{side}", [0, s, 1], (-90, 50))])
        _capsule(lower, f"lower_arm_{side}", [0.01, -0.01 * s, 0.01], [0.17, -0.17 * s, 0.17], 0.031)
        lower.add_geom(name=f"hand_{side}", type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=[0.18, -0.18 * s, 0.18],
                       size=[0.04, 0, 0])
        lower.add_site(name=f"{side}_hand", pos=[0.18, -0.18 * s, 0.18], size=[0.01, 0, 0])
    gears = {"abdomen": 40, "hip_x": 40, "hip_z": 40, "hip_y": 120, "knee": 80, "ankle": 40, "shoulder": 40,
             "elbow": 40}
    for j in spec.joints:
        if j.type != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        gear = next(g for k, g in gears.items() if j.name.startswith(k))
        act = spec.add_actuator(name=j.name, target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gear[0], act.gainprm[0] = gear, 1.0
        act.ctrlrange, act.ctrllimited = [-1, 1], mujoco.mjtLimited.mjLIMITED_TRUE
    for g in spec.geoms:
        if g.name != "floor":
            g.contype, g.conaffinity = 1, 0
    return _explicit_inertias(spec)


def _explicit_inertias(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """Each body's mass, CoM and principal inertia as MuJoCo computes them from its geoms
    (density 1000), written into the spec (``inertiafromgeom`` off): the file then says them."""
    m = spec.compile()
    for b in spec.bodies[1:]:
        k = m.body(b.name).id
        b.explicitinertial = True
        b.mass, b.ipos, b.iquat = float(m.body_mass[k]), m.body_ipos[k].copy(), m.body_iquat[k].copy()
        b.inertia = m.body_inertia[k].copy()
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    return spec


LIMBS = {
    "right_leg": ["hip_x_right", "hip_z_right", "hip_y_right", "knee_right", "ankle_y_right", "ankle_x_right"],
    "left_leg": ["hip_x_left", "hip_z_left", "hip_y_left", "knee_left", "ankle_y_left", "ankle_x_left"],
    "right_arm": ["shoulder1_right", "shoulder2_right", "elbow_right"],
    "left_arm": ["shoulder1_left", "shoulder2_left", "elbow_left"],
}
# knees bent 0.4 rad, soles level (hip_y + knee about +y + ankle_y = 0); the arms' zero pose
# puts the hands 0.36 m ahead of the shoulders
BENT = {f"{j}_{side}": a for side in ("right", "left")
        for j, a in (("hip_y", -0.2), ("knee", -0.4), ("ankle_y", -0.2))}


def description(mjcf_name: str) -> str:
    lines = ['name = "humanoid"', f'mjcf = "{mjcf_name}"', 'base_body = "torso"', 'free_joint = "root"', ""]
    for side in ("right", "left"):
        lines += [f"[hands.{side}_hand]", f'site = "{side}_hand"', f'body = "lower_arm_{side}"']
    for side in ("right", "left"):
        lines += [f"[feet.{side}_foot]", f'site = "{side}_sole"', f'body = "foot_{side}"', "sole = [0.21, 0.08]"]
    lines += ["", "[limbs]"] + [f"{k} = [{', '.join(repr(j).replace(chr(39), chr(34)) for j in v)}]"
                                for k, v in LIMBS.items()]
    for posture in ("home", "wall-reach"):
        lines += ["", f"[postures.{posture}]"] + [f"{j} = {a!r}" for j, a in BENT.items()]
    return "\n".join(lines) + "\n"


def write(dest: Path | str) -> Path:
    """Write ``dest/humanoid.xml`` and ``dest/humanoid.toml``; return the TOML's path."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    (dest / "humanoid.xml").write_text(build_spec().to_xml())
    (dest / "humanoid.toml").write_text(description("humanoid.xml"))
    return dest / "humanoid.toml"


def gears(mjcf: Path | str) -> np.ndarray:
    m = mujoco.MjModel.from_xml_path(str(mjcf))
    return m.actuator_gear[:, 0].copy()


if __name__ == "__main__":
    print(write(sys.argv[1]))
