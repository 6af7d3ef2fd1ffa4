"""``wbc timing`` (alias ``wbc bench``): timings that print numbers (never asserted in tests).

Reports median and p99 of: one RobotState update (Pinocchio pass + copies), one ``mj_step`` of
the plant, one ``tasks.update`` of the scenario's task set, and, from each controller's run
(stepped by :class:`wbc.sim.engine.StepEngine`, the engine of ``wbc run``; first step excluded as
cold), its ``compute`` alone, its control step (tasks + compute) and its state + control step;
and the wall time, CPU time and real-time factor of whole runs (CPU time is the steadier number
on a shared machine: wall time also counts the time other tenants hold the core).

``x_mj_step`` divides every figure by the median ``mj_step`` of the same run, so the machine's
speed cancels: per-call rows give the call's cost in ``mj_step`` units, run rows the CPU time
per physics step of the whole loop (set-up, control, recording, checks, summary included).

When the ``placo`` peer loads, it runs in the same invocation and its step — state set-up,
``update_kinematics`` and ``solve``, the ``placo_solve_us`` diagnostic — is a row of its own;
``ratio_to_placo`` divides every controller row by placo's step median (the "state + control
step" rows are the like-for-like ratio: placo's step runs its own kinematics and dynamics).

A second table puts the per-step figures next to their bars (:data:`BARS`, :data:`RUN_BARS`,
:data:`PLACO_BAR`, in ``mj_step`` units of the same invocation): RobotState update, tasks.update,
the whole-run step of each controller and, with placo, qp's state + control step over placo's
step; ``met`` says whether the figure is at or under its bar. The header names the state-update
path (``WBC_STATE_UPDATE``, :func:`wbc.state_update.state_update_path`).
"""

from __future__ import annotations

import time
from pathlib import Path

import mujoco
import numpy as np

from wbc import controller as registry
from wbc.sim.runner import Run
from wbc.scenario.load import load_scenario
from wbc.results.tables import to_markdown


def _stats(samples_s: np.ndarray) -> tuple[float, float]:
    us = np.asarray(samples_s) * 1e6
    return float(np.median(us)), float(np.percentile(us, 99))


def time_calls(fn, n: int) -> tuple[float, float]:
    """Median and p99 [µs] of ``n`` calls of ``fn`` (after 50 warm-up calls)."""
    for _ in range(50):
        fn()
    out = np.empty(n)
    clock = time.perf_counter
    for i in range(n):
        t0 = clock()
        fn()
        out[i] = clock() - t0
    return _stats(out)


def with_robot(scenario, robot: str | None):
    """``scenario`` (a Scenario) on another robot (shipped name or description path), or as is."""
    if robot is None:
        return scenario
    from wbc.scenario.load import parse_scenario

    ref = str(Path(robot).resolve()) if robot.endswith(".toml") else robot
    return parse_scenario({**scenario.raw, "robot": ref}, scenario.source)


def default_scenario(robot: str | None) -> str:
    """The paper scenario of ``robot`` (``paper-wipe-<name>`` when shipped), else ``paper-wipe``."""
    from wbc.scenario.load import shipped_scenarios

    if robot is not None and f"paper-wipe-{Path(robot).stem}" in shipped_scenarios():
        return f"paper-wipe-{Path(robot).stem}"
    return "paper-wipe"


def run_bench(controllers: list[str], samples: int = 2000, scenario: str | None = None,
              robot: str | None = None, on_stage=None) -> str:
    """The timing table (markdown) on ``scenario`` (default :func:`default_scenario`), on ``robot``
    if given (the scenario and the stand run then use that robot). ``on_stage(what, done,
    total)`` is called before each measurement (a progress bar)."""
    import pandas as pd

    sc = with_robot(load_scenario(scenario or default_scenario(robot)), robot)
    base = Run(sc, "pd-hold")
    q, v = base.plant.state()
    v = np.random.default_rng(0).normal(scale=0.1, size=v.shape)
    m, d = base.plant.model, base.plant.data
    peer = PLACO if registry.plugin_status().get(PLACO) == "ok" else None
    names = list(controllers) + ([peer] if peer and peer not in controllers else [])
    stages = ["mj_step", "RobotState update", "tasks.update", "stand run", *(f"{n} run" for n in names)]

    def stage(what: str) -> None:
        if on_stage is not None:
            on_stage(what, stages.index(what), len(stages))
    stage("mj_step")
    mj_med, mj_p99 = time_calls(lambda: mujoco.mj_step(m, d), samples)
    rows = []

    def calls(what, med, p99):
        rows.append({"what": what, "median_us": med, "p99_us": p99, "x_mj_step": med / mj_med})

    def whole(what, per_s_us, wall, cpu, t_end, steps):
        rows.append({"what": what, "median_us": per_s_us, "wall_s": wall, "cpu_s": cpu,
                     "realtime_factor": t_end / wall, "realtime_factor_cpu": t_end / cpu,
                     "x_mj_step": cpu / steps * 1e6 / mj_med})

    stage("RobotState update")
    calls("RobotState update", *time_calls(lambda: base.robot.update(q, v, 0.0), samples))
    calls("mj_step", mj_med, mj_p99)
    state = base.robot.update(q, v, 1.0)
    stage("tasks.update")
    calls(f"tasks.update ({sc.name})", *time_calls(lambda: base.tasks.update(1.0, state), samples))
    stand = with_robot(load_scenario("stand"), robot or sc.robot.source)
    stage("stand run")
    t0, c0 = time.perf_counter(), time.process_time()
    Run(stand, "pd-hold").execute()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    whole("stand run, pd-hold (per simulated s)", wall / stand.duration * 1e6, wall, cpu,
          stand.duration, stand.n_steps)
    steps = []
    placo_step = float("nan")
    for name in names:
        stage(f"{name} run")
        t0, c0 = time.perf_counter(), time.process_time()
        result, engine = Run(sc, name).stepped()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        ctrl = result.log["time_control_us"].to_numpy()[1:]
        both = ctrl + result.log["time_state_us"].to_numpy()[1:]
        tasks_us = engine.recorder.raw["time_tasks_us"][1:engine.row]
        t_end = max(result.t_end, sc.dt)
        whole(f"{name} run ({sc.name}, {result.status}, per simulated s)", wall / t_end * 1e6,
              wall, cpu, t_end, round(t_end / sc.dt))
        calls(f"{name} compute", *_stats((ctrl - tasks_us) * 1e-6))
        steps += [len(rows), len(rows) + 1]
        calls(f"{name} control step (tasks + compute)", *_stats(ctrl * 1e-6))
        calls(f"{name} state + control step", *_stats(both * 1e-6))
        if name == peer:
            solve = result.log["diag.placo_solve_us"].to_numpy()[1:]
            placo_step = float(np.median(solve))
            calls("placo step: state set-up + solve", *_stats(solve * 1e-6))
    if on_stage is not None:
        on_stage("done", len(stages), len(stages))
    cols = ["what", "median_us", "p99_us", "x_mj_step", "wall_s", "cpu_s", "realtime_factor",
            "realtime_factor_cpu"]
    df = pd.DataFrame(rows, columns=cols)
    if peer:
        df["ratio_to_placo"] = float("nan")
        df.loc[steps, "ratio_to_placo"] = df.loc[steps, "median_us"] / placo_step
    head = (f"robot {sc.robot.name}: {base.robot.nj} actuated joints, nv = {base.robot.nv}, "
            f"{base.robot.mass:.2f} kg; scenario {sc.name}; state update {base.robot.state_update}\n\n")
    return head + to_markdown(df) + "\n" + to_markdown(bars_table(df, sc.name, names, peer))


PLACO = "placo"
BARS = {"RobotState update": 1.5, "tasks.update": 0.5}     # per call, x mj_step
RUN_BARS = {"pd-hold": 4.0, "rns": 6.0, "qp": 10.0, "osc": 10.0, "rns-ns": 10.0}   # whole-run step, x mj_step
PLACO_BAR = 1.0                                         # qp state + control step / placo step


def bars_table(df, scenario: str, names: list[str], peer: str | None):
    """The per-step figures of the timing table ``df`` beside their bars: figure, ratio (x mj_step,
    or / placo step), bar (NaN where none is set) and met."""
    import pandas as pd

    x = dict(zip(df["what"], df["x_mj_step"]))
    rows = [("RobotState update / mj_step", x["RobotState update"], BARS["RobotState update"]),
            ("tasks.update / mj_step", x[f"tasks.update ({scenario})"], BARS["tasks.update"])]
    for name in names:
        run = df["what"].str.startswith(f"{name} run (")
        rows.append((f"whole-run step, {name} / mj_step", float(df.loc[run, "x_mj_step"].iloc[0]),
                     RUN_BARS.get(name, float("nan"))))
    if peer and "qp" in names:
        at = df["what"] == "qp state + control step"
        rows.append(("qp state + control step / placo step", float(df.loc[at, "ratio_to_placo"].iloc[0]),
                     PLACO_BAR))
    out = pd.DataFrame(rows, columns=["figure", "ratio", "bar"])
    out["met"] = ["—" if bar != bar else ("yes" if ratio <= bar else "no") for ratio, bar in zip(out["ratio"], out["bar"])]
    return out
