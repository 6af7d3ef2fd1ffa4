"""Per-step recording: diagnostics through the recorder's column plan equal the flattened names;
the wall spring is recomputed whenever the MuJoCo state it reads changes."""

from __future__ import annotations

import mujoco
import numpy as np

from wbc.model import Robot
from wbc.plant import Plant
from wbc.recorder import Recorder, flatten_diagnostics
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
