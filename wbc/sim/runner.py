"""Run one controller on one scenario in MuJoCo, log every step, write the results folder.

One physics step at a time by :class:`wbc.sim.engine.StepEngine` (the same engine as `wbc view`);
per control step: plant state → (noise) → RobotState (one Pinocchio pass)
→ measured hand forces → tasks.update → controller.compute → torques → MuJoCo steps.
A failing run (NaN, divergence, fall, controller exception, the wall-clock limit) is recorded
with its time and reason; it never raises. Bad input (scenario, controller name, controller
config) raises a :class:`~wbc.errors.WbcError` before the run starts; a controller that fails
(or runs out of time) while it is created or reset raises :class:`StartFailure`. Any
``BaseException`` of a controller counts as its failure; only a signal to the command stops the
command (:mod:`wbc.interrupts`).
"""

from __future__ import annotations

import copy
import dataclasses
import os
import platform
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import pandas as pd
import pinocchio as pin

import wbc
from wbc import controller as registry
from wbc import interrupts
from wbc.errors import WbcError
from wbc.model import Robot
from wbc.state_update import state_update_path
from wbc.model.statics import static_foot_split
from wbc.results import outputs
from wbc.results import store as results_io
from wbc.results.code_identity import code_hash
from wbc.sim.failure import classify as classify_failure
from wbc.scenario.load import load_scenario
from wbc.scenario.spec import Scenario
from wbc.sim.engine import StepEngine, failure_reason
from wbc.sim.metrics import summarize
from wbc.sim.plant import Plant
from wbc.sim.references import PlantFacts, References
from wbc.tasks import TaskSet
from wbc.time_limit import Deadline, RunTimeout
from wbc.results.provenance import git_info, relative_path

STATUSES = ("ok", "saturated", "diverged", "fell", "controller_error", "timeout")   # documented in README.md


class StartFailure(WbcError):
    """The controller failed, or ran out of wall-clock time, while created or reset: an error
    row of status :attr:`status` (``error`` or ``timeout``), the other runs go on."""

    def __init__(self, status: str, reason: str):
        super().__init__(reason)
        self.status = status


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
        self.plant_robot = Robot(scenario.robot)                       # truth (initial pose, plant)
        self.robot = (Robot(scenario.robot, scenario.disturbances.inertia_scale)
                      if scenario.disturbances.inertia_scale else self.plant_robot)
        self.q0 = self.plant_robot.configuration(scenario.initial.joints)
        self.plant = Plant(scenario, self.plant_robot, self.q0)
        # The robot was standing before t = 0: the plant's t = 0 forces (what the controller
        # measures first) are those under the static torques, not under zero torque.
        truth0 = self.plant_robot.update(self.q0, np.zeros(self.plant_robot.nv), 0.0)
        self.plant.hold(static_foot_split(truth0, truth0.foot_jac.reshape(-1, truth0.foot_jac.shape[-1]))[0])
        # what the log and the metrics read, fixed before the controller exists (wbc.sim.references)
        self.facts = PlantFacts.of(self.plant_robot, self.plant)
        self._raw = copy.deepcopy(scenario.raw)        # scenario.json: the file, whatever a controller writes
        self.deadline = Deadline(scenario.time_limit)
        try:
            with self.guarded():
                self.controller = registry.create(controller_name)
                state0 = self.robot.update(self.q0, np.zeros(self.robot.nv), 0.0)
                self.references = References.of(scenario, self.robot, state0)   # before the controller sees anything
                own = scenario.tasks_for(controller_name)     # its [controllers.<name>.tasks] gains
                self.tasks = TaskSet(scenario if own is scenario.task_specs else
                                     dataclasses.replace(scenario, task_specs=own), self.robot, state0)
                self.controller.reset(registry.ControllerContext.of(scenario, self.robot, self.q0), self.tasks,
                                      frozen(scenario.controller_config(controller_name)))
        except Exception:
            raise
        except RunTimeout as exc:
            raise StartFailure("timeout", f"{exc} while creating and resetting the controller") from None
        except BaseException as exc:    # SystemExit, KeyboardInterrupt, … raised by the controller
            if interrupts.requested() is not None:
                raise
            raise StartFailure("error", failure_reason(exc)) from None
        noise = scenario.disturbances.noise
        self.rng = np.random.default_rng(noise.seed) if noise else None

    @contextmanager
    def guarded(self):
        """Controller code runs here: under what is left of the run's wall-clock limit, with a
        signal to the command told apart from an exception of the controller (:mod:`wbc.interrupts`)."""
        with interrupts.handling(), self.deadline.armed():
            yield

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
        return self.stepped(progress)[0]

    def stepped(self, progress=None) -> tuple[RunResult, StepEngine]:
        """:meth:`execute`, also returning the engine that stepped it (its raw signals)."""
        with wbc.single_threaded_blas():
            engine = StepEngine(self)
            try:
                with self.guarded():
                    engine.run_to_end(progress)
            except RunTimeout as exc:       # fired between the last step and the timer's stop
                engine.timed_out(exc)
            return self.result(engine), engine

    def result(self, engine: StepEngine) -> RunResult:
        """The result of a run stepped by ``engine``: its log, the summary computed over the
        whole log, the metadata (status ``saturated`` when the run completed with commanded
        torques beyond the plant's limits)."""
        sc = self.scenario
        status, reason, t = engine.status, engine.reason, engine.t
        if status == "running":
            raise RuntimeError("the run has not ended")
        log = engine.log()
        status, reason = classify_failure(status, reason, log, sc, self.facts)   # a fall, or diverged
        summary = summarize(log, sc, self.facts, status=status, t_end=t, reason=reason)
        if status == "ok" and summary.get("tau_sat_frac", 0.0) > 0.0:
            # the run reached its end, but not with the torques the controller asked for
            status = summary["status"] = "saturated"
            reason = summary["reason"] = (f"commanded torque beyond the plant's limits on "
                                          f"{summary['tau_sat_frac']:.1%} of the control steps (peak "
                                          f"{summary['tau_over_limit_max']:.3g} x the limit)")
        meta = metadata(sc, self.controller)
        return RunResult(sc.name, self.controller_name, status, t, reason, log, summary, meta,
                         {**self._raw, "robot": sc.robot.embedded()})


def frozen(value):
    """A read-only copy of a config value: tables become read-only mappings, lists tuples."""
    from types import MappingProxyType

    if isinstance(value, dict):
        return MappingProxyType({k: frozen(v) for k, v in value.items()})
    if isinstance(value, (list, tuple)):
        return tuple(frozen(v) for v in value)
    return value


def error_row(scenario: str, controller: str, exc: BaseException | str, at: str = "") -> dict:
    """The summary row of a run that could not start or finish (status ``error``, or the
    :attr:`StartFailure.status` of one)."""
    reason = exc if isinstance(exc, str) else failure_reason(exc)
    status = getattr(exc, "status", "error") if isinstance(exc, StartFailure) else "error"
    return {"scenario": scenario, "controller": controller, "status": status, "t_end": 0.0,
            "reason": f"{at}: {reason}" if at else reason}


def metadata(scenario: Scenario, controller) -> dict:
    """What made the run: scenario (source relative to the project, never a machine path, and
    hash), controller, code (hash, the state-update path and git commit with a dirty flag) and
    library versions."""
    return {
        "scenario": scenario.name, "scenario_source": relative_path(scenario.source),
        "scenario_hash": scenario.hash,
        "robot": scenario.robot.name, "robot_hash": scenario.robot.hash,
        "controller": controller.name, "controller_version": getattr(controller, "version", "?"),
        "code_hash": code_hash(controller), "state_update": state_update_path(), **git_info(),
        "wbc": wbc.__version__, "pinocchio": pin.__version__, "mujoco": mujoco.__version__,
        "numpy": np.__version__, "pandas": pd.__version__, "python": platform.python_version(),
        "machine": f"{platform.system()} {platform.machine()} ({os.cpu_count()} cpus)",
    }


def run(scenario: Scenario | str | Path, controller: str, progress=None) -> RunResult:
    """Run ``controller`` on ``scenario`` (object, shipped name or path) and return the result."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    return Run(sc, controller).execute(progress)


# -- results folder -----------------------------------------------------------------------------
def write_results(result: RunResult, results_dir: Path | str = "runs") -> Path:
    """Write ``<results_dir>/<scenario>/<controller>/`` {log.parquet, summary.json, metadata.json,
    scenario.json} (strict JSON, see :mod:`wbc.results.store`; default ``runs/``, git-ignored;
    curated copies go to ``results/`` only through ``wbc curate``).

    The folder is assembled beside its destination and swapped in with renames, so a reader
    sees either the old complete folder or the new complete folder (:func:`wbc.results.outputs.atomic_dir`);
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
        from wbc.report.plots import plot_run

        for fig in figures:
            plot_run(dest, fig)
    return dest


def read_results(run_dir: Path | str) -> tuple[pd.DataFrame, dict, dict]:
    """(log, summary, metadata) of a run folder; one-line :class:`~wbc.results.store.ResultsError`
    naming the file on any corruption."""
    return results_io.read_run(run_dir)
