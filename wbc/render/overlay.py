"""What a video frame shows beside the robot: a sky and a floor grid (textures added to the
plant's MjSpec, visual only), and per frame the CoM (sphere) with its ground projection (disc),
the support polygon (convex hull of the active soles, on the floor), the wall hand's reference
path (the whole line, thin, plus the current reference point) and, for a scenario whose contacts
change, every swing's reference sole path with the current reference of a foot in swing
(:class:`ContactMarks`: from the scenario's schedule and the plant's initial sole poses).

The textures change no dynamics: a replay only sets ``qpos`` and calls ``mj_kinematics``; body,
geom and site ids are those of the plant model, so the plant's index arrays stay valid.
"""

from __future__ import annotations

import mujoco
import numpy as np

SKY_RGB = ((0.52, 0.68, 0.88), (0.94, 0.96, 1.0))      # zenith, horizon
GRID_RGB = ((0.93, 0.93, 0.91), (0.84, 0.84, 0.82))     # checker colours of the floor
GRID_MARK_RGB = (0.55, 0.55, 0.55)
ROBOT_ALPHA = 0.55                                       # robot geoms see-through: markers inside show
GRID_CELL = 0.1                                          # [m] side of one floor square
COM_RGBA = np.array([1.0, 0.75, 0.0, 1.0], dtype=np.float32)          # CoM and its projection
SUPPORT_RGBA = np.array([0.1, 0.3, 0.9, 1.0], dtype=np.float32)       # support polygon
PATH_RGBA = np.array([0.85, 0.1, 0.75, 0.9], dtype=np.float32)        # hand reference line
SWING_RGBA = np.array([0.05, 0.6, 0.55, 0.9], dtype=np.float32)       # swing sole reference line
COM_RADIUS = 0.014                                       # [m]
PATH_SEGMENTS = 120                                      # the reference line as at most this many pieces


def decorated_model(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile ``spec`` with a gradient skybox and a checker grid material on the ``floor`` geom;
    the robot's geoms see-through (alpha ``ROBOT_ALPHA``) so the CoM and the hand reference show."""
    spec.add_texture(name="wbc_sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, rgb1=SKY_RGB[0], rgb2=SKY_RGB[1],
                     width=256, height=256)
    spec.add_texture(name="wbc_grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, rgb1=GRID_RGB[0], rgb2=GRID_RGB[1],
                     mark=mujoco.mjtMark.mjMARK_EDGE, markrgb=GRID_MARK_RGB, width=512, height=512)
    mat = spec.add_material(name="wbc_grid")
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "wbc_grid"
    mat.texuniform = True
    mat.texrepeat = [1.0 / (2 * GRID_CELL), 1.0 / (2 * GRID_CELL)]     # one checker texture = 2x2 cells
    mat.reflectance = 0.0
    mat.emission = 0.35                      # the headlight alone leaves a grazing floor dark grey
    try:
        floor = spec.geom("floor")
    except Exception:  # noqa: BLE001 - a model without a floor geom still renders, without grid
        floor = None
    if floor is not None:
        floor.material = "wbc_grid"
        floor.rgba = [1.0, 1.0, 1.0, 1.0]
    m = spec.compile()
    robot = m.geom_bodyid != 0
    m.geom_rgba[robot, 3] = np.minimum(m.geom_rgba[robot, 3], ROBOT_ALPHA)
    used = np.unique(m.geom_matid[robot & (m.geom_matid >= 0)])
    m.mat_rgba[used, 3] = np.minimum(m.mat_rgba[used, 3], ROBOT_ALPHA)
    return m


def _add(scene: mujoco.MjvScene, kind, size, pos, mat, rgba) -> mujoco.MjvGeom | None:
    if scene.ngeom >= scene.maxgeom:
        return None
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, kind, np.asarray(size, float), np.asarray(pos, float),
                        np.asarray(mat, float).ravel(), rgba)
    g.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1
    return g


def add_segment(scene: mujoco.MjvScene, a, b, width: float, rgba) -> None:
    """A line segment from ``a`` to ``b`` [m] (a capsule of radius ``width`` [m])."""
    g = _add(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3), rgba)
    if g is not None:
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, width, np.asarray(a, float), np.asarray(b, float))


def support_polygon(data: mujoco.MjData, foot_sites, soles, floor_z: float, active=None) -> np.ndarray:
    """(k, 3) corners, in order, of the convex hull of the rectangles of the active soles
    (``active``: a bool per foot, default all; ``soles`` = (length x, width y) [m] in each foot
    site's frame), on the plane z = ``floor_z``; (0, 3) without an active sole."""
    from scipy.spatial import ConvexHull

    corners = []
    for k, (sid, (lx, ly)) in enumerate(zip(foot_sites, soles)):
        if active is not None and not active[k]:
            continue
        R, p = data.site_xmat[sid].reshape(3, 3), data.site_xpos[sid]
        for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1)):
            corners.append(p + R @ np.array([sx * lx / 2, sy * ly / 2, 0.0]))
    if not corners:
        return np.zeros((0, 3))
    xy = np.array(corners)[:, :2]
    hull = xy[ConvexHull(xy).vertices]
    return np.column_stack([hull, np.full(len(hull), floor_z)])


def add_markers(scene: mujoco.MjvScene, com, polygon: np.ndarray, path: np.ndarray | None, target,
                floor_z: float | None = None) -> None:
    """CoM sphere + ground disc, support polygon outline, reference path and current reference;
    the disc on ``floor_z`` (default: the polygon's plane, else 0)."""
    if floor_z is None:
        floor_z = float(polygon[0, 2]) if len(polygon) else 0.0
    _add(scene, mujoco.mjtGeom.mjGEOM_SPHERE, [COM_RADIUS, 0, 0], com, np.eye(3), COM_RGBA)
    _add(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, [COM_RADIUS * 1.4, 0.0008, 0], [com[0], com[1], floor_z],
         np.eye(3), COM_RGBA)
    add_segment(scene, com, [com[0], com[1], floor_z], 0.0015, COM_RGBA)
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):
        add_segment(scene, a, b, 0.003, SUPPORT_RGBA)
    if path is not None and len(path) > 1:
        for a, b in zip(path[:-1], path[1:]):
            if np.linalg.norm(b - a) > 1e-6:
                add_segment(scene, a, b, 0.002, PATH_RGBA)
    if target is not None:
        _add(scene, mujoco.mjtGeom.mjGEOM_SPHERE, [0.006, 0, 0], target, np.eye(3), PATH_RGBA)


def reference_path(pos_des: np.ndarray) -> np.ndarray:
    """The reference positions [m] thinned to at most ``PATH_SEGMENTS`` + 1 points (first and last kept)."""
    n = len(pos_des)
    idx = np.unique(np.linspace(0, n - 1, min(n, PATH_SEGMENTS + 1)).round().astype(int))
    return pos_des[idx]


class ContactMarks:
    """The contact schedule of a scenario as a picture draws it: which soles are active at a
    time (their hull is the support polygon) and the swing soles' reference paths and current
    references. Made from ``scenario`` and the plant's sole sites ``foot_sites`` in ``data0``
    (the initial configuration, kinematics computed), never from a controller."""

    def __init__(self, scenario, foot_names, data0: mujoco.MjData, foot_sites):
        from wbc.scenario.contact_timeline import contact_schedule, phase_timeline, swing_paths

        self.n = len(foot_names)
        self.timeline = phase_timeline(getattr(scenario, "contacts", ()), foot_names, scenario.duration)
        self.schedule = None
        self.paths: dict[int, np.ndarray] = {}
        if getattr(scenario, "contacts", ()):
            pos0 = np.array([data0.site_xpos[s] for s in foot_sites])
            rot0 = np.array([data0.site_xmat[s].reshape(3, 3) for s in foot_sites])
            self.schedule = contact_schedule(scenario, foot_names, pos0, rot0)
            self.paths = swing_paths(self.schedule)

    def active(self, t: float) -> np.ndarray:
        """(n_feet,) bool: the soles in contact by the schedule at ``t`` (all without one)."""
        from wbc.scenario.contact_timeline import active_soles

        return active_soles(self.timeline, self.n, t)

    def references(self, t: float) -> dict[int, np.ndarray]:
        """Foot index → the swing sole's reference position [m] at ``t`` (feet in swing only)."""
        from wbc.scenario.contact_timeline import swing_references

        return {} if self.schedule is None else swing_references(self.schedule, t)

    def add(self, scene: mujoco.MjvScene, t: float) -> None:
        """Every swing's reference path (thin line) and the current swing references (spheres)."""
        for path in self.paths.values():
            for a, b in zip(path[:-1], path[1:]):
                if np.linalg.norm(b - a) > 1e-6:
                    add_segment(scene, a, b, 0.0015, SWING_RGBA)
        for p in self.references(t).values():
            _add(scene, mujoco.mjtGeom.mjGEOM_SPHERE, [0.006, 0, 0], p, np.eye(3), SWING_RGBA)
