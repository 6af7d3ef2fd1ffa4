"""Walking metrics of a run (docs/walking.md, "Metrics"): what the plant did against the scenario's
walk, from the log's plant signals (sole displacements, sole wrenches, torques and joint rates) and
the walk's plan, never from anything a controller can write.

- ``walk_distance_planned`` / ``walk_distance`` [m]: horizontal distance between the midpoints of
  the two soles at the start and at the end, planned (final footholds) and measured;
- ``footstep_err_final_max`` [m]: the largest horizontal distance between a sole's final measured
  centre and its planned final foothold;
- ``zmp_err_rms`` / ``zmp_err_max`` [m]: the measured ZMP (the centre of pressure of both soles,
  Σ f_z,i p_i / Σ f_z,i with p_i = s_i + (−m_y, m_x)/f_z,i on each sole, world axes) against the
  walk's ZMP reference (W11), over the steps where the soles carry at least half the weight;
- ``cost_of_transport`` [-]: ``energy_abs_J / (m g walk_distance)`` (NaN if the robot did not move).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from wbc.tasks.base import AXES

GRAVITY = 9.81
LOADED = 0.5          # the ZMP is compared where the soles carry at least this fraction of the weight


def _mid(points: list[np.ndarray]) -> np.ndarray:
    return np.mean(points, axis=0)


def walk_summary(log: pd.DataFrame, scenario, robot, energy: float) -> dict:
    """The walking metrics of the module docstring (an empty dict without a walk)."""
    setup = getattr(scenario, "walk", None)
    if setup is None or log.empty:
        return {}
    walk = setup.walk
    feet = robot.foot_names
    sole0 = {f: np.array([walk.initial[f].x, walk.initial[f].y, walk.initial[f].z]) for f in feet}
    drift = {f: log[[f"{f}.drift_{a}" for a in AXES]].to_numpy() for f in feet}
    planned = walk.footholds()
    start = _mid([sole0[f][:2] for f in feet])
    end_planned = _mid([np.array([planned[f].x, planned[f].y]) for f in feet])
    end_measured = _mid([sole0[f][:2] + drift[f][-1, :2] for f in feet])
    out = {"walk_distance_planned": float(np.linalg.norm(end_planned - start)),
           "walk_distance": float(np.linalg.norm(end_measured - start))}
    out["footstep_err_final_max"] = max(
        float(np.linalg.norm(sole0[f][:2] + drift[f][-1, :2] - [planned[f].x, planned[f].y])) for f in feet)
    t = log["t"].to_numpy()
    fz = np.stack([log[f"{f}.wrench_fz"].to_numpy() for f in feet], axis=1)              # (N, feet)
    mx = np.stack([log[f"{f}.wrench_mx"].to_numpy() for f in feet], axis=1)
    my = np.stack([log[f"{f}.wrench_my"].to_numpy() for f in feet], axis=1)
    sx = np.stack([sole0[f][0] + drift[f][:, 0] for f in feet], axis=1)
    sy = np.stack([sole0[f][1] + drift[f][:, 1] for f in feet], axis=1)
    mass = float(np.sum(robot.mj_model.body_mass))
    total = fz.sum(axis=1)
    loaded = total >= LOADED * mass * GRAVITY
    if loaded.any():
        with np.errstate(divide="ignore", invalid="ignore"):
            zx = (fz * sx - my).sum(axis=1) / total          # f_z (s_x − m_y / f_z) summed over soles
            zy = (fz * sy + mx).sum(axis=1) / total
        ref = walk.zmp_ref.sampled(t)
        err = np.hypot(zx - ref[:, 0], zy - ref[:, 1])[loaded]
        out["zmp_err_rms"] = float(np.sqrt(np.mean(err * err)))
        out["zmp_err_max"] = float(np.max(err))
    else:
        out["zmp_err_rms"] = out["zmp_err_max"] = float("nan")
    d = out["walk_distance"]
    out["cost_of_transport"] = float(energy / (mass * GRAVITY * d)) if d > 1e-6 else float("nan")
    return out
