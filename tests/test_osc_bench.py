"""Benchmark of the ``osc`` compute step and of ``tasks.update`` (prints numbers; skipped by
default).

Run:  python -m pytest tests/test_osc_bench.py --benchmark-enable

paper-wipe (HOAP-2): ``compute`` timed inside the closed-loop run over 0-2.5 s (CPU caches shared
with the plant, the tasks and the recorder, as in ``wbc run``) and the control step the runner
logs (tasks.update + compute); then, at the run's last state (hand on the wall, pushing), in a
loop, each call on a freshly updated RobotState (its per-step factorisations cold): ``compute``,
its groups of equations, and ``tasks.update``. Every figure also as a ratio to ``mj_step`` timed
in the same process (the shared machine's speed cancels). pytest-benchmark then times compute.
What is timed must be the real computation: the run completes, the timed compute gives the τ of a
new controller at the same state, and repeated task updates at one state leave every task output
as one update does.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

import wbc
from tests.conftest import execute_timing_compute, fresh_controller_command, median_us, scenario_variant
from wbc.linalg import psd_pinv
from wbc.sim.runner import Run

T, N = 2.5, 3000


@pytest.fixture(scope="module")
def finished_run():
    """(Run, compute times in the run [µs], control step times in the run [µs], state at T)."""
    run = Run(dataclasses.replace(scenario_variant("paper-wipe", lambda raw: None), duration=T), "osc")
    result, in_run = execute_timing_compute(run)
    assert result.status == "ok", result.reason
    q, v = run.plant.state()
    state = run.robot.update(q, v, T)
    run.tasks.update(T, state)
    return run, in_run, result.log["time_control_us"].to_numpy()[1:], (q, v)


def _mj_step(run) -> tuple[float, float]:
    m, d = run.plant.model, run.plant.data
    return median_us(lambda: mujoco.mj_step(m, d), N)


@pytest.mark.bench
def test_bench_osc_compute(benchmark, capsys, finished_run):
    if benchmark.disabled:
        pytest.skip("benchmark: run with --benchmark-enable")
    run, loop_us, control_us, (q, v) = finished_run
    robot, ctrl = run.robot, run.controller
    state = robot.update(q, v, T)

    def fresh():
        robot.update(q, v, T)
    with wbc.single_threaded_blas():
        for _ in range(200):
            fresh()
            ctrl.compute(state, T)
        mj, mj99 = _mj_step(run)
        med, p99 = median_us(lambda: ctrl.compute(state, T), N, fresh)
        X = ctrl.contact_dynamics(state)[0]
        phi_rcond = ctrl.config.phi_rcond
        split = {
            "(O1)-(O2) contact dynamics (M^-1 included)": median_us(lambda: ctrl.contact_dynamics(state), N, fresh)[0],
            "(O3) Phi*+ (eigh)": median_us(lambda: psd_pinv(X[6:, 6:], phi_rcond), N, fresh)[0],
        }
    with capsys.disabled():
        print(f"\nosc compute, paper-wipe (nv = {robot.nv}), mj_step median {mj:.1f} us (p99 {mj99:.1f}):"
              f"\n  in the run 0-{T:g} s: median {np.median(loop_us):.1f} us (p99 {np.percentile(loop_us, 99):.1f})"
              f" = {np.median(loop_us) / mj:.2f} x mj_step; control step (tasks + compute) median"
              f" {np.median(control_us):.1f} us = {np.median(control_us) / mj:.2f} x mj_step"
              f"\n  in a loop at {T:g} s: median {med:.1f} us (p99 {p99:.1f}) = {med / mj:.2f} x mj_step\n  kernels [us]: "
              + ", ".join(f"{k} {t:.1f}" for k, t in split.items())
              + f"; (O4)-(O8) levels, posture, foot wrenches {med - sum(split.values()):.1f}")
    with wbc.single_threaded_blas():
        benchmark.pedantic(lambda: ctrl.compute(state, T), setup=fresh, rounds=N, warmup_rounds=50, iterations=1)
    fresh()
    np.testing.assert_allclose(np.array(ctrl.compute(state, T).tau), fresh_controller_command(run, state, T),
                               rtol=1e-10, atol=1e-12)


@pytest.mark.bench
def test_bench_tasks_update(benchmark, capsys, finished_run):
    if benchmark.disabled:
        pytest.skip("benchmark: run with --benchmark-enable")
    run, loop_us, control_us, (q, v) = finished_run
    robot, tasks = run.robot, run.tasks
    state = robot.update(q, v, T)

    def fresh():
        robot.update(q, v, T)
    with wbc.single_threaded_blas():
        mj, _ = _mj_step(run)
        med, p99 = median_us(lambda: tasks.update(T, state), N, fresh)
        per_task = {t.name: median_us(lambda t=t: t.update(T, state), N, fresh)[0] for t in tasks}
    with capsys.disabled():
        print(f"\ntasks.update, paper-wipe ({len(tasks)} tasks), mj_step median {mj:.1f} us: median {med:.1f} us"
              f" (p99 {p99:.1f}) = {med / mj:.2f} x mj_step; in the run, control step - compute (forces, tasks.update, command check) median"
              f" {np.median(control_us - loop_us):.1f} us\n  per task [us]: "
              + ", ".join(f"{k} {t:.1f}" for k, t in per_task.items())
              + f"; stacks and calls {med - sum(per_task.values()):.1f}")
    benchmark.pedantic(lambda: tasks.update(T, state), setup=fresh, rounds=N, warmup_rounds=50, iterations=1)
    fresh()
    tasks.update(T, state)
    once = {t.name: (np.array(t.acc_ref), np.array(t.error)) for t in tasks}
    for _ in range(3):
        tasks.update(T, state)
    for t in tasks:                     # in-place outputs are rewritten, never accumulated
        np.testing.assert_array_equal(t.acc_ref, once[t.name][0])
        np.testing.assert_array_equal(t.error, once[t.name][1])
