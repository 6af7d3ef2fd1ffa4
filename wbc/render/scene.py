"""What a picture of a run shows, shared by ``wbc video`` (offscreen) and ``wbc view`` (window).

- :func:`frame_camera`: a fixed free camera that frames the robot and the wall, looking along
  the wall plane from the side of the wall hand, turned 20° towards the wall.
- :func:`add_arrow`: a force drawn as an arrow into an ``MjvScene`` (user geoms), from the hand
  point along the force ON THE ENVIRONMENT, ``ARROW_M_PER_N`` metres per newton;
  :func:`add_hand_forces` draws the commanded (red) and measured (green, parallel, offset so
  the two never hide each other) forces of one hand.

The wall itself is a geom of the plant model (:class:`wbc.sim.plant.Plant` adds a translucent box
for both wall kinds, non-colliding for ``spring``), so it is drawn like any other geom.
Importing this module needs no OpenGL.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

ARROW_M_PER_N = 0.05           # [m/N] arrow length per newton of hand force (default; see arrow_style)
ARROW_WIDTH = 0.005            # [m] shaft radius of an arrow (default)
MEASURED_OFFSET = 0.016        # [m] the measured-force arrow is drawn this far below the commanded one
# Scaled to the robot (arrow_style): the robot's weight m·g would draw as ARROW_WEIGHT_LENGTHS CoM
# heights h, the shaft radius is ARROW_WIDTH_H·h, the offset MEASURED_OFFSET_H·h (HOAP-2: h = 0.255 m,
# 6.34 kg -> the defaults above). A force scaled with the weight then draws the same relative length.
ARROW_WEIGHT_LENGTHS = 12.2
ARROW_WIDTH_H = 0.0196
MEASURED_OFFSET_H = 0.063
MIN_ARROW_FORCE = 1e-3         # [N] smaller forces are not drawn
COMMANDED_RGBA = np.array([0.90, 0.10, 0.10, 1.0], dtype=np.float32)   # commanded force (red)
MEASURED_RGBA = np.array([0.10, 0.70, 0.20, 1.0], dtype=np.float32)     # measured force (green)
AZIMUTH_TURN = 20.0            # [deg] camera turned from the wall plane towards the wall normal
ELEVATION = -15.0              # [deg] camera looks slightly down


def robot_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the geoms on a body other than the world (the robot)."""
    return np.nonzero(model.geom_bodyid != 0)[0]


def frame_camera(model: mujoco.MjModel, data: mujoco.MjData, wall_normal, wall_hand_pos,
                 base_pos, aspect: float = 4 / 3) -> mujoco.MjvCamera:
    """A free camera framing the robot's geoms and the ``wall`` geom (if any) at ``data``'s pose.

    The framed set is the bounding box of the robot geoms' bounding spheres and the wall box;
    the camera distance fits the box's bounding sphere in the vertical field of view
    (``model.vis.global_.fovy``) and, for ``aspect`` < 1, in the horizontal one.
    """
    ids = robot_geoms(model)
    r = model.geom_rbound[ids][:, None]
    lo = (data.geom_xpos[ids] - r).min(axis=0)
    hi = (data.geom_xpos[ids] + r).max(axis=0)
    wall = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "wall")
    if wall >= 0:
        half = model.geom_size[wall]
        lo = np.minimum(lo, data.geom_xpos[wall] - half)
        hi = np.maximum(hi, data.geom_xpos[wall] + half)
    centre = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    half_fov = math.radians(model.vis.global_.fovy) / 2
    if aspect < 1:
        half_fov = math.atan(math.tan(half_fov) * aspect)
    n = np.asarray(wall_normal, dtype=float)[:2]
    if np.linalg.norm(n) < 1e-9:                   # wall normal vertical: look along x
        n = np.array([1.0, 0.0])
    n = n / np.linalg.norm(n)
    perp = np.array([-n[1], n[0]])
    side = 1.0 if perp @ (np.asarray(wall_hand_pos)[:2] - np.asarray(base_pos)[:2]) >= 0 else -1.0
    turn = math.radians(AZIMUTH_TURN)
    eye_dir = math.cos(turn) * side * perp + math.sin(turn) * n    # from the centre to the camera
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = centre
    cam.distance = radius / math.sin(half_fov)
    cam.azimuth = math.degrees(math.atan2(-eye_dir[1], -eye_dir[0]))
    cam.elevation = ELEVATION
    return cam


def arrow_style(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[float, float, float]:
    """(m per N, shaft radius [m], measured-arrow offset [m]) for this robot: from its mass and
    CoM height above the floor at ``data`` (after a forward pass)."""
    mass = float(model.body_subtreemass[0])
    h = float(data.subtree_com[0][2])
    if not (mass > 0 and h > 0):
        return ARROW_M_PER_N, ARROW_WIDTH, MEASURED_OFFSET
    return ARROW_WEIGHT_LENGTHS * h / (mass * 9.81), ARROW_WIDTH_H * h, MEASURED_OFFSET_H * h


def add_arrow(scene: mujoco.MjvScene, start, force, rgba, scale: float = ARROW_M_PER_N,
              width: float = ARROW_WIDTH) -> bool:
    """Append an arrow from ``start`` [m] along ``force`` [N] × ``scale`` [m/N] to ``scene``.

    Returns False (nothing drawn) when the force is below ``MIN_ARROW_FORCE`` or the scene has
    no free geom slot.
    """
    force = np.asarray(force, dtype=float)
    if not np.all(np.isfinite(force)) or np.linalg.norm(force) < MIN_ARROW_FORCE:
        return False
    if scene.ngeom >= scene.maxgeom:
        return False
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                        np.asarray(rgba, dtype=np.float32))
    start = np.asarray(start, dtype=float)
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, width, start, start + scale * force)
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1
    return True


def add_hand_forces(scene: mujoco.MjvScene, hand_pos, commanded, measured,
                    style: tuple[float, float, float] = (ARROW_M_PER_N, ARROW_WIDTH, MEASURED_OFFSET)) -> None:
    """Commanded (red, from the hand point) and measured (green, the style's offset lower — or
    sideways along y when the force is vertical) hand forces on the environment [N];
    ``style`` = :func:`arrow_style`."""
    scale, width, off = style
    hand_pos = np.asarray(hand_pos, dtype=float)
    if measured is not None:
        offset = np.array([0.0, 0.0, -off])
        f = np.asarray(measured, dtype=float)
        if np.linalg.norm(f) > 0 and abs(f[2]) > 0.7 * np.linalg.norm(f):
            offset = np.array([0.0, -off, 0.0])
        add_arrow(scene, hand_pos + offset, f, MEASURED_RGBA, scale, width)
    if commanded is not None:
        add_arrow(scene, hand_pos, commanded, COMMANDED_RGBA, scale, width)
