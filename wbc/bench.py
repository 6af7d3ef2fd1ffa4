"""``wbc timing`` (alias ``wbc bench``): timings that print numbers (never asserted in tests).

Reports median and p99 of: one RobotState update (Pinocchio pass + copies), one ``mj_step`` of
the plant, one control step of each controller (tasks + compute, first step excluded as cold),
and the wall time, CPU time and real-time factor of whole runs (CPU time is the steadier number
on a shared machine: wall time also counts the time other tenants hold the core).

When the ``placo`` peer loads, it runs in the same invocation and its step — state set-up,
``update_kinematics`` and ``solve``, the ``placo_solve_us`` diagnostic — is a row of its own; the
``ratio_to_placo`` column gives every controller step's median over placo's step median. placo's
step runs its own kinematics and dynamics, ours read the step's RobotState: ``ratio_with_state``
adds the RobotState update median to ours before dividing (the like-for-like ratio).
"""

from __future__ import annotations

import time
from pathlib import Path

import mujoco
import numpy as np

from wbc import controller as registry
from wbc.runner import Run
from wbc.scenario import load_scenario
from wbc.tables import to_markdown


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
    from wbc.scenario import parse_scenario

    ref = str(Path(robot).resolve()) if robot.endswith(".toml") else robot
    return parse_scenario({**scenario.raw, "robot": ref}, scenario.source)


def default_scenario(robot: str | None) -> str:
    """The paper scenario of ``robot`` (``paper-wipe-<name>`` when shipped), else ``paper-wipe``."""
    from wbc.scenario import shipped_scenarios

    if robot is not None and f"paper-wipe-{Path(robot).stem}" in shipped_scenarios():
        return f"paper-wipe-{Path(robot).stem}"
    return "paper-wipe"


def run_bench(controllers: list[str], samples: int = 2000, scenario: str | None = None,
              robot: str | None = None) -> str:
    """The timing table (markdown) on ``scenario`` (default :func:`default_scenario`), on ``robot``
    if given (the scenario and the stand run then use that robot)."""
    import pandas as pd

    sc = with_robot(load_scenario(scenario or default_scenario(robot)), robot)
    rows = []
    base = Run(sc, "pd-hold")
    q, v = base.plant.state()
    v = np.random.default_rng(0).normal(scale=0.1, size=v.shape)
    med, p99 = time_calls(lambda: base.robot.update(q, v, 0.0), samples)
    rows.append({"what": "RobotState update", "median_us": med, "p99_us": p99, "wall_s": float("nan"),
                 "realtime_factor": float("nan")})
    m, d = base.plant.model, base.plant.data
    med, p99 = time_calls(lambda: mujoco.mj_step(m, d), samples)
    rows.append({"what": "mj_step", "median_us": med, "p99_us": p99, "wall_s": float("nan"),
                 "realtime_factor": float("nan")})
    stand = with_robot(load_scenario("stand"), robot or sc.robot.source)
    t0 = time.perf_counter()
    Run(stand, "pd-hold").execute()
    wall = time.perf_counter() - t0
    rows.append({"what": "stand run, pd-hold (per simulated s)", "median_us": wall / stand.duration * 1e6,
                 "p99_us": float("nan"), "wall_s": wall, "realtime_factor": stand.duration / wall})
    peer = PLACO if registry.plugin_status().get(PLACO) == "ok" else None
    names = list(controllers) + ([peer] if peer and peer not in controllers else [])
    steps = []
    placo_step = float("nan")
    for name in names:
        t0, c0 = time.perf_counter(), time.process_time()
        result = Run(sc, name).execute()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        ctrl = result.log["time_control_us"].to_numpy()[1:]
        steps.append(len(rows))
        rows.append({"what": f"{name} control step ({sc.name}, {result.status})",
                     "median_us": float(np.median(ctrl)), "p99_us": float(np.percentile(ctrl, 99)),
                     "wall_s": wall, "cpu_s": cpu, "realtime_factor": result.t_end / wall})
        if name == peer:
            solve = result.log["diag.placo_solve_us"].to_numpy()[1:]
            placo_step = float(np.median(solve))
            rows.append({"what": "placo step: state set-up + solve", "median_us": placo_step,
                         "p99_us": float(np.percentile(solve, 99))})
    df = pd.DataFrame(rows)
    if peer:
        df["ratio_to_placo"] = float("nan")
        df["ratio_with_state"] = float("nan")
        df.loc[steps, "ratio_to_placo"] = df.loc[steps, "median_us"] / placo_step
        df.loc[steps, "ratio_with_state"] = (df.loc[steps, "median_us"] + df.loc[0, "median_us"]) / placo_step
    head = (f"robot {sc.robot.name}: {base.robot.nj} actuated joints, nv = {base.robot.nv}, "
            f"{base.robot.mass:.2f} kg; scenario {sc.name}\n\n")
    return head + to_markdown(df)


PLACO = "placo"
