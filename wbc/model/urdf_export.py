"""MJCF → URDF: the robot subtree of a compiled MuJoCo model written as a URDF (for URDF-only peers).

Everything comes from MuJoCo's compiler (``mujoco.MjModel``), never from the MJCF text: body
poses relative to the parent (``body_pos``, ``body_quat``), joint axes and anchors (``jnt_axis``,
``jnt_pos``), ranges, the inertial frames (``body_mass``, ``body_ipos``, ``body_iquat``,
principal ``body_inertia``) and the motors' torque bounds (``actuator_ctrlrange`` × gear).

Mapping (URDF joint axes pass through the child link origin, so a link frame is its body frame
moved to the joint anchor, unrotated):

* link ``b`` = body ``b``; its frame is the body frame translated by ``jnt_pos`` (0 without a joint);
* joint of body ``b`` (hinge → ``revolute``, slide → ``prismatic``, none → ``fixed``), named as
  in the MJCF, ``origin`` = pose of link ``b`` in link ``parent(b)``, ``axis`` = ``jnt_axis``;
* ``inertial``: centre of mass in the link frame, the inertia tensor rotated into link axes
  (``R diag(I) Rᵀ``, so ``rpy = 0``), numbers written with 17 significant digits;
* every site ``s`` of the subtree: a massless link ``s`` with a ``fixed`` joint ``s_fixed`` at the
  site pose (Pinocchio's URDF reader makes it a frame named ``s``).

The base body is the URDF root: a floating base is the reader's choice (Pinocchio's
``buildModelFromUrdf(path, JointModelFreeFlyer())``, placo's RobotWrapper). Bodies with more than
one joint, ball or free joints below the base are refused (one line naming the body).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from xml.sax.saxutils import quoteattr

import mujoco
import numpy as np
import pinocchio as pin

from wbc.errors import RobotDescriptionError

_JOINT_KIND = {int(mujoco.mjtJoint.mjJNT_HINGE): "revolute", int(mujoco.mjtJoint.mjJNT_SLIDE): "prismatic"}


def _f(x: float) -> str:
    return repr(float(x))


def _vec(v) -> str:
    return " ".join(_f(x) for x in v)


def _origin(R: np.ndarray, p: np.ndarray) -> str:
    return f'<origin xyz="{_vec(p)}" rpy="{_vec(pin.rpy.matrixToRpy(R))}"/>'


def _quat_mat(quat_wxyz: np.ndarray) -> np.ndarray:
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, quat_wxyz)
    return mat.reshape(3, 3)


def _subtree(m: mujoco.MjModel, root: int) -> list[int]:
    """Bodies of the subtree of ``root`` in depth-first order (parents before children)."""
    children: dict[int, list[int]] = {}
    for b in range(1, m.nbody):
        children.setdefault(int(m.body_parentid[b]), []).append(b)
    out, stack = [], [root]
    while stack:
        b = stack.pop()
        out.append(b)
        stack.extend(reversed(children.get(b, [])))
    return out


def _effort(m: mujoco.MjModel, jid: int) -> float:
    """Torque bound of the motor on joint ``jid`` [N·m]: |ctrlrange| × |gear| (0 if none)."""
    best = 0.0
    for a in range(m.nu):
        if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and m.actuator_trnid[a, 0] == jid:
            best = max(best, float(np.max(np.abs(m.actuator_ctrlrange[a])) * abs(m.actuator_gear[a, 0])))
    return best


def _moving_joint(m: mujoco.MjModel, b: int) -> str:
    """Name of the joint that moves body ``b`` (its own, else its nearest ancestor's)."""
    while m.body_jntnum[b] == 0 and b > 0:
        b = int(m.body_parentid[b])
    return m.joint(int(m.body_jntadr[b])).name if b > 0 else ""


def mjcf_to_urdf(m: mujoco.MjModel, base_body: str, name: str = "robot", source: str = "model",
                 velocity_limit: float = 100.0, inertia_scale: Mapping[str, float] | None = None) -> str:
    """URDF text of the subtree of ``base_body`` of the compiled model ``m`` (see module doc).

    ``velocity_limit`` [rad/s or m/s] fills URDF's required ``<limit velocity>`` (MJCF has none).
    ``inertia_scale`` maps joint names (or ``"*"``) to a factor on the mass and rotational inertia
    of the bodies that joint moves — the convention of :class:`wbc.model.Robot`.
    """
    scale = dict(inertia_scale or {})
    root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, base_body)
    if root <= 0:
        raise RobotDescriptionError(source, "base_body", "a body of the MJCF", base_body)
    bodies = _subtree(m, root)
    # anchor a_b of each link frame in its body frame (the joint position; 0 without a joint)
    anchor = {}
    joint_of = {}
    for b in bodies:
        n_j, adr = int(m.body_jntnum[b]), int(m.body_jntadr[b])
        if b == root:
            anchor[b] = np.zeros(3)
            continue
        if n_j > 1 or (n_j == 1 and int(m.jnt_type[adr]) not in _JOINT_KIND):
            raise RobotDescriptionError(source, f"body {m.body(b).name}",
                                        "at most one hinge or slide joint per body below the base",
                                        f"{n_j} joint(s)")
        joint_of[b] = adr if n_j == 1 else None
        anchor[b] = m.jnt_pos[adr].copy() if n_j == 1 else np.zeros(3)
    names = {m.body(b).name for b in bodies}
    lines = ['<?xml version="1.0"?>', f"<robot name={quoteattr(name)}>",
             f"  <!-- exported by wbc.model.urdf_export from the compiled MuJoCo {mujoco.__version__} model -->"]
    for b in bodies:
        a = anchor[b]
        k = scale.get(_moving_joint(m, b), scale.get("*", 1.0))
        R_i = _quat_mat(m.body_iquat[b])
        inertia = k * (R_i @ np.diag(m.body_inertia[b]) @ R_i.T)
        lines += [f"  <link name={quoteattr(m.body(b).name)}>", "    <inertial>",
                  f'      <origin xyz="{_vec(m.body_ipos[b] - a)}" rpy="0 0 0"/>',
                  f'      <mass value="{_f(k * m.body_mass[b])}"/>',
                  '      <inertia ixx="{}" ixy="{}" ixz="{}" iyy="{}" iyz="{}" izz="{}"/>'.format(
                      *(_f(inertia[i, j]) for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)))),
                  "    </inertial>", "  </link>"]
        if b != root:
            parent = int(m.body_parentid[b])
            R = _quat_mat(m.body_quat[b])
            p = m.body_pos[b] + R @ a - anchor[parent]     # link b origin in link parent
            jid = joint_of[b]
            if jid is None:
                lines.append(f"  <joint name={quoteattr(m.body(b).name + '_fixed')} type=\"fixed\">")
            else:
                lines.append(f"  <joint name={quoteattr(m.joint(jid).name)} type=\"{_JOINT_KIND[int(m.jnt_type[jid])]}\">")
            lines += [f"    <parent link={quoteattr(m.body(parent).name)}/>",
                      f"    <child link={quoteattr(m.body(b).name)}/>", f"    {_origin(R, p)}"]
            if jid is not None:
                lo, hi = (m.jnt_range[jid] if m.jnt_limited[jid] else (-1e10, 1e10))
                lines += [f'    <axis xyz="{_vec(m.jnt_axis[jid])}"/>',
                          (f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(_effort(m, jid))}" '
                           f'velocity="{_f(velocity_limit)}"/>')]
            lines.append("  </joint>")
    body_set = set(bodies)
    for s in range(m.nsite):
        b = int(m.site_bodyid[s])
        if b not in body_set:
            continue
        site = m.site(s).name
        if site in names:
            raise RobotDescriptionError(source, f"site {site}", "a site name that is no body name (URDF links "
                                        "are unique)", site)
        names.add(site)
        lines += [f"  <link name={quoteattr(site)}/>",
                  f"  <joint name={quoteattr(site + '_fixed')} type=\"fixed\">",
                  f"    <parent link={quoteattr(m.body(b).name)}/>", f"    <child link={quoteattr(site)}/>",
                  f"    {_origin(_quat_mat(m.site_quat[s]), m.site_pos[s] - anchor[b])}", "  </joint>"]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def export_urdf(mjcf: str | Path, base_body: str, out: str | Path, name: str = "robot") -> Path:
    """Compile ``mjcf`` with MuJoCo and write its URDF to ``out`` (returns the path)."""
    m = mujoco.MjModel.from_xml_path(str(mjcf))
    out = Path(out)
    out.write_text(mjcf_to_urdf(m, base_body, name, str(mjcf)))
    return out


def coordinate_maps(src: pin.Model, dst: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """Index arrays ``(iq, iv)`` with ``q_dst = q_src[iq]``, ``v_dst = v_src[iv]``: the free joint
    first (same convention in both), hinges matched by name (URDF readers order children by name,
    MJCF by file order)."""
    iq, iv = np.empty(dst.nq, dtype=int), np.empty(dst.nv, dtype=int)
    iq[:7], iv[:6] = np.arange(7), np.arange(6)
    for j in range(2, dst.njoints):
        k = src.getJointId(dst.names[j])
        if k >= src.njoints:
            raise RobotDescriptionError("urdf", "joints", "the same joint names in both models", dst.names[j])
        iq[dst.idx_qs[j]:dst.idx_qs[j] + dst.nqs[j]] = np.arange(src.idx_qs[k], src.idx_qs[k] + src.nqs[k])
        iv[dst.idx_vs[j]:dst.idx_vs[j] + dst.nvs[j]] = np.arange(src.idx_vs[k], src.idx_vs[k] + src.nvs[k])
    return iq, iv
