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
        self.add_flat_diagnostics(row, flatten_diagnostics(diag))

    def add_flat_diagnostics(self, row: int, flat: dict[str, float]) -> None:
        if self.diag_columns is None:
            self.diag_columns = list(flat)
            self.diag_index = {c: i for i, c in enumerate(self.diag_columns)}
            self.diag = np.full((self.data.shape[0], len(flat)), np.nan)
        for k, v in flat.items():
            j = self.diag_index.get(k)
            if j is not None:
                self.diag[row, j] = v

    def frame(self) -> pd.DataFrame:
        df = pd.DataFrame(self.data[: self.n], columns=self.columns)
        if self.diag_columns:
            df = pd.concat([df, pd.DataFrame(self.diag[: self.n], columns=self.diag_columns)], axis=1)
        return df
