"""The sweep's results on disk: an append-only journal and the tidy table built from it.

``rows.jsonl`` gets one JSON line per finished run, flushed and fsynced before the next result
is taken, so an interrupted sweep (killed client, lost worker, power cut) loses no finished run.
Read back, a line counts only if it is complete (ends with a newline) and is a JSON object with
a string ``run_id`` and ``status``; a torn last line is dropped, and cut off the file before the
next line is appended (so it never swallows that line). A failed write is one
:class:`~wbc.results.outputs.OutputError` line naming the journal. ``table.parquet`` and ``table.csv`` (one row per run
of the current sweep, in sweep order) are rebuilt from it and replaced atomically
(``os.replace``), every few seconds while the sweep runs and at its end.
"""

from __future__ import annotations

import errno
import json
import math
import os
from pathlib import Path

import pandas as pd

from wbc.results.outputs import OutputError, atomic_file, write_text

RETRY = ("worker_lost", "timeout")    # statuses that are not a result of the run: run again on resume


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

    def lines(self) -> tuple[list[dict], int]:
        """The valid journal rows in order, and the length [bytes] of the complete lines (what
        precedes a torn tail)."""
        try:
            data = self.journal.read_bytes()
        except FileNotFoundError:
            return [], 0
        end = data.rfind(b"\n") + 1                    # a last line without newline is torn
        rows = []
        for line in data[:end].splitlines():
            try:
                row = json.loads(line)
            except (ValueError, UnicodeDecodeError):
                continue
            if isinstance(row, dict) and isinstance(row.get("run_id"), str) and isinstance(row.get("status"), str):
                rows.append(row)
        return rows, end

    def finished(self) -> dict[str, dict]:
        """run_id -> row of every valid journal line that is a result (a later line wins)."""
        rows: dict[str, dict] = {}
        for row in self.lines()[0]:
            if row["status"] in RETRY:
                rows.pop(row["run_id"], None)
            else:
                rows[row["run_id"]] = row
        return rows

    def append(self, row: dict) -> dict:
        """Journal ``row`` (after cutting off a torn tail); return it as it will be read back (so
        fresh and resumed tables agree). A failed write is one OutputError line."""
        # NaN is not JSON: written as null, read back as NaN by the table
        line = json.dumps({k: _clean(v) for k, v in row.items()}, default=_json_default)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.journal, os.O_RDWR | os.O_APPEND | os.O_CREAT, 0o666)
            try:
                size = os.fstat(fd).st_size
                if size and os.pread(fd, 1, size - 1) != b"\n":    # a torn last line: cut it off
                    os.ftruncate(fd, self.lines()[1])
                data = line.encode() + b"\n"
                if os.write(fd, data) != len(data):
                    raise OSError(errno.EFBIG, "short write")
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError as exc:
            raise OutputError(f"{self.journal}: cannot write the sweep journal ({exc.strerror or exc}); "
                              f"the runs journaled before are kept, rerun the sweep to resume") from None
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
        """Rewrite ``table.csv`` and ``table.parquet`` (atomic); a failed write is one OutputError line."""
        df = self.frame(runs, rows)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            write_text(self.folder / "table.csv", df.to_csv(index=False))
            with atomic_file(self.folder / "table.parquet", "wb") as fh:
                df.to_parquet(fh, index=False)
        except OSError as exc:
            raise OutputError(f"{self.folder}: cannot write the sweep table ({exc.strerror or exc}); "
                              f"the journal rows.jsonl keeps every finished run") from None
        return df


def read_table(folder: Path | str) -> pd.DataFrame:
    """The table of a sweep folder (Parquet)."""
    return pd.read_parquet(Path(folder) / "table.parquet")
