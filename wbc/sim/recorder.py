"""Per-step log of a run: the plant's raw signals in preallocated arrays during the run, the
log's named columns computed from them over the whole run afterwards (:meth:`Recorder.frame`).

Recorded per control step (plant truth, as MuJoCo gives it): time, subtree CoM, linear velocity
and angular momentum of the base subtree, every site's position and orientation, the
free-joint blocks of each sole's constraint force and site Jacobian, the measured hand forces,
the task references (CoM, hand position and force), τ, qpos, qvel, base height, the two step
timings and the controller's diagnostics. Derived after the run: the CoM, hand and force errors,
linear momentum m·v, sole drift, sole wrench (:func:`wbc.sim.plant.sole_wrenches`), CoP margin and
friction ratio (:func:`wbc.tasks.contact_wrench.foot_support`), θ̇ in Pinocchio joint order. The time of
``tasks.update`` alone (``time_tasks_us``, part of ``time_control_us``) stays in ``raw`` for
``wbc timing``; it is not a log column.

``qpos_<i>`` are the plant's MuJoCo ``qpos`` (index i, MuJoCo order: free joint x y z qw qx qy
qz, then the hinges), so a run can be replayed exactly (``wbc video``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from wbc.sim.phases import phase_columns
from wbc.sim.plant import sole_wrenches
from wbc.tasks.base import AXES
from wbc.tasks.contact_wrench import foot_support

WRENCH = ("fx", "fy", "fz", "mx", "my", "mz")
TIMING_COLUMNS = ("time_state_us", "time_control_us")


def log_columns(robot) -> list[str]:
    """Column names of a run log (before controller diagnostics)."""
    cols = ["t"]
    cols += [f"com_{a}" for a in AXES] + [f"com_des_{a}" for a in AXES] + [f"com_err_{a}" for a in AXES]
    cols += [f"p_{a}" for a in AXES] + [f"l_{a}" for a in AXES]
    for h in robot.hand_names:
        for q in ("pos", "pos_des", "pos_err", "force", "force_des", "force_err"):
            cols += [f"{h}.{q}_{a}" for a in AXES]
    for f in robot.foot_names:
        cols += [f"{f}.drift_{a}" for a in AXES] + [f"{f}.wrench_{w}" for w in WRENCH]
        cols += [f"{f}.cop_margin", f"{f}.friction_ratio"]
    cols += [f"dq.{j}" for j in robot.joint_names] + [f"tau.{j}" for j in robot.joint_names]
    cols += ["base_z"] + [f"qpos_{i}" for i in range(robot.nq)]
    cols += list(TIMING_COLUMNS)
    return cols


GATHERED = ("t", "com", "com_des", "linvel", "angmom", "site_pos", "hand_pos_des", "hand_force",
            "hand_force_des", "site_rot", "base_z", "tau", "qpos", "qvel")


def raw_shapes(robot, n_sites: int) -> dict[str, tuple[int, ...]]:
    """Name → per-row shape of every raw signal. The :data:`GATHERED` ones come first, in that
    order (one ``concatenate`` per step writes them, :attr:`Recorder.gathered`); τ, qpos, qvel are
    adjacent (one finiteness check)."""
    nh, nf = len(robot.hand_names), len(robot.foot_names)
    return {"t": (), "com": (3,), "com_des": (3,), "linvel": (3,), "angmom": (3,),
            "site_pos": (n_sites, 3), "hand_pos_des": (nh, 3), "hand_force": (nh, 3),
            "hand_force_des": (nh, 3), "site_rot": (n_sites, 9), "base_z": (),
            "tau": (robot.nj,), "qpos": (robot.nq,), "qvel": (robot.nv,),
            "foot_qfrc": (nf, 6), "foot_jac": (nf, 6, 6),
            "time_state_us": (), "time_control_us": (), "time_tasks_us": ()}


@dataclass(frozen=True)
class LogConstants:
    """What the derived columns need beside the raw signals: base subtree mass [kg], force
    selection S (nh, 3) of each hand, sole site positions at t = 0 (nf, 3) [m], sole half sizes
    (nf, 2) [m], the joint velocity maps of the bridge (MuJoCo dof ``mj_jv[k]`` is Pinocchio
    ``v[pin_jv[k]]``), the number of MuJoCo sites (all are recorded, no gather per step) and the
    hand and sole site ids."""

    mass: float
    hand_S: np.ndarray
    foot0: np.ndarray
    half_sizes: np.ndarray
    mj_jv: np.ndarray
    pin_jv: np.ndarray
    n_sites: int
    hand_sites: np.ndarray
    foot_sites: np.ndarray
    schedule: Any = None          # the contact schedule on the plant's initial soles (None: none)


def flatten_diagnostics(diag: dict) -> dict[str, float]:
    out = {}
    for key, value in diag.items():
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            out[f"diag.{key}"] = float(arr)
        else:
            for i, x in enumerate(arr.ravel()):
                out[f"diag.{key}_{i}"] = float(x)
    return out


class Recorder:
    """Raw signals per row (``raw[name][row] = …``, shapes :func:`raw_shapes`, views of one
    array allocated once); controller diagnostics columns are fixed by the first step."""

    def __init__(self, robot, n_rows: int, constants: LogConstants | None = None):
        self.robot, self.constants = robot, constants
        self.columns = log_columns(robot)
        shapes = raw_shapes(robot, constants.n_sites if constants else len(robot.hand_names) + len(robot.foot_names))
        width = {k: int(np.prod(shape)) for k, shape in shapes.items()}
        self._raw = np.full((n_rows, sum(width.values())), np.nan)
        self.raw: dict[str, np.ndarray] = {}
        start = 0
        for key, shape in shapes.items():
            self.raw[key] = self._raw[:, start:start + width[key]].reshape((n_rows, *shape))
            start += width[key]
        n_gathered = sum(width[k] for k in GATHERED)
        self.gathered = self._raw[:, :n_gathered]          # the GATHERED signals of each row
        n_plant = width["tau"] + width["qpos"] + width["qvel"]
        self.plant_block = self._raw[:, n_gathered - n_plant:n_gathered]   # τ, qpos, qvel: one finiteness check
        self.diag_columns: list[str] | None = None
        self.diag = None
        self.n = 0

    def declare(self, layout: dict[str, int]) -> None:
        """Fix the diagnostics columns before the first step from a controller's declared
        ``diagnostics_layout`` (key → size, 0 = a scalar): ``diag.<key>`` or ``diag.<key>_<i>``, in
        the declared order; each step then writes each value with one copy (a declared key a step
        does not return stays NaN in that row)."""
        cols = [f"diag.{k}" if n == 0 else f"diag.{k}_{i}" for k, n in layout.items()
                for i in range(max(n, 1))]
        self.diag_columns = cols
        self.diag_index = {c: i for i, c in enumerate(cols)}
        self.diag = np.full((self._raw.shape[0], len(cols)), np.nan)
        self._plan, start = {}, 0
        for key, n in layout.items():
            self._plan[key] = (start, n)
            start += max(n, 1)

    def add_diagnostics(self, row: int, diag: dict) -> None:
        """Write one step's diagnostics into ``row``. Without a declared layout (:meth:`declare`)
        the first call fixes the columns (the
        flattened names of :func:`flatten_diagnostics`) and, per key, where its values go; later
        steps copy each value there without formatting names. A key whose shape changed, or one
        not seen at the first step, goes through the flattened names (values without a column
        are dropped)."""
        if self.diag_columns is None:
            flat = flatten_diagnostics(diag)
            self.diag_columns = list(flat)
            self.diag_index = {c: i for i, c in enumerate(self.diag_columns)}
            self.diag = np.full((self._raw.shape[0], len(flat)), np.nan)
            self._plan = self._diagnostics_plan(diag)
        out, plan = self.diag[row], self._plan
        for key, value in diag.items():
            where = plan.get(key)
            if where is not None:
                start, size = where
                if size == 0:                           # a scalar
                    if type(value) is float:
                        out[start] = value
                        continue
                    arr = np.asarray(value, dtype=float)
                    if arr.ndim == 0:
                        out[start] = float(arr)
                        continue
                else:
                    arr = np.asarray(value, dtype=float)
                    if arr.ndim and arr.size == size:
                        out[start:start + size] = arr.ravel()
                        continue
            for k, v in flatten_diagnostics({key: value}).items():
                j = self.diag_index.get(k)
                if j is not None:
                    out[j] = v

    def _diagnostics_plan(self, diag: dict) -> dict[str, tuple[int, int]]:
        """key -> (first column, size; 0 = a scalar) for keys whose columns are contiguous."""
        plan = {}
        for key, value in diag.items():
            arr = np.asarray(value, dtype=float)
            names = ([f"diag.{key}"] if arr.ndim == 0
                     else [f"diag.{key}_{i}" for i in range(arr.size)])
            cols = [self.diag_index.get(n) for n in names]
            if cols and None not in cols and cols == list(range(cols[0], cols[0] + len(cols))):
                plan[key] = (cols[0], 0 if arr.ndim == 0 else arr.size)
        return plan

    def frame(self) -> pd.DataFrame:
        """The log: the columns of :func:`log_columns` from the first ``n`` raw rows (derived ones
        computed here, vectorised), then the diagnostics columns."""
        n, c, robot = self.n, self.constants, self.robot
        raw = {k: v[:n] for k, v in self.raw.items()}
        nh, nf = len(robot.hand_names), len(robot.foot_names)
        diag_cols = self.diag_columns or []
        # one column-major block (a column per row), handed to pandas without a copy
        out = np.empty((len(self.columns) + len(diag_cols), n))
        at = 0

        def put(*parts):
            nonlocal at
            for part in parts:
                part = part.reshape(n, int(np.prod(part.shape[1:])))
                out[at:at + part.shape[1]] = part.T
                at += part.shape[1]

        put(raw["t"], raw["com"], raw["com_des"], raw["com_des"] - raw["com"], c.mass * raw["linvel"], raw["angmom"])
        for i in range(nh):
            pos, pos_des = raw["site_pos"][:, c.hand_sites[i]], raw["hand_pos_des"][:, i]
            f, f_des = raw["hand_force"][:, i], raw["hand_force_des"][:, i]
            put(pos, pos_des, pos_des - pos, f, f_des, c.hand_S[i] * (f_des - f))
        wrenches = sole_wrenches(raw["foot_qfrc"], raw["foot_jac"])
        for i in range(nf):
            sid = c.foot_sites[i]
            margin, ratio = foot_support(wrenches[:, i], raw["site_rot"][:, sid].reshape(n, 3, 3), c.half_sizes[i])
            put(raw["site_pos"][:, sid] - c.foot0[i], wrenches[:, i], margin, ratio)
        out[at + c.pin_jv - 6] = raw["qvel"][:, c.mj_jv].T           # θ̇ in Pinocchio joint order
        at += robot.nj
        put(raw["tau"], raw["base_z"], raw["qpos"], raw["time_state_us"], raw["time_control_us"])
        if diag_cols:
            put(self.diag[:n])
        if at != len(out):
            raise RuntimeError(f"log assembly wrote {at} of {len(out)} columns")
        df = pd.DataFrame(out.T, columns=self.columns + diag_cols, copy=False)
        if c is not None and c.schedule is not None and c.schedule.changes:
            extra = phase_columns(c.schedule, robot.foot_names, raw["t"], raw["site_pos"][:, c.foot_sites],
                                  raw["site_rot"][:, c.foot_sites].reshape(n, len(c.foot_sites), 3, 3))
            df = pd.concat([df, pd.DataFrame(extra)], axis=1)
        return df
