"""Contacts that change in the plant and in the summary: a welded foot is released in swing and
welded again where it touched down; terrain boxes are MuJoCo geoms; the per-phase metrics, the
support polygon's CoP margin and the energy integrals. Short runs (0.3 s) on HOAP-2."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from tests.conftest import scenario_variant
from wbc.model import Robot
from wbc.sim.phases import _polygon_margin
from wbc.sim.plant import Plant
from wbc.sim.runner import Run

SHIFT = 0.005        # [m] the swing's touch-down, forward of the lift-off pose
PHASES = [{"kind": "unload", "start": 0.02, "end": 0.05},
          {"kind": "swing", "start": 0.05, "end": 0.15, "target": [SHIFT, 0.0, 0.0], "apex": 0.003},
          {"kind": "load", "start": 0.15, "end": 0.2}]


def _short_lift(raw, mode="weld"):
    raw["duration"] = 0.3
    raw["feet"]["mode"] = mode
    raw["contacts"] = {"right_foot": {"phases": PHASES}}


@pytest.fixture(scope="module")
def weld_run():
    """qp on stand with welded feet, the right foot stepping 5 mm forward over 0.05-0.15 s; the
    engine, its result and the plant's right weld and anchor."""
    run = Run(scenario_variant("stand", _short_lift), "qp")
    result, engine = run.stepped()
    return run, result, engine


def test_a_welded_foot_is_released_in_swing_and_welded_where_it_touched_down(weld_run):
    run, result, engine = weld_run
    assert result.status == "ok", result.reason
    log, plant = result.log, run.plant
    t = log["t"].to_numpy()
    swing = (t > 0.05) & (t < 0.15)       # the row at 0.05 holds the force of the step before it
    assert not log.loc[swing, [f"right_foot.wrench_{w}" for w in ("fx", "fy", "fz", "mx", "my", "mz")]].to_numpy().any()
    assert (log.loc[t >= 0.17, "right_foot.wrench_fz"] > 1.0).all()        # loaded again
    assert plant.data.eq_active[plant.foot_eqs[0]] == 1 and plant.data.eq_active[plant.foot_eqs[1]] == 1
    anchor = plant.model.site_pos[plant.foot_anchors[0]]
    drift = log[[f"right_foot.drift_{a}" for a in "xyz"]].to_numpy()
    at_touchdown = drift[np.searchsorted(t, 0.15)] + run.facts.sole_pos0[0]
    np.testing.assert_allclose(anchor, at_touchdown, atol=2e-4)          # welded where it touched down ...
    assert anchor[0] - run.facts.sole_pos0[0][0] == pytest.approx(SHIFT, abs=5e-4)   # ... 5 mm ahead
    after = drift[t >= 0.2] + run.facts.sole_pos0[0]
    assert np.abs(after - anchor).max() < 2e-5                          # and held there
    assert np.abs(drift[t < 0.05]).max() < 1e-5                          # the left weld never let go
    assert result.summary["foot_drift_max"] < 1e-4                      # stance only: the swing is not drift


def test_phase_metrics_of_a_run(weld_run):
    """Phase times, swing errors against the planned sole path, the touch-down load, and
    ∫|τᵀθ̇|dt, ∫‖τ‖²dt recomputed from the log."""
    run, result, _ = weld_run
    s, log = result.summary, result.log
    assert s["right_foot.time_swing_s"] == pytest.approx(0.1, abs=1e-9)
    assert s["right_foot.time_unload_s"] == pytest.approx(0.03, abs=1e-9)
    assert s["right_foot.time_load_s"] == pytest.approx(0.05, abs=1e-9)
    assert s["left_foot.time_stance_s"] == pytest.approx(0.3, abs=1e-9)
    assert 0.0 < s["right_foot.swing_pos_err_rms_mm"] <= s["right_foot.swing_pos_err_max_mm"] < 3.0
    assert np.isnan(s["left_foot.swing_pos_err_max_mm"])
    weight = run.plant_robot.mass * 9.81
    assert s["right_foot.touchdown_impact"] == pytest.approx(
        log.loc[log["right_foot.phase"] == 3, "right_foot.wrench_fz"].max() / weight, rel=1e-3)
    # the log's swing error is the sole against the planned trajectory, evaluated here afresh
    tr = run.facts.schedule(run.scenario).at(0, 0.1).trajectory
    k = int(np.searchsorted(log["t"], 0.1))
    p = log.loc[k, [f"right_foot.drift_{a}" for a in "xyz"]].to_numpy() + run.facts.sole_pos0[0]
    np.testing.assert_allclose(log.loc[k, [f"right_foot.swing_pos_err_{a}" for a in "xyz"]].to_numpy(),
                               tr.pose(0.1)[0] - p, atol=1e-12)
    joints = run.facts.joint_names
    tau, dq = log[[f"tau.{j}" for j in joints]].to_numpy()[:-1], log[[f"dq.{j}" for j in joints]].to_numpy()[:-1]
    assert s["energy_abs_J"] == pytest.approx(np.abs((tau * dq).sum(axis=1)).sum() * 0.001, rel=1e-12)
    assert s["effort_tau_sq"] == pytest.approx((tau**2).sum() * 0.001, rel=1e-12)
    assert -0.005 < s["support_cop_margin_min"] < 0.05    # welds may hold a CoP just outside the polygon


def test_support_polygon_margin():
    """Signed distance of CoPs to the hull of two 0.1 × 0.06 m soles 0.08 m apart (inside > 0)."""
    corners = np.array([[x, y] for cy in (-0.04, 0.04) for x in (-0.05, 0.05) for y in (cy - 0.03, cy + 0.03)])
    cops = np.array([[0.0, 0.0], [0.04, 0.0], [0.0, 0.06], [0.06, 0.0]])
    np.testing.assert_allclose(_polygon_margin(corners, cops), [0.05, 0.01, 0.01, -0.01], atol=1e-12)


def test_terrain_boxes_are_geoms_the_feet_touch():
    """A ``[[terrain]]`` box: a MuJoCo box of the given centre, half sizes and rotation, with the
    floor's friction for feet in contact; a ray from above meets its top face."""
    def mutate(raw):
        _short_lift(raw, mode="contact")
        raw["terrain"] = [{"center": [0.1, 0.0, 0.005], "half_size": [0.05, 0.1, 0.005], "rotation": [0.0, 0.1, 0.0]}]

    sc = scenario_variant("stand", mutate)
    robot = Robot("hoap2")
    plant = Plant(sc, robot, robot.configuration(sc.initial.joints))
    m, d = plant.model, plant.data
    g = m.geom("terrain_0").id
    np.testing.assert_allclose(m.geom_size[g], [0.05, 0.1, 0.005])
    np.testing.assert_allclose(d.geom_xmat[g].reshape(3, 3), pin.exp3(np.array([0.0, 0.1, 0.0])), atol=1e-12)
    assert m.geom_friction[g][0] == pytest.approx(sc.feet.friction) and m.geom_conaffinity[g] == 1
    geomid = np.zeros(1, dtype=np.int32)
    dist = mujoco.mj_ray(m, d, np.array([0.1, 0.0, 1.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
    assert geomid[0] == g
    assert 1.0 - dist == pytest.approx(0.005 + 0.005 / np.cos(0.1), abs=1e-9)      # the tilted top face


def test_the_scenario_hash_covers_the_schedule_and_the_terrain():
    base = scenario_variant("stand", _short_lift)
    later = scenario_variant("stand", lambda raw: (_short_lift(raw), raw["contacts"]["right_foot"]["phases"][2]
                                                   .update(end=0.21)))
    boxed = scenario_variant("stand", lambda raw: (_short_lift(raw), raw.update(
        terrain=[{"center": [0.1, 0.0, 0.005], "half_size": [0.05, 0.1, 0.005]}])))
    assert len({base.hash, later.hash, boxed.hash, scenario_variant("stand").hash}) == 4
    assert later.contacts[0].phases[2].end == 0.21 and boxed.terrain[0].half_size == (0.05, 0.1, 0.005)
