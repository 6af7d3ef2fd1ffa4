"""The sweep's results on disk: an append-only journal and the tidy table built from it.

``rows.jsonl`` gets one JSON line per finished run, flushed and fsynced before the next result
is taken, so an interrupted sweep (killed client, lost worker, power cut) loses no finished run;
a torn last line is ignored when read back. ``table.parquet`` and ``table.csv`` (one row per run
of the current sweep, in sweep order) are rebuilt from it and replaced atomically
(``os.replace``), every few seconds while the sweep runs and at its end.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pandas as pd

from wbc.results.outputs import atomic_file, write_text

RETRY = ("worker_lost",)    # statuses that are not a result of the run: run again on resume


def _json_default(x):
    if hasattr(x, "item"):
        return x.item()
    raise TypeError(type(x))


def _clean(value):
    return None if isinstance(value, float) and not math.isfinite(value) else value


class SweepTable:
    def __init__(self, folder: Path | str):
        self.folder = Path(folder)
        self.journal = self.folder / "rows.jsonl"

    def write_manifest(self, spec, n_runs: int) -> None:
        """``sweep.json``: what the plots and the report need to read the table."""
        manifest = {"name": spec.name, "description": spec.description, "source": spec.source,
                    "scenarios": list(spec.scenarios), "controllers": list(spec.controllers),
                    "parameters": spec.parameters, "runs": n_runs}
        write_text(self.folder / "sweep.json", json.dumps(manifest, indent=2) + "\n")

    def finished(self) -> dict[str, dict]:
        """run_id -> row of every journal line that is a result (a later line wins)."""
        rows: dict[str, dict] = {}
        try:
            text = self.journal.read_text()
        except FileNotFoundError:
            return rows
        for line in text.splitlines():
            try:
                row = json.loads(line)
            except ValueError:              # the torn last line of an interrupted write
                continue
            if isinstance(row, dict) and "run_id" in row:
                if row.get("status") in RETRY:
                    rows.pop(row["run_id"], None)
                else:
                    rows[row["run_id"]] = row
        return rows

    def append(self, row: dict) -> dict:
        """Journal ``row``; return it as it will be read back (so fresh and resumed tables agree)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        # NaN is not JSON: written as null, read back as NaN by the table
        line = json.dumps({k: _clean(v) for k, v in row.items()}, default=_json_default)
        with open(self.journal, "a", encoding="utf-8") as fh:
            fh.write(line + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        return json.loads(line)

    def frame(self, runs, rows: dict[str, dict]) -> pd.DataFrame:
        """One row per run of ``runs`` that has a result, in sweep order; missing metrics NaN."""
        records = []
        for r in runs:
            row = rows.get(r.run_id)
            if row is not None:
                records.append({**row, **r.columns})    # duplicates of one run keep their own columns
        df = pd.DataFrame.from_records(records)
        for col in df.columns:                            # JSON null -> NaN in numeric columns
            if df[col].dtype == object and df[col].map(lambda v: v is None or isinstance(v, (int, float))
                                                       and not isinstance(v, bool)).all():
                df[col] = pd.to_numeric(df[col])
        return df

    def write(self, runs, rows: dict[str, dict]) -> pd.DataFrame:
        df = self.frame(runs, rows)
        self.folder.mkdir(parents=True, exist_ok=True)
        write_text(self.folder / "table.csv", df.to_csv(index=False))
        with atomic_file(self.folder / "table.parquet", "wb") as fh:
            df.to_parquet(fh, index=False)
        return df


def read_table(folder: Path | str) -> pd.DataFrame:
    """The table of a sweep folder (Parquet)."""
    return pd.read_parquet(Path(folder) / "table.parquet")
