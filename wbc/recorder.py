"""Per-step log of a run: a preallocated float array with named columns, turned into a DataFrame.

``qpos_<i>`` are the plant's MuJoCo ``qpos`` (index i, MuJoCo order: free joint x y z qw qx qy
qz, then the hinges), so a run can be replayed exactly (``wbc video``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

AXES = ("x", "y", "z")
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
    cols += ["base_z"] + [f"qpos_{i}" for i in range(robot.model.nq)]
    cols += list(TIMING_COLUMNS)
    return cols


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
    """Rows are written by slices; controller diagnostics columns are fixed by the first step."""

    def __init__(self, robot, n_rows: int):
        self.columns = log_columns(robot)
        self.index = {c: i for i, c in enumerate(self.columns)}
        self.data = np.full((n_rows, len(self.columns)), np.nan)
        self.diag_columns: list[str] | None = None
        self.diag = None
        self.n = 0

    def slice(self, first: str, count: int) -> slice:
        i = self.index[first]
        return slice(i, i + count)

    def add_diagnostics(self, row: int, diag: dict) -> None:
        """Write one step's diagnostics into ``row``. The first call fixes the columns (the
        flattened names of :func:`flatten_diagnostics`) and, per key, where its values go; later
        steps copy each value there without formatting names. A key whose shape changed, or one
        not seen at the first step, goes through the flattened names (values without a column
        are dropped)."""
        if self.diag_columns is None:
            flat = flatten_diagnostics(diag)
            self.diag_columns = list(flat)
            self.diag_index = {c: i for i, c in enumerate(self.diag_columns)}
            self.diag = np.full((self.data.shape[0], len(flat)), np.nan)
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
        df = pd.DataFrame(self.data[: self.n], columns=self.columns)
        if self.diag_columns:
            df = pd.concat([df, pd.DataFrame(self.diag[: self.n], columns=self.diag_columns)], axis=1)
        return df
