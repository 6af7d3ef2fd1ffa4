"""The log and the summary of a run whose contacts change: per foot and per phase of the
scenario's schedule (:mod:`wbc.tasks.schedule`, resolved on the plant's initial sole poses).

Log columns (only when the schedule changes contacts): ``<foot>.phase`` (0 stance, 1 unload,
2 swing, 3 load), ``<foot>.swing_pos_err_<x|y|z>`` [m] and ``<foot>.swing_rot_err_<x|y|z>``
(``log3(R_des Rᵀ)``, world axes [rad]) of the sole against its planned trajectory, NaN outside
swing.

Summary keys (:func:`phase_summary`), per foot ``f``:

* ``f.swing_pos_err_rms_mm``, ``_max_mm``; ``f.swing_rot_err_rms_deg``, ``_max_deg``: the sole
  pose error over its swings;
* ``f.touchdown_impact``: the peak normal force over its load phases ÷ the robot's weight;
* ``f.stance_slip_max_mm``: the largest horizontal displacement of the sole while in contact
  (stance, unload, load), from where it was when that contact began (t = 0 or a touch-down);
* ``f.time_<phase>_s``: simulated time spent in each phase;

and ``support_cop_margin_min`` [m]: the least distance of the total CoP (of the active soles'
wrenches, on the plane of their mean height) to the edge of the convex hull of the active soles
(planned poses; negative: outside), over the steps with some load after the plant's first
steps (``CONTACT_WARMUP``, as ``cop_margin_min``). ``foot_drift_max`` is taken
over the contact periods only, from the start of each (:func:`contact_drift`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull

from wbc.tasks.base import AXES
from wbc.tasks.schedule import PHASES

CODE = {k: float(i) for i, k in enumerate(PHASES)}
SUPPORT_MIN_LOAD = 1.0          # [N] total normal force below which the support CoP is undefined


def phase_codes(schedule, i: int, t: np.ndarray) -> np.ndarray:
    """Phase code of foot ``i`` at every time of ``t``."""
    out = np.empty(len(t))
    for iv in schedule.intervals[i]:
        out[(t >= iv.start) & (t < iv.end)] = CODE[iv.kind]
    return out


def phase_columns(schedule, foot_names, t: np.ndarray, pos: np.ndarray, rot: np.ndarray) -> dict:
    """The log columns of the module docstring from the sole positions ``pos`` (N, nf, 3) and
    orientations ``rot`` (N, nf, 3, 3) at times ``t`` (N)."""
    cols = {}
    for i, f in enumerate(foot_names):
        code = phase_codes(schedule, i, t)
        cols[f"{f}.phase"] = code
        ep, er = np.full((len(t), 3), np.nan), np.full((len(t), 3), np.nan)
        for k in np.flatnonzero(code == CODE["swing"]):
            traj = schedule.at(i, float(t[k])).trajectory
            p, R = traj.pose(float(t[k]))
            ep[k] = p - pos[k, i]
            er[k] = pin.log3(R @ rot[k, i].T)
        for j, a in enumerate(AXES):
            cols[f"{f}.swing_pos_err_{a}"] = ep[:, j]
        for j, a in enumerate(AXES):
            cols[f"{f}.swing_rot_err_{a}"] = er[:, j]
    return cols


def _contact_starts(code: np.ndarray) -> np.ndarray:
    """Row index of the start of the contact period each row belongs to (-1 in swing)."""
    contact = code != CODE["swing"]
    start = np.full(len(code), -1)
    s = -1
    for k in range(len(code)):
        if contact[k]:
            if s < 0:
                s = k
            start[k] = s
        else:
            s = -1
    return start


def contact_drift(log, foot: str, horizontal: bool = False) -> float:
    """Largest sole displacement [m] while in contact from where the contact began (3-D, or
    horizontal)."""
    d = log[[f"{foot}.drift_{a}" for a in AXES]].to_numpy()
    start = _contact_starts(log[f"{foot}.phase"].to_numpy())
    rows = start >= 0
    if not rows.any():
        return float("nan")
    diff = d[rows] - d[start[rows]]
    if horizontal:
        diff = diff[:, :2]
    return float(np.max(np.linalg.norm(diff, axis=1)))


def _polygon_margin(points_xy: np.ndarray, cop: np.ndarray) -> np.ndarray:
    """Signed distance of each CoP (N, 2) to the edge of the convex hull of ``points_xy``
    (positive inside)."""
    eq = ConvexHull(points_xy).equations                 # n·x + b ≤ 0 inside, |n| = 1
    return -np.max(cop @ eq[:, :2].T + eq[:, 2], axis=1)


def support_cop_margin(log, schedule, facts, t: np.ndarray) -> float:
    """``support_cop_margin_min`` (module docstring) over ``log``."""
    feet = facts.foot_names
    half = [np.array(f.sole) / 2 for f in facts.description.feet]
    codes = np.stack([log[f"{f}.phase"].to_numpy() for f in feet], axis=1)
    active = codes != CODE["swing"]
    W = np.stack([log[[f"{f}.wrench_{w}" for w in ("fx", "fy", "fz", "mx", "my", "mz")]].to_numpy()
                  for f in feet], axis=1)                  # (N, nf, 6) on the robot, world axes, at the sole
    best = np.inf
    for key in {tuple(r) for r in active}:
        rows = np.flatnonzero((active == key).all(axis=1))
        idx = [i for i, a in enumerate(key) if a]
        if not idx or not len(rows):
            continue
        corners, centres = [], []
        for i in idx:
            iv = schedule.at(i, float(t[rows[0]]))
            c = np.asarray(iv.pos)
            centres.append(c)
            for sx in (-1, 1):
                for sy in (-1, 1):
                    corners.append(c + np.asarray(iv.rot) @ np.array([sx * half[i][0], sy * half[i][1], 0.0]))
        h = float(np.mean([c[2] for c in centres]))
        F = W[rows][:, idx, :3].sum(axis=1)
        M = np.zeros((len(rows), 3))
        for k, i in enumerate(idx):                       # moments about the world origin
            M += W[rows][:, i, 3:] + np.cross(np.asarray(centres[k]), W[rows][:, i, :3])
        loaded = F[:, 2] > SUPPORT_MIN_LOAD
        if not loaded.any():
            continue
        F, M = F[loaded], M[loaded]
        cop = np.column_stack([(h * F[:, 0] - M[:, 1]) / F[:, 2], (M[:, 0] + h * F[:, 1]) / F[:, 2]])
        best = min(best, float(np.min(_polygon_margin(np.array(corners)[:, :2], cop))))
    return best if np.isfinite(best) else float("nan")


def phase_summary(log, scenario, facts, t: np.ndarray, dt_row: float, warmup: float = 0.0) -> dict:
    """The per-phase summary keys of the module docstring."""
    out: dict = {}
    m = facts.mj_model
    weight = float(m.body_subtreemass[0] * np.linalg.norm(m.opt.gravity))
    for i, f in enumerate(facts.foot_names):
        code = log[f"{f}.phase"].to_numpy()
        swing = code == CODE["swing"]
        ep = np.linalg.norm(log[[f"{f}.swing_pos_err_{a}" for a in AXES]].to_numpy()[swing], axis=1)
        er = np.linalg.norm(log[[f"{f}.swing_rot_err_{a}" for a in AXES]].to_numpy()[swing], axis=1)
        nan = float("nan")
        out[f"{f}.swing_pos_err_rms_mm"] = float(np.sqrt(np.mean(ep**2))) * 1e3 if len(ep) else nan
        out[f"{f}.swing_pos_err_max_mm"] = float(np.max(ep)) * 1e3 if len(ep) else nan
        out[f"{f}.swing_rot_err_rms_deg"] = float(np.degrees(np.sqrt(np.mean(er**2)))) if len(er) else nan
        out[f"{f}.swing_rot_err_max_deg"] = float(np.degrees(np.max(er))) if len(er) else nan
        load = code == CODE["load"]
        fz = log[f"{f}.wrench_fz"].to_numpy()
        out[f"{f}.touchdown_impact"] = float(np.max(fz[load]) / weight) if load.any() else nan
        out[f"{f}.stance_slip_max_mm"] = contact_drift(log, f, horizontal=True) * 1e3
        for k in PHASES:             # rows but the last: each stands for one control period
            out[f"{f}.time_{k}_s"] = float(np.count_nonzero(code[:-1] == CODE[k]) * dt_row)
    settled = t >= warmup if t[-1] >= warmup else np.ones(len(t), dtype=bool)    # as cop_margin_min
    out["support_cop_margin_min"] = support_cop_margin(log[settled], facts.schedule(scenario), facts, t[settled])
    return out
