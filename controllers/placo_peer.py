"""``placo``: Rhoban's placo ``DynamicsSolver`` (C++ QP task-space inverse dynamics) as a peer.

placo (PyPI ``placo``, the optional extra ``peers``) reads URDF only: at :meth:`reset` the
robot's MJCF is exported by :func:`wbc.model.urdf_export.mjcf_to_urdf` (with the controller's
``inertia_scale``) and loaded into a ``placo.RobotWrapper``; reset refuses to start unless
placo's mass matrix and generalized gravity equal the RobotState's at the initial state (1e-9).
Every step sets placo's state from the :class:`~wbc.model.RobotState` (``q``, ``v`` — same
floating-base convention, hinges matched by name), copies the shared tasks' references into
placo's tasks and returns the joint part of placo's ``τ`` (``τ = M q̈ + b − Σ Jᵀ f``, its
floating-base rows constrained to 0). What is built, from the shared :class:`~wbc.tasks.TaskSet`:

* **feet**: per sole site a frame task, priority ``hard``, target the planned sole pose of the
  contact task (the initial pose, then each planned touch-down), gains of the scenario's foot
  task; ``weld`` feet → ``add_fixed_contact`` (6-D bilateral); ``contact`` feet →
  ``add_planar_contact`` with the sole rectangle (``length``, ``width``) and μ;
* **a changing contact set** (the scenario's schedule): when ``tasks.structure_version`` changes,
  a foot that enters swing has its placo contact made inactive (placo drops its wrench: it is
  exactly 0) and its frame task turned ``soft`` with the swing task's weights and gains, its
  target the swing task's reference pose, velocity and acceleration (copied every step); a foot
  that touches down gets its contact back and its frame task ``hard`` on the planned pose.
  placo has no upper bound on a contact's normal force: the load ramp (``load`` 1 → 0 over
  unload, 0 → 1 over load) is given as a force cost ``weight_forces = load_weight ((1 − load) /
  max(load, 10⁻³))²`` on the ramping contact (0 in stance), which moves the normal force to the
  other feet as the load falls — a cost, not the bound ``load · contact_force_max`` (the
  excess is measured: ``normal_force_excess``). Measured on HOAP-2 standing (CoM between the
  soles): the unloading sole's normal force falls from 31 N at load 1 to 6.0 N at load 0.75 —
  as far as the other sole's CoP allows with the CoM between them — then 4.9 N at 0.05 and
  0.01 N at 0.001, the bound met at every load; the transfer is not in proportion to ``load``;
* **CoM**: ``add_com_task`` with the scenario's ``kp``/``kd`` and the task's desired CoM, velocity
  and acceleration (placo's ``ẍ_ref = ẍ_d + K_d(ẋ_d − ẋ) + K_p(x_d − x)`` is the task's
  ``acc_ref``). placo's dynamics solver has no centroidal-momentum task: the momentum (and trunk) tasks are unused;
* **hands, motion axes**: a position task masked to the axes with ``S_H = 0`` (world axes), with
  the hand task's gains and desired position/velocity/acceleration;
* **hands, force axes**: placo has no hybrid force axis on a free point (its contacts and
  ``TaskContact`` choose the force by the QP; ``ExternalWrenchContact`` is a known force, not a
  reference). The fair stand-in is an **admittance on the hand target**: a position task masked
  to the force axes with ``K_p = 0``, ``K_d = D`` (the task's force damping) and
  ``ẍ_d = (f_ref − f_meas) / m_a`` — a virtual mass ``m_a`` (``admittance_mass`` [kg]) pushed by
  the force error (``f_ref = f_des + K_Hf (f_des − f_meas)``, the task's ``force_ref``; forces
  are pushes on the environment, world axes). Against a wall of stiffness k the closed loop is
  ``m_a ẍ + m_a D ẋ + k x = f_ref``: zero steady force error, ω = √(k/m_a);
* **measured wall force**: ``add_external_wrench_contact(hand, "world")`` with ``w_ext = [−f_meas; 0]``
  (the force on the robot), for every hand;
* **posture**: ``add_joints_task`` towards the initial joint angles with the posture gains.

Torque limits of the plant (the controller context's, :func:`wbc.model.actuators.torque_limits`) and placo's joint limits
are on by default. A step whose solve raises (``QPError``) or returns ``success = false`` holds
the previous torques and is counted (``placo_failure_count``). Diagnostics: ``placo_solve_us``
(state set-up, ``update_kinematics`` and ``solve`` — placo's step), ``foot_wrench_ref`` (placo's
sole wrenches, rotated from its sole frame to world axes). placo's planar contact bounds the
friction by a pyramid ``|f_x|, |f_y| ≤ μ f_z`` and the CoP by the full sole rectangle.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wbc.controller import Command, log, parse_config, setting
from wbc.errors import ModelMismatchError
from wbc.model.urdf_export import coordinate_maps, mjcf_to_urdf

try:
    import placo
except ImportError as exc:      # the registry reports this line in `wbc list`; the others still load
    raise ImportError("placo is not installed (pip install -e '.[peers]' in a venv of its own: "
                      "placo 0.10.2 pins pin==3.8.0)") from exc

MODEL_TOL = 1e-9
_AXES = "xyz"


@dataclass(frozen=True)
class PlacoConfig:
    """Settings (``[controllers.placo]`` of a scenario). Task gains come from the scenario's tasks."""

    w_hand: float = setting(1e3, min=0.0, tune=log(10.0, 1e5))        # weight of the hand motion-axis tasks [1/(m/s²)²]
    w_force_axis: float = setting(1e3, min=0.0, tune=log(10.0, 1e5))  # weight of the admittance tasks on the force axes
    w_com: float = setting(1e3, min=0.0, tune=log(10.0, 1e5))         # weight of the CoM task [1/(m/s²)²]
    w_posture: float = setting(1e-1, min=0.0, tune=log(1e-3, 10.0))   # weight of the joints task [1/(rad/s²)²]
    torque_cost: float = setting(1e-3, min=0.0, tune=log(1e-5, 1e-1))  # placo's torque regularisation weight (its default) [1/(N·m)²]
    admittance_mass: float = setting(1.0, gt=0.0, tune=log(0.1, 10.0))  # m_a of the force-axis admittance [kg]
    torque_limits: bool = setting(True)     # placo's |τ| ≤ τ_max rows with the plant's limits
    joint_limits: bool = setting(True)      # placo's joint-limit rows
    load_weight: float = setting(1e-3, min=0.0)  # force cost of a ramping contact at load 1/2 [1/N²] (see above)


class PlacoController:
    name = "placo"
    version = "1"
    config_class = PlacoConfig
    # wbc tune: its own task gains ([controllers.placo.tasks], docs/tuning.md)
    tune_tasks = {"com.kp": log(20.0, 500.0), "com.kd": log(5.0, 80.0), "posture.kp": log(1.0, 100.0),
                  "posture.kd": log(1.0, 40.0), "hands.*.kp": log(100.0, 2000.0), "hands.*.kd": log(10.0, 150.0)}

    def reset(self, context, tasks, config) -> None:
        self.config = c = parse_config(PlacoConfig, config, f"controllers.{self.name}", context.source)
        robot = context.robot
        self.robot, self.tasks, self.q0 = robot, tasks, context.q0
        self.diagnostics_layout = {"placo_solve_us": 0, "placo_failure_count": 0,
                                   "foot_wrench_ref": 6 * len(robot.foot_names)}
        self.changes = any(f"{t.name}_swing" in tasks for t in tasks.of_kind("contact"))
        if self.changes:
            self.diagnostics_layout["normal_force_excess"] = 0
        self.force_max = float(getattr(tasks, "contact_force_max", np.inf))
        desc = robot.description
        mj = context.mj_model
        urdf = mjcf_to_urdf(mj, desc.base_body, desc.name, desc.source, inertia_scale=robot.inertia_scale)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / f"{desc.name}.urdf"
            path.write_text(urdf)
            self.wrapper = placo.RobotWrapper(str(path), 0)
        self.iq, self.iv = coordinate_maps(robot.model, self.wrapper.model)
        self._check_model()
        solver = self.solver = placo.DynamicsSolver(self.wrapper)
        solver.dt = context.period
        solver.torque_cost = c.torque_cost
        solver.enable_joint_limits(c.joint_limits)
        if c.torque_limits:
            for name, limit in zip(robot.joint_names, context.torque_limits):
                if np.isfinite(limit):
                    solver.set_torque_limit(name, float(limit))
            solver.enable_torque_limits(True)
        self.contacts = []
        for spec, foot in zip(desc.feet, tasks.of_kind("contact")):
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = foot.rot0, foot.pos0
            task = solver.add_frame_task(spec.site, T)
            task.configure(spec.site, "hard", 1.0, 1.0)
            for sub in (task.position(), task.orientation()):
                sub.kp, sub.kd = foot.spec.kp, foot.spec.kd
            if foot.mode == "weld":
                contact = solver.add_fixed_contact(task)
            else:
                contact = solver.add_planar_contact(task)
                contact.length, contact.width = 2.0 * foot.half_size
                contact.mu = foot.mu
            self.contacts.append((task, contact))
        self.feet = tasks.of_kind("contact")
        self.swinging = [False] * len(self.feet)
        self.version = tasks.structure_version
        if self.changes:
            self._follow_membership()
        com = tasks["com"]
        self.com_task = solver.add_com_task(com.com0.copy())
        self.com_task.configure("com", "soft", c.w_com)
        self.com_task.kp, self.com_task.kd = com.spec.kp, com.spec.kd
        self.hand_tasks = []
        for spec, hand in zip(desc.hands, tasks.of_kind("hand")):
            motion = "".join(a for a, s in zip(_AXES, hand.S) if s == 0)
            force = "".join(a for a, s in zip(_AXES, hand.S) if s == 1)
            t_motion = t_force = None
            if motion:
                t_motion = solver.add_position_task(spec.site, hand.pos0.copy())
                t_motion.configure(f"{spec.name}_motion", "soft", c.w_hand)
                t_motion.mask.set_axises(motion, "world")
                t_motion.kp, t_motion.kd = hand.spec.kp, hand.spec.kd
            if force:
                t_force = solver.add_position_task(spec.site, hand.pos0.copy())
                t_force.configure(f"{spec.name}_admittance", "soft", c.w_force_axis)
                t_force.mask.set_axises(force, "world")
                t_force.kp, t_force.kd = 0.0, hand.spec.force_damping
            wrench = solver.add_external_wrench_contact(spec.site, "world")
            self.hand_tasks.append((t_motion, t_force, wrench))
        self.posture = solver.add_joints_task()
        self.posture.configure("posture", "soft", c.w_posture)
        posture = tasks["posture"]
        self.posture.kp, self.posture.kd = posture.spec.kp, posture.spec.kd
        self.posture.set_joints({n: float(a) for n, a in zip(robot.joint_names, posture.theta0)})
        self.tau = np.zeros(robot.nj)
        self._tau_full = np.zeros(robot.nv)
        self.wrenches = np.full(6 * len(self.contacts), np.nan)

    def _check_model(self) -> None:
        """placo's M and g equal ours at the initial configuration (else refuse to start)."""
        robot, w = self.robot, self.wrapper
        q = self.q0
        v = np.random.default_rng(0).normal(scale=0.1, size=robot.nv)
        s = robot.update(q, v)
        w.state.q, w.state.qd = q[self.iq], v[self.iv]
        w.update_kinematics()
        err = max(np.max(np.abs(w.mass_matrix() - s.M[np.ix_(self.iv, self.iv)])),
                  np.max(np.abs(w.generalized_gravity() - s.g[self.iv])))
        if not err <= MODEL_TOL:
            raise ModelMismatchError(f"{robot.description.source}: placo's URDF model differs from the "
                                     f"controller's by {err:.3g} in M or g (tolerance {MODEL_TOL:g})")

    def _follow_membership(self) -> None:
        """Contacts and foot tasks of the current membership: a foot in swing has its contact
        inactive and its frame task soft on the swing reference; the others are held (hard) at
        the contact task's planned pose."""
        tasks = self.tasks
        self.version = tasks.structure_version
        for k, (foot, (task, contact)) in enumerate(zip(self.feet, self.contacts)):
            site = self.robot.description.feet[foot.index].site
            swing = foot.phase == "swing"
            if swing:
                st = tasks[f"{foot.name}_swing"]
                task.configure(site, "soft", float(st.weight[0]), float(st.weight[3]))
                for sub in (task.position(), task.orientation()):
                    sub.kp, sub.kd = st.spec.kp, st.spec.kd
            else:
                task.configure(site, "hard", 1.0, 1.0)
                for sub in (task.position(), task.orientation()):
                    sub.kp, sub.kd = foot.spec.kp, foot.spec.kd
                task.position().target_world = foot.pos0.copy()
                task.position().dtarget_world = np.zeros(3)
                task.position().ddtarget_world = np.zeros(3)
                task.orientation().R_world_frame = foot.rot0.copy()
                task.orientation().omega_world = np.zeros(3)
                task.orientation().domega_world = np.zeros(3)
            contact.active = not swing
            self.swinging[k] = swing

    def set_contacts(self) -> None:
        """The membership (again when ``tasks.structure_version`` changed), the swing references
        and the load ramp's force costs of this step."""
        if self.tasks.structure_version != self.version:
            self._follow_membership()
        c = self.config
        for k, (foot, (task, contact)) in enumerate(zip(self.feet, self.contacts)):
            if self.swinging[k]:
                st = self.tasks[f"{foot.name}_swing"]
                task.position().target_world = st.pos_des
                task.position().dtarget_world = st.vel_des[:3]
                task.position().ddtarget_world = st.acc_des[:3]
                task.orientation().R_world_frame = st.rot_des
                task.orientation().omega_world = st.vel_des[3:]
                task.orientation().domega_world = st.acc_des[3:]
            else:
                load = foot.load
                contact.weight_forces = 0.0 if load >= 1.0 else c.load_weight * ((1.0 - load) / max(load, 1e-3)) ** 2

    def set_targets(self) -> None:
        """Copy the shared tasks' references (updated for this step) into placo's tasks."""
        tasks = self.tasks
        if self.changes:
            self.set_contacts()
        com = tasks["com"]
        self.com_task.target_world = com.com_des
        self.com_task.dtarget_world = com.com_vel_des
        self.com_task.ddtarget_world = com.com_acc_des
        for hand, (t_motion, t_force, wrench) in zip(tasks.of_kind("hand"), self.hand_tasks):
            if t_motion is not None:
                t_motion.target_world = hand.pos_des
                t_motion.dtarget_world = hand.vel_des
                t_motion.ddtarget_world = hand.acc_des
            if t_force is not None:
                t_force.target_world = hand.position
                t_force.dtarget_world = np.zeros(3)
                t_force.ddtarget_world = hand.S * (hand.force_ref - hand.force_measured) / self.config.admittance_mass
            wrench.w_ext = np.concatenate([-hand.force_measured, np.zeros(3)])

    def step(self, state):
        """placo's step: state set-up, kinematics and solve; returns placo's result (or None)."""
        w = self.wrapper
        w.state.q = state.q[self.iq]
        w.state.qd = state.v[self.iv]
        w.update_kinematics()
        try:
            result = self.solver.solve(False)
        except RuntimeError:
            return None
        return result if result.success else None

    def compute(self, state, t: float) -> Command:
        self.set_targets()
        t0 = time.perf_counter()
        result = self.step(state)
        solve_us = (time.perf_counter() - t0) * 1e6
        failed = result is None
        if not failed:
            self._tau_full[self.iv] = result.tau
            self.tau = self._tau_full[6:].copy()
            # placo's Contact6D wrench is in the sole frame (LOCAL); ours are world axes at the sole
            self.wrenches = np.concatenate([np.zeros(6) if self.swinging[k] else
                                            np.kron(np.eye(2), R) @ np.asarray(c.wrench)
                                            for k, (R, (_, c)) in enumerate(zip(state.foot_rot, self.contacts))])
        diag = {"placo_solve_us": solve_us, "placo_failure_count": float(failed),
                "foot_wrench_ref": self.wrenches}
        if self.changes:
            diag["normal_force_excess"] = max((
                float(state.foot_rot[f.index][:, 2] @ self.wrenches[6 * f.index:6 * f.index + 3]) - f.load * self.force_max
                for f in self.feet if not self.swinging[f.index]), default=-np.inf)
        return Command(tau=self.tau, diagnostics=diag)
