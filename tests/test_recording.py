"""Per-step recording: diagnostics through the recorder's column plan equal the flattened names;
declared diagnostics fix the columns before the first step; the wall spring is recomputed
whenever the MuJoCo state it reads changes."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tests.conftest import short_variant
from wbc import controller as registry
from wbc.controller import Command
from wbc.model import Robot
from wbc.sim.plant import Plant
from wbc.sim.recorder import Recorder, flatten_diagnostics
from wbc.sim.runner import Run
from wbc.scenario import load_scenario


def _by_names(rec: Recorder, row: int, diags: list[dict]) -> np.ndarray:
    """The row the flattened-names path writes (the recorder's behaviour before the plan)."""
    out = np.full(len(rec.diag_columns), np.nan)
    for k, v in flatten_diagnostics(diags[row]).items():
        if k in rec.diag_index:
            out[rec.diag_index[k]] = v
    return out


def test_diagnostics_plan_equals_flattened_names(robot):
    diags = [
        {"a": 1.5, "b": np.array([1.0, 2.0]), "c": np.float64(3.0), "d": True, "e": np.eye(2)},
        {"a": 2.5, "b": np.array([3.0, 4.0]), "c": np.float64(-1.0), "d": False, "e": 2 * np.eye(2)},
        {"a": np.array(7.0), "b": np.array([5.0, 6.0, 9.0]), "e": np.ones(4), "new": 1.0},   # b grew, c and d absent
        {"a": np.array([1.0]), "b": np.array([8.0]), "c": 4, "d": 1.0, "e": np.zeros((2, 2))},  # a became 1-D
    ]
    rec = Recorder(robot, len(diags))
    for row, diag in enumerate(diags):
        rec.add_diagnostics(row, diag)
    assert rec.diag_columns == ["diag.a", "diag.b_0", "diag.b_1", "diag.c", "diag.d",
                                "diag.e_0", "diag.e_1", "diag.e_2", "diag.e_3"]
    for row in range(len(diags)):
        np.testing.assert_array_equal(rec.diag[row], _by_names(rec, row, diags))


def test_wall_spring_follows_the_state():
    sc = load_scenario("paper-wipe")
    robot = Robot(sc.robot)
    plant = Plant(sc, robot, robot.configuration(sc.initial.joints))
    m, d, w = plant.model, plant.data, sc.wall
    plant.wall_point = plant.wall_point - 0.01 * plant.wall_normal        # the hand 1 cm inside
    sid = plant.hand_sites[plant.wall_hand]
    jac = np.zeros((3, m.nv))
    rng = np.random.default_rng(5)
    for _ in range(3):
        d.qvel[:] = rng.normal(scale=0.05, size=m.nv)
        first, again = plant.wall_spring(), plant.wall_spring()
        mujoco.mj_jacSite(m, d, jac, None, sid)
        pen = plant.wall_normal @ (d.site_xpos[sid] - plant.wall_point)
        want = max(0.0, w.stiffness * pen + w.damping * plant.wall_normal @ (jac @ d.qvel)) * plant.wall_normal
        np.testing.assert_allclose(first, want, rtol=1e-12)
        np.testing.assert_array_equal(again, first)


def test_raw_signals_are_views_of_one_buffer(robot):
    """Recording writes into arrays allocated once: every raw signal is a view of one buffer."""
    rec = Recorder(robot, 4)
    for name, arr in rec.raw.items():
        assert arr.shape[0] == 4 and np.shares_memory(arr, rec._raw), name
        arr[2] = 7.0
    assert np.count_nonzero(rec._raw[2] == 7.0) == rec._raw.shape[1]        # the blocks tile the row
    assert np.isnan(rec._raw[[0, 1, 3]]).all()
    assert np.shares_memory(rec.plant_block, rec.raw["qvel"]) and np.shares_memory(rec.plant_block, rec.raw["tau"])


def test_sole_wrenches_after_the_run_equal_the_per_step_solve():
    """The wrenches solved over the whole log (batched gesv) equal those solved at each step from
    the full generalized constraint force (Jᵀ w = Σ efc_Jᵀ efc_force), weld and contact feet."""
    from wbc.tasks.contact_wrench import foot_support
    from wbc.sim.plant import sole_wrenches

    for name in ("paper-wipe", "paper-wipe-contact"):
        sc = load_scenario(name)
        robot = Robot(sc.robot)
        plant = Plant(sc, robot, robot.configuration(sc.initial.joints))
        m, d = plant.model, plant.data
        nf = len(plant.foot_sites)
        qfrc, jac, per_step, rots = np.zeros((20, nf, 6)), np.zeros((20, nf, 6, 6)), [], []
        for k in range(20):
            plant.step(np.zeros(robot.nj), k * sc.dt)
            plant.foot_constraint_terms(qfrc[k], jac[k])
            J6 = np.zeros((6, m.nv))
            rows = (plant._weld_rows() if sc.feet.mode == "weld"
                    else plant._contact_rows_by_owner(plant._geom_owner, nf))
            step = []
            for i, sid in enumerate(plant.foot_sites):
                full = d.efc_J.reshape(d.nefc, m.nv)[rows[i]].T @ d.efc_force[rows[i]]
                mujoco.mj_jacSite(m, d, J6[:3], J6[3:], int(sid))
                step.append(np.linalg.solve(J6 @ J6.T, J6 @ full))       # least squares on all nv rows
            per_step.append(step)
            rots.append(d.site_xmat[plant.foot_sites].reshape(nf, 3, 3).copy())
        w = sole_wrenches(qfrc, jac)
        want = np.array(per_step)
        assert np.abs(want[:, :, 2]).min() > 1.0                            # the soles carry load
        np.testing.assert_allclose(w, want, rtol=0, atol=1e-9 * np.abs(want).max())
        rots = np.array(rots)
        for i in range(nf):          # the vectorised support metrics equal the one-step ones
            margin, ratio = foot_support(w[:, i], rots[:, i], np.ones(2) * 0.03)
            one = np.array([foot_support(w[k, i], rots[k, i], np.ones(2) * 0.03) for k in range(20)])
            np.testing.assert_allclose(np.c_[margin, ratio], one, rtol=1e-12)


def test_a_singular_sole_jacobian_gives_nan_not_a_crash():
    """After a diverged run the wrench of a step whose Jacobian block is singular is NaN; the
    other steps keep their wrenches (solved one by one)."""
    from wbc.sim.plant import sole_wrenches

    rng = np.random.default_rng(3)
    jac = np.tile(np.eye(6), (3, 2, 1, 1)) + 0.1 * rng.normal(size=(3, 2, 6, 6))
    qfrc = rng.normal(size=(3, 2, 6))
    jac[1, 0] = 0.0                                                # one singular block
    w = sole_wrenches(qfrc, jac)
    assert np.isnan(w[1, 0]).all() and np.isfinite(np.delete(w.reshape(6, 6), 2, axis=0)).all()
    np.testing.assert_allclose(np.einsum("...ji,...j->...i", jac[0, 1], w[0, 1]), qfrc[0, 1], atol=1e-12)


# -- declared diagnostics ---------------------------------------------------------------------------
def _declared_columns(layout: dict) -> list[str]:
    return [f"diag.{k}" if n == 0 else f"diag.{k}_{i}" for k, n in layout.items() for i in range(max(n, 1))]


@pytest.mark.parametrize("scenario", ["paper-wipe", "paper-wipe-contact", "paper-wipe-talos"])
@pytest.mark.parametrize("name", ["pd-hold", "rns", "rns-ns", "osc", "qp"])
def test_shipped_controllers_declare_exactly_what_they_log(scenario, name):
    """Every shipped controller declares its diagnostics in reset; the log has exactly those
    columns, and every one is filled (a declared key never returned would stay NaN)."""
    run = Run(short_variant(scenario, 0.02), name)
    layout = registry.declared_layout(run.controller)
    assert layout, f"{name} declares no diagnostics"
    r = run.execute()
    assert r.status == "ok", r.reason
    cols = [c for c in r.log.columns if c.startswith("diag.")]
    assert cols == _declared_columns(layout)
    assert not r.log[cols].isna().all().any()


class _Declared:
    """A controller whose declared layout is ``layout``; its diagnostics at step k are ``steps(k)``."""

    name, version = "declared-test", "1"

    def __init__(self, layout, steps):
        self.diagnostics_layout, self.steps, self.k = layout, steps, 0

    def reset(self, context, tasks, config):
        self.nj = context.robot.nj

    def compute(self, state, t):
        self.k += 1
        return Command(tau=np.zeros(self.nj), diagnostics=self.steps(self.k - 1))


def _run_declared(layout, steps):
    registry.register(_Declared.name, lambda: _Declared(layout, steps))
    try:
        return Run(short_variant("stand", 0.005), _Declared.name).execute()
    finally:
        registry.unregister(_Declared.name)


def test_a_declared_key_returned_late_has_its_column_from_the_start():
    r = _run_declared({"a": 0, "v": 2}, lambda k: {"a": float(k)} if k < 2 else {"a": float(k), "v": [k, -k]})
    assert r.status == "ok", r.reason
    assert list(r.log.filter(like="diag.").columns) == ["diag.a", "diag.v_0", "diag.v_1"]
    np.testing.assert_array_equal(r.log["diag.v_0"].to_numpy()[:3], [np.nan, np.nan, 2.0])


@pytest.mark.parametrize("layout, steps, needle", [
    ({"a": 0}, lambda k: {"b": 1.0}, "diagnostic 'b' is not in the controller's diagnostics_layout (a)"),
    ({"v": 3}, lambda k: {"v": [1.0, 2.0]}, "diagnostic 'v' has 2 values, declared with 3"),
    ({"v": 2}, lambda k: {"v": 1.0}, "diagnostic 'v' is a scalar, declared with 2 values"),
    ({"a": -1}, lambda k: {}, "diagnostics_layout must map diagnostic names to sizes"),
])
def test_a_broken_declaration_is_a_recorded_controller_error(layout, steps, needle):
    r = _run_declared(layout, steps)
    assert r.status == "controller_error" and needle in r.reason, r.reason
