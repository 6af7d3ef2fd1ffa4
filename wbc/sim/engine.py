"""The step engine: one physics step of a run, the same for ``wbc run``, ``wbc view`` and ``wbc timing``.

:meth:`StepEngine.step` advances a :class:`wbc.sim.runner.Run` by one MuJoCo step. On a control
step (every ``control_every`` steps) it first measures the plant (with the scenario's sensor
noise), updates the :class:`~wbc.model.RobotState` (one Pinocchio pass), the tasks and the
controller, records the plant's raw signals (:class:`wbc.sim.recorder.Recorder`) and checks for
failure; the torques are held in between. A failing controller, a non-finite or too fast state,
a fall, MuJoCo's bad-qacc warning and the run's wall-clock limit (:mod:`wbc.time_limit`) end the
run with a status and a reason; nothing raises but a signal to the command (:mod:`wbc.interrupts`).
The log's derived columns and the summary are computed after the run (:meth:`log`).
"""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np
import pandas as pd

from wbc import interrupts
from wbc.controller import check_command, declared_layout
from wbc.errors import WbcError
from wbc.model.bridge import as_slice
from wbc.sim.recorder import LogConstants, Recorder
from wbc.time_limit import RunTimeout

MAX_JOINT_SPEED = 100.0     # [rad/s] beyond this the run has diverged
MAX_BASE_DROP = 0.445       # base height loss that counts as a fall, as a fraction of the initial base height (0.10 m on HOAP-2)
MIN_BASE_UPRIGHT = math.cos(math.radians(45.0))
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)


def failure_reason(exc: BaseException) -> str:
    """One line for a result row: a WbcError's message, else ``Type: first line``."""
    text = str(exc).strip().splitlines()
    if isinstance(exc, WbcError):
        return text[0] if text else type(exc).__name__
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


class StepEngine:
    """Steps one :class:`wbc.sim.runner.Run`; ``status`` is "running" until the run ends or fails.

    After the run: ``status`` (one of :data:`wbc.sim.runner.STATUSES` but ``saturated``, which the
    summary decides), ``reason``, :attr:`t` (the time reached [s]) and :meth:`log`.
    """

    def __init__(self, run):
        self.run = run
        sc, plant, robot = run.scenario, run.plant, run.facts
        self.sc, self.m, self.d = sc, plant.model, plant.data
        d = self.d
        self.base = plant.base_body
        self.base_z0 = float(d.xpos[self.base][2])
        n_ctrl = int(math.ceil(sc.n_steps / sc.control_every))
        self.references = run.references        # the scenario's, never the tasks' (wbc.sim.references)
        self.recorder = Recorder(robot, n_ctrl + 1, LogConstants(
            mass=float(self.m.body_subtreemass[self.base]),
            hand_S=np.array(self.references.hand_S),
            foot0=d.site_xpos[plant.foot_sites].copy(),
            half_sizes=np.array([np.array(f.sole) / 2 for f in robot.description.feet]),
            mj_jv=plant.bridge.mj_jv, pin_jv=plant.bridge.pin_jv, n_sites=self.m.nsite,
            hand_sites=plant.hand_sites, foot_sites=plant.foot_sites,
            schedule=robot.schedule(sc)))
        self.step_index = 0
        self.row = 0
        self.tau = np.zeros(robot.nj)
        self.f_true = np.zeros((len(robot.hand_names), 3))
        self.status, self.reason = "running", ""
        self.layout = None                  # the controller's declared diagnostics, if any
        try:
            self.layout = declared_layout(run.controller)
        except ValueError as exc:
            self.status, self.reason = "controller_error", failure_reason(exc)
        if self.layout is not None:
            self.recorder.declare(self.layout)
        self._joint_dofs = as_slice(plant.bridge.mj_jv)
        self.on_control = None          # called with the step index after each passed control step
        # views of MjData's fixed arrays, made once (MuJoCo never moves them; efc_* it does)
        b = self.base
        self._subtree = (d.subtree_com[b], d.subtree_linvel[b], d.subtree_angmom[b])
        self._base_z, self._base_zz = d.xpos[b, 2:3], d.xmat[b, 8:9]
        self._badqacc = d.warning[_BADQACC]

    @property
    def t(self) -> float:
        """Time of the current step [s]."""
        return self.step_index * self.sc.dt

    def step(self) -> bool:
        """Advance one physics step (controlling, recording and checking first on control
        steps). False once the run has ended (then :attr:`status` says how)."""
        if self.status != "running":
            return False
        sc = self.sc
        step = self.step_index
        t = step * sc.dt
        if step % sc.control_every == 0:
            self._control(t)
            if self.status != "running":
                return False
        if step == sc.n_steps:
            self.status = "ok"
            return False
        self.run.plant.step(self.tau, t)
        self.step_index = step + 1
        if self._badqacc.number > 0:
            self.status, self.reason = "diverged", "MuJoCo reported a bad qacc"
            return False
        return True

    def run_to_end(self, progress=None) -> None:
        """Step until the run ends; ``progress(step)`` after every control step that passed its
        checks. The run's time limit (:class:`~wbc.time_limit.RunTimeout`) ends it as ``timeout``."""
        self.on_control = progress
        try:
            while self.step():
                pass
        except RunTimeout as exc:
            self.timed_out(exc)

    def timed_out(self, exc: RunTimeout) -> None:
        """End a running run with status ``timeout``."""
        if self.status == "running":
            self.status, self.reason = "timeout", f"{exc} (simulated time {self.t:.4g} s)"

    # -- one control step -----------------------------------------------------------------------
    def _control(self, t: float) -> None:
        run = self.run
        clock = time.perf_counter
        t0 = clock()
        q, v = run.measured_state()
        state = run.robot.update(q, v, t)
        t1 = clock()
        self.f_true, f_meas = run.measured_forces()
        try:
            tasks = run.tasks
            tasks.set_measured_forces(f_meas)
            tasks.update(t, state)
            t_tasks = clock()
            self.tau, diag = check_command(run.controller.compute(state, t), run.robot.nj, self.layout)
        except BaseException as exc:  # noqa: BLE001 - a failing controller is a result, never a crash
            if interrupts.requested() is not None:
                raise                       # the user stopped the command (wbc.interrupts)
            if isinstance(exc, RunTimeout):
                self.timed_out(exc)
            else:                           # SystemExit, KeyboardInterrupt, … of a controller too
                self.status, self.reason = "controller_error", failure_reason(exc)
            return
        t2 = clock()
        self.recorder.raw["time_tasks_us"][self.row] = (t_tasks - t1) * 1e6
        self._record(t, (t1 - t0) * 1e6, (t2 - t1) * 1e6, diag)
        self._check()
        if self.on_control is not None and self.status == "running":
            self.on_control(self.step_index)

    def _record(self, t: float, us_state: float, us_control: float, diag) -> None:
        """The plant's raw signals of this control step (plant truth) into the recorder's row:
        the :data:`wbc.sim.recorder.GATHERED` ones by one ``concatenate``, in that order."""
        m, d, plant = self.m, self.d, self.run.plant
        rec, row = self.recorder, self.row
        mujoco.mj_subtreeVel(m, d)
        ref = self.references
        ref.update(t)
        com, linvel, angmom = self._subtree
        np.concatenate([t, com, ref.com_des, linvel, angmom, d.site_xpos, ref.hand_pos_des,
                        self.f_true, ref.hand_force_des, d.site_xmat, self._base_z,
                        self.tau, d.qpos, d.qvel], axis=None, out=rec.gathered[row])
        raw = rec.raw
        plant.foot_constraint_terms(raw["foot_qfrc"][row], raw["foot_jac"][row])
        raw["time_state_us"][row] = us_state
        raw["time_control_us"][row] = us_control
        rec.add_diagnostics(row, diag)
        self.row = rec.n = row + 1

    def _check(self) -> None:
        """Failure checks on the state just recorded (non-finite, joint speed, fall)."""
        rec, row = self.recorder, self.row - 1
        if not np.isfinite(rec.plant_block[row]).all():          # τ, qpos, qvel of this step
            self.status, self.reason = "diverged", "non-finite state or torque"
        elif np.abs(rec.raw["qvel"][row, self._joint_dofs]).max() > MAX_JOINT_SPEED:
            self.status, self.reason = "diverged", f"joint speed above {MAX_JOINT_SPEED} rad/s"
        elif (self.base_z0 - self._base_z[0] > MAX_BASE_DROP * self.base_z0
              or self._base_zz[0] < MIN_BASE_UPRIGHT):
            self.status, self.reason = "fell", "base dropped or tilted beyond 45 deg"

    # -- after the run ---------------------------------------------------------------------------
    def log(self) -> pd.DataFrame:
        """The run log (columns :func:`wbc.sim.recorder.log_columns` + diagnostics), derived columns
        computed over the whole log at once."""
        return self.recorder.frame()

    def hand_forces(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """(hand point, commanded force, measured force) on the environment [m, N] per hand."""
        plant, ref = self.run.plant, self.references
        return [(self.d.site_xpos[plant.hand_sites[i]].copy(), ref.hand_force_des[i].copy(),
                 self.f_true[i]) for i in range(len(ref.hand_force_des))]
