"""The one reader (and the JSON writer) of results folders.

``results/<scenario>/<controller>/`` holds ``log.parquet``, ``summary.json``, ``metadata.json``
and ``scenario.json``. Everything that loads a run folder (plot, video, report, benchmark,
compare) reads it here, so any corruption — a missing or empty file, a truncated parquet, JSON
that is garbage, binary or not an object — becomes one :class:`ResultsError` line naming the
file. JSON is written strictly (RFC 8259: no bare ``NaN``/``Infinity``): a non-finite number
becomes ``null`` and its key is listed under ``"undefined"`` (:func:`strict`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from wbc.errors import WbcError
from wbc.model.description import load_description

LOG, SUMMARY, METADATA, SCENARIO = "log.parquet", "summary.json", "metadata.json", "scenario.json"
UNDEFINED = "undefined"        # summary key: the metrics that are null because they are not defined


class ResultsError(WbcError):
    """A results file is missing or unreadable; the message names the file."""


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


# -- strict JSON -------------------------------------------------------------------------------
def strict(obj: Any, path: str = "", undefined: list[str] | None = None) -> Any:
    """A copy of ``obj`` valid as strict JSON: numpy scalars/arrays to Python, non-finite floats
    to None (their key paths appended to ``undefined``), other objects to ``str``."""
    if isinstance(obj, dict):
        return {str(k): strict(v, f"{path}.{k}" if path else str(k), undefined) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict(v, f"{path}[{i}]", undefined) for i, v in enumerate(obj)]
    if hasattr(obj, "tolist") and not isinstance(obj, (str, bytes)):
        return strict(obj.tolist(), path, undefined)
    if isinstance(obj, bool) or obj is None or isinstance(obj, (str, int)):
        return obj
    if isinstance(obj, float):
        if math.isfinite(obj):
            return obj
        if undefined is not None:
            undefined.append(path)
        return None
    return str(obj)


def dumps(obj: Any) -> str:
    """Strict JSON text (indent 2, trailing newline) of :func:`strict` ``(obj)``."""
    return json.dumps(strict(obj), indent=2, allow_nan=False) + "\n"


def summary_json(summary: dict) -> str:
    """A summary as strict JSON: undefined (NaN) metrics are null and listed under ``undefined``."""
    undefined: list[str] = []
    clean = strict(summary, "", undefined)
    if undefined:
        clean[UNDEFINED] = sorted(set(clean.get(UNDEFINED) or []) | set(undefined))
    return json.dumps(clean, indent=2, allow_nan=False) + "\n"


# -- reading -----------------------------------------------------------------------------------
def read_json(path: Path | str, what: str = "a JSON object") -> dict:
    """A JSON object file, or one ResultsError line naming it (missing, empty, binary, garbage,
    not an object)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ResultsError(f"{path}: missing (expected {what})") from None
    except OSError as exc:
        raise ResultsError(f"{path}: unreadable ({exc.strerror or _first_line(exc)})") from None
    if not data.strip():
        raise ResultsError(f"{path}: empty (expected {what})")
    try:
        value = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise ResultsError(f"{path}: not UTF-8 text (expected {what})") from None
    except ValueError as exc:
        raise ResultsError(f"{path}: not valid JSON ({_first_line(exc)})") from None
    if not isinstance(value, dict):
        raise ResultsError(f"{path}: expected {what}, got a JSON {type(value).__name__}")
    return value


def read_log(path: Path | str, columns: list[str] | None = None):
    """The run log (a DataFrame), or one ResultsError line naming the file."""
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise ResultsError(f"{path}: missing (expected the run log)")
    if path.stat().st_size == 0:
        raise ResultsError(f"{path}: empty (expected a parquet file)")
    try:
        return pd.read_parquet(path, columns=columns)
    except Exception as exc:  # noqa: BLE001 - pyarrow raises many types for a corrupt file
        raise ResultsError(f"{path}: not a readable parquet file ({_first_line(exc)})") from None


def log_columns(path: Path | str) -> list[str]:
    """Column names of a run log (its parquet schema), or one ResultsError line."""
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.is_file() or path.stat().st_size == 0:
        raise ResultsError(f"{path}: {'missing' if not path.is_file() else 'empty'} (expected a parquet file)")
    try:
        return list(pq.read_schema(path).names)
    except Exception as exc:  # noqa: BLE001
        raise ResultsError(f"{path}: not a readable parquet file ({_first_line(exc)})") from None


def check_run_dir(run_dir: Path | str) -> Path:
    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise ResultsError(f"{run_dir}: no such run folder")
    if not run_dir.is_dir():
        raise ResultsError(f"{run_dir}: not a folder (expected a run folder <scenario>/<controller>)")
    if not (run_dir / SUMMARY).exists():
        runs = sorted(p for p in run_dir.iterdir() if (p / SUMMARY).is_file())
        if runs:
            raise ResultsError(f"{run_dir}: a scenario folder, not a run folder; its run folders: "
                               + ", ".join(str(p) for p in runs))
    return run_dir


def check_summary(summary: dict, path: Path | str) -> dict:
    """``summary`` if its run fields, where present, have their types — ``status`` a non-empty
    string, ``t_end`` a finite number >= 0, ``reason`` a string, no metric a JSON object —
    else one ResultsError line naming the file and the key."""
    status, t_end = summary.get("status", "?"), summary.get("t_end", 0.0)
    if not isinstance(status, str) or not status:
        raise ResultsError(f"{path}: status: expected a run status (a string such as 'ok'), got {status!r}")
    if isinstance(t_end, bool) or not isinstance(t_end, (int, float)) or not math.isfinite(t_end) or t_end < 0:
        raise ResultsError(f"{path}: t_end: expected the run's end time (a number >= 0 [s]), got {t_end!r}")
    if not isinstance(summary.get("reason", ""), str):
        raise ResultsError(f"{path}: reason: expected a string, got {summary['reason']!r}")
    for key, value in summary.items():
        if isinstance(value, dict):
            raise ResultsError(f"{path}: {key}: expected a number, a string or null, got a JSON object")
    return summary


def read_run(run_dir: Path | str, log: bool = True) -> tuple[Any, dict, dict]:
    """(log DataFrame or None, summary (:func:`check_summary`), metadata) of a run folder; one
    ResultsError line on any corruption."""
    run_dir = check_run_dir(run_dir)
    summary = check_summary(read_json(run_dir / SUMMARY, "the run summary (a JSON object)"), run_dir / SUMMARY)
    meta = read_json(run_dir / METADATA, "the run metadata (a JSON object)")
    frame = read_log(run_dir / LOG) if log else None
    return frame, summary, meta


def read_scenario_raw(run_dir: Path | str) -> dict:
    return read_json(Path(run_dir) / SCENARIO, "the scenario of the run (a JSON object)")


def run_description(run_dir: Path | str):
    """The robot description a run folder embeds (``scenario.json``'s ``robot`` table): what
    plots, reports and replays use, so that no robot is looked up by name."""
    path = Path(run_dir) / SCENARIO
    robot = read_scenario_raw(run_dir).get("robot")
    if not isinstance(robot, dict):
        raise ResultsError(f"{path}: robot: expected the embedded robot description (written since robots "
                           f"are embedded; re-run the pair), got {robot!r}")
    meta_path = Path(run_dir) / METADATA
    want = read_json(meta_path, "the run metadata (a JSON object)").get("robot_hash") if meta_path.exists() else None
    if want is not None and robot.get("hash") != want:
        raise ResultsError(f"{path}: robot.hash: expected the robot the run was made with ({want}, "
                           f"{METADATA}), got {robot.get('hash')!r} (another run's scenario.json?)")
    return load_description(robot, path)
