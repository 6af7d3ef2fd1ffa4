"""Run one controller on one scenario in MuJoCo, log every step, write the results folder.

Per control step: plant state → (noise) → RobotState (one Pinocchio pass)
→ measured hand forces → tasks.update → controller.compute → torques → MuJoCo steps.
A failing run (NaN, divergence, fall, controller exception) is recorded with its time and
reason; it never raises. Bad input (scenario, controller name, controller config) raises a
:class:`~wbc.errors.WbcError` before the run starts.
"""

from __future__ import annotations

import math
import os
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import pandas as pd
import pinocchio as pin

import wbc
from wbc import controller as registry
from wbc import outputs, results_io
from wbc.code_identity import code_hash
from wbc.metrics import foot_support, summarize
from wbc.model import Robot
from wbc.model.statics import static_foot_split
from wbc.plant import Plant
from wbc.recorder import Recorder
from wbc.scenario import Scenario, load_scenario
from wbc.tasks import TaskSet

MAX_JOINT_SPEED = 100.0     # [rad/s] beyond this the run has diverged
MAX_BASE_DROP = 0.445       # base height loss that counts as a fall, as a fraction of the initial base height (0.10 m on HOAP-2)
MIN_BASE_UPRIGHT = math.cos(math.radians(45.0))
STATUSES = ("ok", "saturated", "diverged", "fell", "controller_error")   # documented in README.md


@dataclass
class RunResult:
    scenario: str
    controller: str
    status: str                         # one of STATUSES
    t_end: float
    reason: str
    log: pd.DataFrame
    summary: dict
    metadata: dict = field(default_factory=dict)
    scenario_raw: dict | None = None    # the scenario as a dict, robot embedded (written as scenario.json)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


class Run:
    """Everything one run needs, built and validated before the first step."""

    def __init__(self, scenario: Scenario, controller_name: str):
        self.scenario = scenario
        self.controller_name = controller_name
        self.plant_robot = Robot(scenario.robot)                       # truth (metrics, initial pose)
        self.robot = (Robot(scenario.robot, scenario.disturbances.inertia_scale)
                      if scenario.disturbances.inertia_scale else self.plant_robot)
        self.q0 = self.plant_robot.configuration(scenario.initial.joints)
        self.plant = Plant(scenario, self.plant_robot, self.q0)
        # The robot was standing before t = 0: the plant's t = 0 forces (what the controller
        # measures first) are those under the static torques, not under zero torque.
        truth0 = self.plant_robot.update(self.q0, np.zeros(self.plant_robot.nv), 0.0)
        self.plant.hold(static_foot_split(truth0, truth0.foot_jac.reshape(-1, truth0.foot_jac.shape[-1]))[0])
        self.controller = registry.create(controller_name)
        state0 = self.robot.update(self.q0, np.zeros(self.robot.nv), 0.0)
        self.tasks = TaskSet(scenario, self.robot, state0)
        self.controller.reset(registry.ControllerContext.of(scenario, self.robot, self.q0), self.tasks,
                              scenario.controller_config(controller_name))
        noise = scenario.disturbances.noise
        self.rng = np.random.default_rng(noise.seed) if noise else None

    # -- one step helpers --------------------------------------------------------------------
    def measured_state(self):
        q, v = self.plant.state()
        noise = self.scenario.disturbances.noise
        if noise is not None:
            q = q.copy()
            q[7:] += self.rng.normal(scale=noise.q_std, size=self.robot.nj) if noise.q_std else 0.0
            v = v + (self.rng.normal(scale=noise.v_std, size=v.shape) if noise.v_std else 0.0)
        return q, v

    def measured_forces(self) -> tuple[np.ndarray, np.ndarray]:
        true = self.plant.hand_forces()
        noise = self.scenario.disturbances.noise
        if noise is not None and noise.force_std:
            return true, true + self.rng.normal(scale=noise.force_std, size=true.shape)
        return true, true

    def execute(self, progress=None) -> RunResult:
        """Step the scenario to its end (or to a failure) and return the result (BLAS single-threaded)."""
        with wbc.single_threaded_blas():
            return self._execute(progress)

    def _execute(self, progress=None) -> RunResult:
        sc, plant, robot, tasks = self.scenario, self.plant, self.robot, self.tasks
        m, d = plant.model, plant.data
        n_ctrl = int(math.ceil(sc.n_steps / sc.control_every))
        rec = Recorder(robot, n_ctrl + 1)
        foot0 = d.site_xpos[plant.foot_sites].copy()
        base_z0 = float(d.xpos[plant.base_body][2])
        base = plant.base_body
        mass = float(m.body_subtreemass[base])
        nf = len(robot.foot_names)
        sl = {name: rec.slice(name, n) for name, n in (
            ("com_x", 3), ("com_des_x", 3), ("com_err_x", 3), ("p_x", 3), ("l_x", 3))}
        hand_sl = [rec.slice(f"{h}.pos_x", 18) for h in robot.hand_names]
        foot_sl = [rec.slice(f"{f}.drift_x", 11) for f in robot.foot_names]
        dq_sl = rec.slice(f"dq.{robot.joint_names[0]}", robot.nj)
        tau_sl = rec.slice(f"tau.{robot.joint_names[0]}", robot.nj)
        qpos_sl = rec.slice("qpos_0", m.nq)
        i_t, i_bz = rec.index["t"], rec.index["base_z"]
        i_ts, i_tc = rec.index["time_state_us"], rec.index["time_control_us"]
        half_sizes = [np.array(f.sole) / 2 for f in robot.description.feet]
        com_task, hand_tasks = tasks["com"], tasks.of_kind("hand")
        status, reason, t = "ok", "", 0.0
        tau = np.zeros(robot.nj)
        row = 0
        for step in range(sc.n_steps + 1):
            t = step * sc.dt
            if step % sc.control_every == 0:
                # ---- control -----------------------------------------------------------
                t0 = time.perf_counter()
                q, v = self.measured_state()
                state = robot.update(q, v, t)
                t1 = time.perf_counter()
                f_true, f_meas = self.measured_forces()
                try:
                    tasks.set_measured_forces(f_meas)
                    tasks.update(t, state)
                    cmd = self.controller.compute(state, t)
                    tau, diag = registry.check_command(cmd, robot.nj)
                except Exception as exc:  # noqa: BLE001 - a failing controller is a result
                    status, reason = "controller_error", failure_reason(exc)
                    break
                t2 = time.perf_counter()
                # ---- record (plant truth) ----------------------------------------------
                mujoco.mj_subtreeVel(m, d)
                r = rec.data[row]
                r[i_t] = t
                com = d.subtree_com[base]
                r[sl["com_x"]] = com
                r[sl["com_des_x"]] = com_task.com_des
                r[sl["com_err_x"]] = com_task.com_des - com
                r[sl["p_x"]] = mass * d.subtree_linvel[base]
                r[sl["l_x"]] = d.subtree_angmom[base]
                for i, h in enumerate(hand_tasks):
                    pos = d.site_xpos[plant.hand_sites[i]]
                    r[hand_sl[i]] = np.concatenate([pos, h.pos_des, h.pos_des - pos, f_true[i], h.force_des,
                                                    h.S * (h.force_des - f_true[i])])
                wrenches = plant.foot_wrenches()
                for i in range(nf):
                    sid = plant.foot_sites[i]
                    margin, ratio = foot_support(wrenches[i], d.site_xmat[sid].reshape(3, 3), half_sizes[i])
                    r[foot_sl[i]] = np.concatenate([d.site_xpos[sid] - foot0[i], wrenches[i], [margin, ratio]])
                r[dq_sl] = state.dtheta if sc.disturbances.noise is None else plant.state()[1][6:]
                r[tau_sl] = tau
                r[i_bz] = d.xpos[base][2]
                r[qpos_sl] = d.qpos
                r[i_ts] = (t1 - t0) * 1e6
                r[i_tc] = (t2 - t1) * 1e6
                rec.add_diagnostics(row, diag)
                row += 1
                rec.n = row
                # ---- failure checks ----------------------------------------------------
                if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
                    status, reason = "diverged", "non-finite state or torque"
                    break
                if np.max(np.abs(d.qvel[plant.bridge.mj_jv])) > MAX_JOINT_SPEED:
                    status, reason = "diverged", f"joint speed above {MAX_JOINT_SPEED} rad/s"
                    break
                if base_z0 - d.xpos[base][2] > MAX_BASE_DROP * base_z0 or d.xmat[base][8] < MIN_BASE_UPRIGHT:
                    status, reason = "fell", "base dropped or tilted beyond 45 deg"
                    break
                if progress is not None:
                    progress(step)
            if step == sc.n_steps:
                break
            plant.step(tau, t)
            if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
                status, reason = "diverged", "MuJoCo reported a bad qacc"
                t += sc.dt
                break
        log = rec.frame()
        summary = summarize(log, sc, robot, status=status, t_end=t, reason=reason)
        if status == "ok" and summary.get("tau_sat_frac", 0.0) > 0.0:
            # the run reached its end, but not with the torques the controller asked for
            status = summary["status"] = "saturated"
            reason = summary["reason"] = (f"commanded torque beyond the plant's limits on "
                                          f"{summary['tau_sat_frac']:.1%} of the control steps (peak "
                                          f"{summary['tau_over_limit_max']:.3g} x the limit)")
        meta = metadata(sc, self.controller)
        return RunResult(sc.name, self.controller_name, status, t, reason, log, summary, meta,
                         {**sc.raw, "robot": sc.robot.embedded()})


def failure_reason(exc: BaseException) -> str:
    """One line for a result row: a WbcError's message, else ``Type: first line``."""
    from wbc.errors import WbcError

    text = str(exc).strip().splitlines()
    if isinstance(exc, WbcError):
        return text[0] if text else type(exc).__name__
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def error_row(scenario: str, controller: str, exc: BaseException | str, at: str = "") -> dict:
    """The summary row of a run that could not start or finish (status ``error``)."""
    reason = exc if isinstance(exc, str) else failure_reason(exc)
    return {"scenario": scenario, "controller": controller, "status": "error", "t_end": 0.0,
            "reason": f"{at}: {reason}" if at else reason}


def metadata(scenario: Scenario, controller) -> dict:
    """What made the run: scenario (source relative to the project, never a machine path, and
    hash), controller, code (hash and git commit with a dirty flag) and library versions."""
    from wbc.provenance import git_info, relative_path

    return {
        "scenario": scenario.name, "scenario_source": relative_path(scenario.source),
        "scenario_hash": scenario.hash,
        "robot": scenario.robot.name, "robot_hash": scenario.robot.hash,
        "controller": controller.name, "controller_version": getattr(controller, "version", "?"),
        "code_hash": code_hash(controller), **git_info(),
        "wbc": wbc.__version__, "pinocchio": pin.__version__, "mujoco": mujoco.__version__,
        "numpy": np.__version__, "pandas": pd.__version__, "python": platform.python_version(),
        "machine": f"{platform.system()} {platform.machine()} ({os.cpu_count()} cpus)",
    }


def run(scenario: Scenario | str | Path, controller: str, progress=None) -> RunResult:
    """Run ``controller`` on ``scenario`` (object, shipped name or path) and return the result."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    return Run(sc, controller).execute(progress)


# -- results folder -----------------------------------------------------------------------------
def write_atomic_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and ``os.replace`` (never half a file)."""
    outputs.write_text(path, text)


def write_results(result: RunResult, results_dir: Path | str = "runs") -> Path:
    """Write ``<results_dir>/<scenario>/<controller>/`` {log.parquet, summary.json, metadata.json,
    scenario.json} (strict JSON, see :mod:`wbc.results_io`; default ``runs/``, git-ignored;
    curated copies go to ``results/`` only through ``wbc curate``).

    The folder is assembled beside its destination and swapped in with renames, so a reader
    sees either the old complete folder or the new complete folder (:func:`wbc.outputs.atomic_dir`);
    the scenario and controller names are slugs and the folder must stay inside ``results_dir``.
    Figures the old folder held (``fig3.png``/``.svg``/``.pdf``) are redrawn from the new log,
    never deleted.
    """
    outputs.check_slug(result.scenario, "scenario", "name")
    outputs.check_slug(result.controller, "controller", "name")
    dest = outputs.confine(results_dir, result.scenario, result.controller)
    figures = sorted(dest.glob("fig3.*")) if dest.is_dir() else []
    with outputs.atomic_dir(dest) as tmp:
        result.log.to_parquet(tmp / results_io.LOG, index=False)
        (tmp / results_io.SUMMARY).write_text(results_io.summary_json(result.summary))
        (tmp / results_io.METADATA).write_text(results_io.dumps(result.metadata))
        if result.scenario_raw is not None:     # the exact scenario, so the run can be replayed
            (tmp / results_io.SCENARIO).write_text(results_io.dumps(result.scenario_raw))
    if figures and len(result.log):
        from wbc.plots import plot_run

        for fig in figures:
            plot_run(dest, fig)
    return dest


def read_results(run_dir: Path | str) -> tuple[pd.DataFrame, dict, dict]:
    """(log, summary, metadata) of a run folder; one-line :class:`~wbc.results_io.ResultsError`
    naming the file on any corruption."""
    return results_io.read_run(run_dir)
