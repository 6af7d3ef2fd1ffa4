"""The lean state update against the readable reference (the default; ``WBC_STATE_UPDATE``):
the same state, task rows and controller outputs per step at random states, on every shipped
robot, to 1e-12 relative; a bad value of the variable is one line naming it."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import near_stance, random_states
from wbc.errors import ConfigError
from wbc.model.robot import Robot
from wbc.state_update import STATE_UPDATE_ENV, state_update_path

RTOL = 1e-12


def _made(path: str, make, monkeypatch):
    monkeypatch.setenv(STATE_UPDATE_ENV, path)
    return make()


def _worst(a, b) -> float:
    """max |a − b| over max |b| (the array's scale; exact zeros must stay exact)."""
    a, b = np.asarray(a), np.asarray(b)
    scale = np.abs(b).max(initial=0.0)
    return float(np.abs(a - b).max(initial=0.0) / scale) if scale else float(np.abs(a).max(initial=0.0))


@pytest.fixture(scope="module", params=["hoap2", "talos", "g1"])
def robots(request):
    mp = pytest.MonkeyPatch()
    try:
        pair = tuple(_made(p, lambda: Robot(request.param), mp) for p in ("lean", "reference"))
    finally:
        mp.undo()
    return pair


def test_the_variable_selects_the_path_and_a_bad_value_is_one_line(monkeypatch):
    monkeypatch.delenv(STATE_UPDATE_ENV, raising=False)
    assert state_update_path() == "reference"
    monkeypatch.setenv(STATE_UPDATE_ENV, "lean")
    assert state_update_path() == "lean"
    monkeypatch.setenv(STATE_UPDATE_ENV, "compiled")
    with pytest.raises(ConfigError) as exc:
        state_update_path()
    assert str(exc.value) == ("environment: WBC_STATE_UPDATE: expected one of reference, lean, "
                              "got 'compiled'")


def test_lean_and_reference_states_agree_at_random_states(robots):
    """Every buffer of RobotState (and the derived g, M⁻¹ b) at random states, 1e-12 relative;
    the two robots really run the two paths (whether their last bits differ depends on the BLAS)."""
    lean, ref = robots
    assert (lean.state_update, ref.state_update) == ("lean", "reference")
    assert lean._update.__func__ is Robot._update_lean and ref._update.__func__ is Robot._update_reference
    for k, (q, v) in enumerate(random_states(ref, 8, seed=31)):
        a, b = lean.update(q, v, 0.01 * k), ref.update(q, v, 0.01 * k)
        assert a.t == b.t == 0.01 * k
        for name in b.buffers:
            if name == "g":
                continue
            assert _worst(a.buffers[name], b.buffers[name]) <= RTOL, (name, k)
        assert _worst(a.g, b.g) <= RTOL and _worst(a.solve_M(a.nle), b.solve_M(b.nle)) <= 1e-10
        # J v, J̇_com v against the state's own Jacobians (not one path against itself)
        np.testing.assert_allclose(a.foot_vel, np.einsum("fij,j->fi", b.foot_jac, v), rtol=0, atol=1e-12 * (
            1 + np.abs(b.foot_vel).max()))
        np.testing.assert_allclose(a.com_drift, b.dA_G[:3] @ v / ref.mass, rtol=0,
                                   atol=1e-12 * (1 + np.abs(b.com_drift).max()))


@pytest.mark.parametrize("controller", ["pd-hold", "rns", "osc", "rns-ns"])
def test_lean_and_reference_task_rows_and_commands_agree(controller, monkeypatch):
    """HOAP-2 on paper-wipe near its stance: the task rows every controller reads and the
    command of each closed-form controller, stepped in lockstep on the two paths, 1e-12 relative."""
    from wbc.sim.runner import Run
    from wbc.scenario import load_scenario

    sc = load_scenario("paper-wipe")
    runs = [_made(p, lambda: Run(sc, controller), monkeypatch) for p in ("lean", "reference")]
    assert [r.robot.state_update for r in runs] == ["lean", "reference"]
    forces = np.array([[1.5, 0.0, 0.0], [0.0, 0.0, 0.0]])
    for k, (q, v, t) in enumerate(near_stance(runs[1].robot, runs[1].q0, 4, seed=32)):
        out = []
        for run in runs:
            state = run.robot.update(q, v, t)
            run.tasks.set_measured_forces(forces)
            run.tasks.update(t, state)
            rows = {task.name: (np.array(task.J), np.array(task.drift), np.array(task.acc_ref))
                    for task in run.tasks}
            out.append((rows, np.array(run.controller.compute(state, t).tau)))
        (rows_a, tau_a), (rows_b, tau_b) = out
        for name, parts in rows_b.items():
            for x, y in zip(rows_a[name], parts):
                assert _worst(x, y) <= RTOL, (name, k)
        assert _worst(tau_a, tau_b) <= RTOL, (controller, k, _worst(tau_a, tau_b))


def test_the_path_is_in_the_run_key_and_the_metadata(monkeypatch):
    """Runs made on the two paths differ in the last bits: the benchmark's up-to-date key and a
    run's metadata name the path, so a run of one is never taken for a run of the other."""
    from wbc import controller as registry
    from wbc.scenario import load_scenario
    from wbc.sim.runner import metadata
    from wbc.sweep.benchmark import run_key

    sc = load_scenario("stand")
    keys, metas = {}, {}
    for path in ("lean", "reference"):
        monkeypatch.setenv(STATE_UPDATE_ENV, path)
        keys[path] = run_key(sc, "pd-hold")
        metas[path] = metadata(sc, registry.create("pd-hold"))["state_update"]
    assert metas == {"lean": "lean", "reference": "reference"}
    assert keys["lean"] != keys["reference"]
    assert {k: v for k, v in keys["lean"].items() if k != "state_update"} == {
        k: v for k, v in keys["reference"].items() if k != "state_update"}


def test_the_command_refuses_a_bad_value_before_anything_runs():
    """``wbc`` reads the variable first: a bad value is one line on stderr and exit status 2."""
    import os
    import subprocess
    import sys

    env = {**os.environ, STATE_UPDATE_ENV: "fast"}
    done = subprocess.run([sys.executable, "-c", "from wbc.cli import main; main()", "list"],
                          env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert done.stderr == ("wbc: error: environment: WBC_STATE_UPDATE: expected one of reference, "
                           "lean, got 'fast'\n") and done.stdout == ""
