"""The one reader (and the JSON writer) of results folders.

``results/<scenario>/<controller>/`` holds ``log.parquet``, ``summary.json``, ``metadata.json``
and ``scenario.json``. Everything that loads a run folder (plot, video, report, benchmark,
compare) reads it here, so any corruption — a missing or empty file, a truncated parquet, JSON
that is garbage, binary or not an object — becomes one :class:`ResultsError` line naming the
file. JSON is written strictly (RFC 8259: no bare ``NaN``/``Infinity``): a non-finite number
becomes ``null`` and its key is listed under ``"undefined"`` (:func:`strict`).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wbc.errors import WbcError
from wbc.model.description import load_description

LOG, SUMMARY, METADATA, SCENARIO = "log.parquet", "summary.json", "metadata.json", "scenario.json"
UNDEFINED = "undefined"        # summary key: the metrics that are null because they are not defined
SWAP_WAIT_S = 2.0              # [s] longest wait for a folder being swapped in (two-rename fallback)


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
def parse_json(data: bytes, path: Path | str, what: str = "a JSON object") -> dict:
    """The JSON object in ``data`` (the bytes of ``path``), or one ResultsError line naming it."""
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
    return parse_json(data, path, what)


# -- one consistent view of a run folder ---------------------------------------------------------
def _swapping(run_dir: Path) -> bool:
    """True while a writer holds a temporary name for ``run_dir`` beside it."""
    from wbc.results.outputs import TMP_PREFIX

    try:
        return any(n.startswith(TMP_PREFIX) and n.split("-", 3)[-1].startswith(run_dir.name)
                   for n in os.listdir(run_dir.parent))
    except OSError:
        return False


def _close(files: dict) -> None:
    for fh in files.values():
        if fh is not None:
            fh.close()


@contextlib.contextmanager
def snapshot(run_dir: Path | str, names: tuple[str, ...]) -> Iterator[dict[str, Any]]:
    """Open ``names`` of one run folder, all from the same folder: yields name -> binary file
    (or None where the folder has no such file). Every reader of a run folder goes through here.

    The files are opened relative to one descriptor of the folder; open files stay readable
    after a writer swaps a new folder in and removes the old one, so summary, metadata and log
    always belong to the same run. A file missing because the old folder was being removed is
    retried on the new folder; a folder missing between the two renames of a writer without an
    atomic exchange is waited for (at most ``SWAP_WAIT_S``)."""
    run_dir = Path(run_dir)
    deadline = time.monotonic() + SWAP_WAIT_S
    while True:
        try:
            dfd = os.open(run_dir, os.O_RDONLY | os.O_DIRECTORY)
        except FileNotFoundError:
            if time.monotonic() < deadline and _swapping(run_dir):
                time.sleep(0.002)
                continue
            raise ResultsError(f"{run_dir}: no such run folder") from None
        except NotADirectoryError:
            raise ResultsError(f"{run_dir}: not a folder (expected a run folder <scenario>/<controller>)") from None
        except OSError as exc:
            raise ResultsError(f"{run_dir}: unreadable ({exc.strerror or _first_line(exc)})") from None
        files: dict[str, Any] = {}
        try:
            for name in names:
                try:
                    files[name] = os.fdopen(os.open(name, os.O_RDONLY, dir_fd=dfd), "rb")
                except FileNotFoundError:
                    files[name] = None
                except IsADirectoryError:
                    raise ResultsError(f"{run_dir / name}: a folder (expected a file)") from None
            replaced = False
            if any(f is None for f in files.values()):
                try:
                    replaced = os.stat(run_dir).st_ino != os.fstat(dfd).st_ino
                except FileNotFoundError:
                    replaced = True
        except BaseException:
            _close(files)
            raise
        finally:
            os.close(dfd)
        if replaced and time.monotonic() < deadline:    # opened while a writer swapped it out: again
            _close(files)
            continue
        break
    try:
        yield files
    finally:
        _close(files)


def read_bytes(files: dict, run_dir: Path | str, name: str, what: str) -> bytes:
    """The bytes of ``name`` from a :func:`snapshot`, or one ResultsError line if it is missing."""
    fh = files.get(name)
    if fh is None:
        raise ResultsError(f"{Path(run_dir) / name}: missing (expected {what})")
    return fh.read()


def read_log(path: Path | str, columns: list[str] | None = None, select=None):
    """The run log (a DataFrame; ``columns``, or those ``select(names)`` picks from the names of
    this very file), or one ResultsError line naming the file."""
    path = Path(path)
    if path.is_dir():
        raise ResultsError(f"{path}: missing (expected the run log)")
    with snapshot(path.parent, (path.name,)) as files:
        fh = files[path.name]
        if fh is None:
            raise ResultsError(f"{path}: missing (expected the run log)")
        if os.fstat(fh.fileno()).st_size == 0:
            raise ResultsError(f"{path}: empty (expected a parquet file)")
        if select is not None:
            import pyarrow.parquet as pq

            try:
                columns = select(list(pq.read_schema(fh).names))
            except Exception as exc:  # noqa: BLE001
                raise ResultsError(f"{path}: not a readable parquet file ({_first_line(exc)})") from None
            fh.seek(0)
        return _parquet(fh, path, columns)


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


def _parquet(source, path: Path, columns: list[str] | None = None):
    import pandas as pd

    try:
        return pd.read_parquet(source, columns=columns)
    except Exception as exc:  # noqa: BLE001 - pyarrow raises many types for a corrupt file
        raise ResultsError(f"{path}: not a readable parquet file ({_first_line(exc)})") from None


@dataclass
class RunFiles:
    """What one run folder holds, all of the same run (:func:`load_run`)."""

    path: Path
    log: Any                    # DataFrame, or None when not asked for
    summary: dict
    metadata: dict
    scenario_bytes: bytes | None   # scenario.json as read with the rest, None if the folder has none

    def scenario(self) -> dict:
        """``scenario.json`` (the robot embedded), or one ResultsError line (missing or corrupt)."""
        what = "the scenario of the run (a JSON object)"
        if self.scenario_bytes is None:
            raise ResultsError(f"{self.path / SCENARIO}: missing (expected {what})")
        return parse_json(self.scenario_bytes, self.path / SCENARIO, what)


def load_run(run_dir: Path | str, log: bool = True) -> RunFiles:
    """Summary (:func:`check_summary`), metadata, scenario and (if ``log``) the log of a run
    folder, read from one :func:`snapshot`: the one reader of run folders. One ResultsError line
    on any corruption (a scenario folder given for a run folder names its run folders)."""
    run_dir = Path(run_dir)
    names = (SUMMARY, METADATA, SCENARIO, LOG) if log else (SUMMARY, METADATA, SCENARIO)
    with snapshot(run_dir, names) as files:
        if files[SUMMARY] is None:
            check_run_dir(run_dir)          # a scenario folder: says so, with its run folders
        what = "the run summary (a JSON object)"
        summary = check_summary(parse_json(read_bytes(files, run_dir, SUMMARY, what), run_dir / SUMMARY, what),
                                run_dir / SUMMARY)
        what = "the run metadata (a JSON object)"
        meta = parse_json(read_bytes(files, run_dir, METADATA, what), run_dir / METADATA, what)
        scenario = files[SCENARIO].read() if files[SCENARIO] is not None else None
        frame = None
        if log:
            fh = files[LOG]
            if fh is None:
                raise ResultsError(f"{run_dir / LOG}: missing (expected the run log)")
            if os.fstat(fh.fileno()).st_size == 0:
                raise ResultsError(f"{run_dir / LOG}: empty (expected a parquet file)")
            frame = _parquet(fh, run_dir / LOG)
    return RunFiles(run_dir, frame, summary, meta, scenario)


def read_run(run_dir: Path | str, log: bool = True) -> tuple[Any, dict, dict]:
    """(log DataFrame or None, summary, metadata) of a run folder, all of the same run
    (:func:`load_run`); one ResultsError line on any corruption."""
    run = load_run(run_dir, log)
    return run.log, run.summary, run.metadata


def read_scenario_raw(run_dir: Path | str) -> dict:
    return read_json(Path(run_dir) / SCENARIO, "the scenario of the run (a JSON object)")


def run_description(run_dir: Path | str, scenario: dict | None = None):
    """The robot description a run folder embeds (``scenario.json``'s ``robot`` table, or that of
    ``scenario`` already read with :func:`load_run`): what plots, reports and replays use, so
    that no robot is looked up by name."""
    path = Path(run_dir) / SCENARIO
    if scenario is None:
        scenario = read_scenario_raw(run_dir)
    robot = scenario.get("robot")
    if not isinstance(robot, dict):
        raise ResultsError(f"{path}: robot: expected the embedded robot description (written since robots "
                           f"are embedded; re-run the pair), got {robot!r}")
    meta_path = Path(run_dir) / METADATA
    want = read_json(meta_path, "the run metadata (a JSON object)").get("robot_hash") if meta_path.exists() else None
    if want is not None and robot.get("hash") != want:
        raise ResultsError(f"{path}: robot.hash: expected the robot the run was made with ({want}, "
                           f"{METADATA}), got {robot.get('hash')!r} (another run's scenario.json?)")
    return load_description(robot, path)
