"""The MuJoCo plant of a scenario: the shared MJCF plus feet welds or floor contact, the wall,
torque limits; and the exact measurement of contact wrenches from MuJoCo's constraint forces.
"""

from __future__ import annotations

from functools import cached_property

import mujoco
import numpy as np

from wbc.errors import RobotDescriptionError
from wbc.model.bridge import Bridge, as_slice
from wbc.scenario.spec import Scenario


def _support_along(spec, desc, body: str, q0, robot, normal: np.ndarray) -> float:
    """max n·x over the corners (box) or bounding spheres (other types) of ``body``'s geoms at q0."""
    m = spec.compile()
    d = mujoco.MjData(m)
    d.qpos[:] = Bridge(m, robot.model, desc.free_joint, desc.source).q_to_mj(q0)
    mujoco.mj_kinematics(m, d)
    best = -np.inf
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    for g in np.nonzero(m.geom_bodyid == m.body(body).id)[0]:
        R, c = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g]
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            corners = c + (signs * m.geom_size[g]) @ R.T
            best = max(best, float(np.max(corners @ normal)))
        else:
            best = max(best, float(c @ normal + m.geom_rbound[g]))
    return best


def _rotation(rotvec) -> np.ndarray:
    """The rotation matrix of a rotation vector [rad] (MuJoCo's quaternion exponential)."""
    quat = np.zeros(4)
    rv = np.asarray(rotvec, dtype=float)
    angle = float(np.linalg.norm(rv))
    mujoco.mju_axisAngle2Quat(quat, rv / angle if angle else np.array([1.0, 0.0, 0.0]), angle)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, quat)
    return R.reshape(3, 3)


def weld_events(scenario, foot_names) -> tuple[tuple[float, int, bool], ...]:
    """(time, foot index, engage) of the schedule's weld switches, by time: a swing start
    releases the foot's weld, a load start re-engages it."""
    out = []
    for fp in scenario.contacts:
        i = list(foot_names).index(fp.foot)
        for ph in fp.phases:
            if ph.kind == "swing":
                out.append((ph.start, i, False))
            elif ph.kind == "load":
                out.append((ph.start, i, True))
    return tuple(sorted(out))


def _quat(R: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R).ravel())
    return quat


class Plant:
    """MuJoCo world for one scenario, started at the configuration ``q0`` (Pinocchio coords).

    Feet ``weld``: each sole site is welded to a world site at its initial pose (stiff
    ``solref``/``solimp`` from the scenario), floor contact off; with a contact schedule a foot's
    weld is released when its swing starts and re-engaged when its load phase starts, at the
    pose the sole has then (its anchor site moved there). Feet ``contact``: the soles
    touch the floor with Coulomb friction μ, and lift off and touch down by themselves.
    ``[[terrain]]`` boxes (a step, a slope) are world geoms with the floor's friction; a
    ``[disturbances.payload]`` is a point mass in the plant only. Wall ``spring``: a one-sided virtual spring along
    the wall normal acting at the hand point. Wall ``geom``: a box whose surface passes
    through the initial hand point (+ gap), in frictionless contact with the hand.
    """

    def __init__(self, scenario: Scenario, robot, q0: np.ndarray):
        self.scenario = scenario
        desc = robot.description
        spec = mujoco.MjSpec.from_file(str(desc.mjcf))
        spec.option.timestep = scenario.dt
        spec.option.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
        if scenario.torque_limit is not None:
            for act in spec.actuators:
                act.ctrlrange = [-scenario.torque_limit, scenario.torque_limit]
        s0 = robot.update(q0, np.zeros(robot.nv))
        size = float(s0.com[2])               # [m] CoM height at q0: the robot's length scale
        floors = [g for g in spec.worldbody.geoms if g.type == mujoco.mjtGeom.mjGEOM_PLANE]
        foot_bodies = {f.body for f in desc.feet}
        feet = scenario.feet
        if feet.mode == "weld":
            for g in floors:
                g.conaffinity = 0
            for i, f in enumerate(desc.feet):
                anchor = spec.worldbody.add_site(name=f"{f.site}_anchor", pos=s0.foot_pos[i],
                                                 quat=_quat(s0.foot_rot[i]))
                anchor.group = 4
                spec.add_equality(name=f"{f.site}_weld", type=mujoco.mjtEq.mjEQ_WELD,
                                  objtype=mujoco.mjtObj.mjOBJ_SITE, name1=f.site, name2=f"{f.site}_anchor",
                                  solref=list(feet.weld_solref), solimp=list(feet.weld_solimp))
        else:
            # MuJoCo's soft friction lets a loaded sole creep (mm per second under a 3 N push,
            # measured); the noslip post-solver removes that creep, as a real sole does not slide
            # below the Coulomb bound.
            spec.option.noslip_iterations = 10
            spec.option.cone = (mujoco.mjtCone.mjCONE_ELLIPTIC if feet.cone == "elliptic"
                                else mujoco.mjtCone.mjCONE_PYRAMIDAL)
            spec.option.impratio = feet.impratio
            if not floors:
                raise RobotDescriptionError(str(desc.mjcf), "worldbody", "a plane geom (the floor) for feet "
                                            "mode 'contact'", "none")
            for g in floors:
                g.friction = [feet.friction, 0.005, 0.0001]
            for geom in spec.geoms:             # every geom of a foot body touches the floor with μ
                if geom.parent.name in foot_bodies:
                    geom.friction = [feet.friction, 0.005, 0.0001]
        payload = scenario.disturbances.payload
        if payload is not None:                # a point mass in the plant only (a tiny sphere of inertia)
            carrier = next(b for b in spec.bodies if b.name == payload.body)
            r = 1e-3 * size
            carrier.add_body(name="payload", pos=list(payload.point), mass=payload.mass,
                             inertia=[0.4 * payload.mass * r * r] * 3)
        for k, box in enumerate(scenario.terrain):
            g = spec.worldbody.add_geom(name=f"terrain_{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(box.half_size),
                                        pos=list(box.center), quat=_quat(_rotation(box.rotation)),
                                        rgba=[0.55, 0.5, 0.45, 1.0])
            g.contype, g.conaffinity = 0, int(feet.mode != "weld")      # as the floor: the feet touch it
            g.friction = [feet.friction, 0.005, 0.0001]
        wall = scenario.wall
        i_hand = robot.hand_index(wall.hand)
        self.wall_normal = np.zeros(3)
        self.wall_normal[wall.axis] = wall.sign
        self.wall_point = s0.hand_pos[i_hand] + wall.gap * self.wall_normal
        if wall.kind == "geom":
            # A solid wall must touch the hand's geometry, not cut through it: its surface is
            # placed at the hand geoms' outermost point along the normal (+ gap) at q0.
            reach = _support_along(spec, desc, desc.hands[i_hand].body, q0, robot, self.wall_normal)
            self.wall_point = self.wall_point + (reach - self.wall_normal @ self.wall_point + wall.gap) * self.wall_normal
            half = 0.04 * size
            extent = np.full(3, 1.2 * size)
            extent[wall.axis] = half
            centre = self.wall_point + half * self.wall_normal
            spec.worldbody.add_geom(name="wall", type=mujoco.mjtGeom.mjGEOM_BOX, size=extent, pos=centre,
                                    contype=0, conaffinity=1, condim=1, rgba=[0.6, 0.7, 0.9, 0.4])
        elif wall.kind == "spring":
            extent = np.full(3, 0.6 * size)
            extent[wall.axis] = 0.008 * size
            spec.worldbody.add_geom(name="wall", type=mujoco.mjtGeom.mjGEOM_BOX, size=extent,
                                    pos=self.wall_point + extent[wall.axis] * self.wall_normal,
                                    contype=0, conaffinity=0, rgba=[0.6, 0.7, 0.9, 0.3])
        self.model = spec.compile()
        self.spec = spec                    # kept for visual-only variants (wbc.render.overlay)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.bridge = Bridge(m, robot.model, desc.free_joint, desc.source)
        self.hand_sites = np.array([m.site(h.site).id for h in desc.hands])
        self.hand_bodies = np.array([m.body(h.body).id for h in desc.hands])
        self.hand_geoms = [np.nonzero(m.geom_bodyid == b)[0] for b in self.hand_bodies]
        self.foot_sites = np.array([m.site(f.site).id for f in desc.feet])
        self.foot_bodies = [m.body(f.body).id for f in desc.feet]
        self.foot_geoms = [np.nonzero(m.geom_bodyid == b)[0] for b in self.foot_bodies]
        self.foot_eqs = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, f"{f.site}_weld") for f in desc.feet]
        self.foot_anchors = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{f.site}_anchor") for f in desc.feet]
        self.weld_events = weld_events(scenario, robot.foot_names) if feet.mode == "weld" else ()
        self._anchors0 = [(m.site_pos[a].copy(), m.site_quat[a].copy()) for a in self.foot_anchors if a >= 0]
        self.base_body = m.body(desc.base_body).id
        self.wall_hand = i_hand
        self.wall_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "wall") if wall.kind == "geom" else -1
        self.push_bodies = [m.body(p.body).id for p in scenario.disturbances.pushes]
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        self.reset(q0)

    def reset(self, q0: np.ndarray) -> None:
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[:] = self.bridge.q_to_mj(q0)
        for eq in self.foot_eqs:
            if eq >= 0:
                d.eq_active[eq] = 1
        for a, (pos, quat) in zip([a for a in self.foot_anchors if a >= 0], self.__dict__.get("_anchors0", ())):
            self.model.site_pos[a], self.model.site_quat[a] = pos, quat      # welds where they started
        mujoco.mj_forward(self.model, d)
        self.spring_force = np.zeros(3)
        self._next_event = 0

    # -- state -------------------------------------------------------------------------------
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) in Pinocchio coordinates."""
        d = self.data
        return self.bridge.q_to_pin(d.qpos), self.bridge.v_to_pin(d.qpos, d.qvel)

    # -- forces ------------------------------------------------------------------------------
    def wall_spring(self) -> np.ndarray:
        """Push of the hand on the spring wall [N] (world): ``k·pen + c·ṗen`` while pen > 0.

        Computed once per MuJoCo state (time, qpos, qvel): a control step measures it
        (:meth:`hand_forces`) and the following :meth:`step` applies the same value."""
        d = self.data
        key = (d.time, d.qpos.tobytes(), d.qvel.tobytes())   # measured, then applied: one step
        memo = self.__dict__.get("_spring_memo")
        if memo is not None and memo[0] == key:
            return memo[1].copy()
        w = self.scenario.wall
        sid = self.hand_sites[self.wall_hand]
        pen = float(self.wall_normal @ (d.site_xpos[sid] - self.wall_point))
        if pen <= 0.0:
            force = np.zeros(3)
        else:
            mujoco.mj_jacSite(self.model, d, self._jacp, None, sid)
            pen_rate = float(self.wall_normal @ (self._jacp @ d.qvel))
            magnitude = max(0.0, w.stiffness * pen + w.damping * pen_rate)
            force = magnitude * self.wall_normal
        self._spring_memo = (key, force)
        return force.copy()

    def apply_external(self, t: float) -> None:
        """Fill ``qfrc_applied`` with the spring-wall reaction and the scenario's pushes at time t."""
        d, m = self.data, self.model
        d.qfrc_applied[:] = 0.0
        if self.scenario.wall.kind == "spring":
            self.spring_force = self.wall_spring()
            if self.spring_force.any():
                sid = self.hand_sites[self.wall_hand]
                mujoco.mj_applyFT(m, d, -self.spring_force, np.zeros(3), d.site_xpos[sid].copy(),
                                  int(self.hand_bodies[self.wall_hand]), d.qfrc_applied)
        for push, body in zip(self.scenario.disturbances.pushes, self.push_bodies):
            if push.start <= t < push.start + push.duration:
                point = d.xpos[body] + d.xmat[body].reshape(3, 3) @ np.array(push.point)
                mujoco.mj_applyFT(m, d, np.array(push.force), np.zeros(3), point, body, d.qfrc_applied)

    def _constraint_qfrc(self, rows: np.ndarray) -> np.ndarray:
        """Σ efc_Jᵀ efc_force over the constraint rows ``rows`` (increasing row indices)."""
        d = self.data
        if not len(rows):
            return np.zeros(self.model.nv)
        J = d.efc_J.reshape(d.nefc, self.model.nv)[rows]
        return J.T @ d.efc_force[rows]

    @cached_property
    def _geom_owner(self) -> np.ndarray:
        """(ngeom) index of the foot owning each geom, -1 for none (contact rows per sole)."""
        owner = np.full(self.model.ngeom, -1)
        for i, geoms in enumerate(self.foot_geoms):
            owner[geoms] = i
        return owner

    @cached_property
    def _wall_hand_owner(self) -> np.ndarray:
        """(ngeom) 0 for the geoms of the wall hand, -1 for the others."""
        owner = np.full(self.model.ngeom, -1)
        owner[self.hand_geoms[self.wall_hand]] = 0
        return owner

    def _contact_rows_by_owner(self, owner: np.ndarray, count: int) -> list[np.ndarray]:
        """For each of ``count`` owners, the contact rows whose contact touches one of its geoms
        (``owner``: (ngeom) owner index or -1). MuJoCo orders the constraint rows equality,
        friction, limits, contacts: the contact rows are the last ``nefc − ne − nf − nl``."""
        d = self.data
        start = d.ne + d.nf + d.nl
        if start == d.nefc:
            return [np.zeros(0, dtype=int)] * count
        pair = owner[d.contact.geom[d.efc_id[start:]]]         # (rows, 2) owners of the geoms
        return [start + np.flatnonzero((pair[:, 0] == i) | (pair[:, 1] == i)) for i in range(count)]

    def _weld_rows(self) -> list[np.ndarray]:
        """The six equality rows of each sole weld: MuJoCo instantiates equality rows first, in
        model order, so they are the same every step (found once)."""
        rows = self.__dict__.get("_weld_rows_found")
        if rows is None:
            d = self.data
            is_eq = d.efc_type == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)
            rows = [np.flatnonzero(is_eq & (d.efc_id == eq)) for eq in self.foot_eqs]
            if any(len(r) != 6 for r in rows):        # before the first forward pass, or a released weld
                return rows
            rows = [as_slice(r) for r in rows]          # contiguous in practice: views, no gathers
            self._weld_rows_found = rows
        return rows

    def _point_force_from_qfrc(self, J: np.ndarray, qfrc: np.ndarray) -> np.ndarray:
        """Solve Jᵀ f = qfrc for the point force f of a 3-row site Jacobian J (full row rank),
        through the normal equations (J Jᵀ)⁻¹ J qfrc."""
        return np.linalg.solve(J @ J.T, J @ qfrc)

    def foot_constraint_terms(self, qfrc_out: np.ndarray, jac_out: np.ndarray) -> None:
        """The raw signals of the sole wrenches, written into ``qfrc_out`` (nf, 6) and
        ``jac_out`` (nf, 6, 6): per sole, the free-joint block of its rows' generalized constraint
        force Σ efc_Jᵀ efc_force and of its site Jacobian [linear; angular] (MuJoCo coordinates).
        The wrench w solves ``jac_outᵀ w = qfrc_out`` (:func:`sole_wrenches`, after the run).

        Weld rows are found once (the same every step; adjacent welds are one block, one
        product); contact rows are the contacts touching the sole's geoms at this step."""
        d, m = self.data, self.model
        nf = len(self.foot_sites)
        J = d.efc_J.reshape(d.nefc, m.nv) if d.nefc else None
        force = d.efc_force
        block = self._weld_block() if self.scenario.feet.mode == "weld" else None
        if block is not None:
            np.matmul(force[block].reshape(nf, 1, 6), J[block, :6].reshape(nf, 6, 6),
                      out=qfrc_out.reshape(nf, 1, 6))
        else:
            rows = (self._weld_rows() if self.scenario.feet.mode == "weld"
                    else self._contact_rows_by_owner(self._geom_owner, nf))
            for i, r in enumerate(rows):
                if isinstance(r, slice) or len(r):
                    np.matmul(force[r], J[r, :6], out=qfrc_out[i])
                else:
                    qfrc_out[i] = 0.0
        for sid, (jacp, jacr) in self._sole_jac_views:
            mujoco.mj_jacSite(m, d, jacp, jacr, sid)
        np.copyto(jac_out, self._sole_jacs[:, :, :6])

    @cached_property
    def _sole_jac_views(self) -> list[tuple[int, tuple[np.ndarray, np.ndarray]]]:
        """(site id, (linear, angular) rows of its buffer in :attr:`_sole_jacs`) per sole."""
        self._sole_jacs = np.zeros((len(self.foot_sites), 6, self.model.nv))
        return [(int(sid), (self._sole_jacs[i, :3], self._sole_jacs[i, 3:])) for i, sid in enumerate(self.foot_sites)]

    def _weld_block(self) -> slice | None:
        """The weld rows of all soles as one slice when they are adjacent, in sole order (the
        usual case), else None."""
        rows = self._weld_rows()
        if "_weld_rows_found" not in self.__dict__:
            return None
        if "_weld_block_found" not in self.__dict__:
            ok = all(isinstance(r, slice) for r in rows) and all(
                a.stop == b.start for a, b in zip(rows, rows[1:]))
            self._weld_block_found = slice(rows[0].start, rows[-1].stop) if ok else None
        return self._weld_block_found

    def hand_forces(self) -> np.ndarray:
        """Force each hand applies to the environment [N] (nh, 3), world axes (spring or contact)."""
        out = np.zeros((len(self.hand_sites), 3))
        if self.scenario.wall.kind == "spring":
            out[self.wall_hand] = self.wall_spring()
        elif self.scenario.wall.kind == "geom":
            i = self.wall_hand
            rows = self._contact_rows_by_owner(self._wall_hand_owner, 1)[0]
            pair = self.data.contact.geom[self.data.efc_id[rows]]
            rows = rows[(pair == self.wall_geom).any(axis=1)]
            qfrc = self._constraint_qfrc(rows)
            if qfrc.any():
                mujoco.mj_jacSite(self.model, self.data, self._jacp, None, int(self.hand_sites[i]))
                out[i] = -self._point_force_from_qfrc(self._jacp, qfrc)
        return out

    def hold(self, tau: np.ndarray) -> None:
        """Set the actuators to ``tau`` (Pinocchio joint order) and recompute the forward pass
        (constraint forces included) without advancing time."""
        self.bridge.tau_to_ctrl(tau, self.data.ctrl)
        mujoco.mj_forward(self.model, self.data)

    def switch_welds(self, t: float) -> None:
        """Apply the weld events due by ``t``: release a foot's weld at its swing start, re-engage
        it at its load start with the anchor moved to the sole's pose then; the weld rows are
        found again after a change."""
        ev = self.weld_events
        while self._next_event < len(ev) and ev[self._next_event][0] <= t + 1e-12:
            _, i, engage = ev[self._next_event]
            self._next_event += 1
            m, d = self.model, self.data
            if engage:
                sid, anchor = self.foot_sites[i], self.foot_anchors[i]
                m.site_pos[anchor] = d.site_xpos[sid]
                m.site_quat[anchor] = _quat(d.site_xmat[sid].reshape(3, 3))
            d.eq_active[self.foot_eqs[i]] = int(engage)
            for key in ("_weld_rows_found", "_weld_block_found"):
                self.__dict__.pop(key, None)

    def step(self, tau: np.ndarray, t: float) -> None:
        """Apply joint torques (Pinocchio joint order; MuJoCo clamps to ctrlrange) and step."""
        if self.weld_events:
            self.switch_welds(t)
        self.bridge.tau_to_ctrl(tau, self.data.ctrl)
        self.apply_external(t)
        mujoco.mj_step(self.model, self.data)


def sole_wrenches(qfrc: np.ndarray, jac: np.ndarray) -> np.ndarray:
    """Sole wrenches w (..., 6) from the free-joint blocks of :meth:`Plant.foot_constraint_terms`:
    ``jacᵀ w = qfrc`` (batched LAPACK ``gesv``, vectorised over a whole log); w = 0 where no
    constraint acts on the sole, NaN where the Jacobian block is singular (a diverged state: the
    run is recorded, not lost)."""
    qfrc = np.asarray(qfrc, dtype=float)
    out = np.zeros(qfrc.shape)
    loaded = qfrc.any(axis=-1)
    if loaded.any():
        A, b = np.swapaxes(jac[loaded], -1, -2), qfrc[loaded][..., None]
        try:
            out[loaded] = np.linalg.solve(A, b)[..., 0]
        except np.linalg.LinAlgError:
            w = np.full(b.shape[:-1], np.nan)
            for k in np.ndindex(A.shape[:-2]):
                try:
                    w[k] = np.linalg.solve(A[k], b[k])[:, 0]
                except np.linalg.LinAlgError:
                    pass
            out[loaded] = w
    return out
