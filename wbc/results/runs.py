"""The run folders of a results folder as entries: summary, metadata and the media a page shows
(``fig3.png``, ``poster.png``, ``video.mp4``), and the rows of ``benchmark.csv``. Every unreadable
file is a problem line, never an exception (files read by :mod:`wbc.results.store`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from wbc.errors import WbcError
from wbc.results.store import (METADATA, SUMMARY, ResultsError, check_summary, parse_json, read_bytes, snapshot)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@dataclass
class RunEntry:
    scenario: str
    controller: str
    path: Path
    summary: dict
    metadata: dict = field(default_factory=dict)
    log_path: Path | None = None       # log.parquet if present (read by the plot tasks only)
    hand: str = "right_hand"
    poster: bytes | None = None
    video: Path | None = None
    fig3: bytes | None = None          # the run's committed fig3.png, if any


def wall_hand(summary: dict) -> str:
    """The hand the metrics are about: the one with force metrics, else the first with position ones."""
    for suffix in (".force_err_rms_task", ".pos_err_rms_task"):
        hands = [k[: -len(suffix)] for k in summary if k.endswith(suffix)]
        if hands:
            return hands[0]
    return "right_hand"


def run_hand(run_dir: Path | str, robot=None) -> str:
    """The hand a run is about (Fig. 3 panels (a), (b), the ``hand.*`` metrics): its scenario's
    wall hand, the only hand that can carry a force task, from ``scenario.json``; else the
    first hand of the robot the folder embeds."""
    from wbc.results.store import read_scenario_raw, run_description

    wall = read_scenario_raw(run_dir).get("wall", {})
    if isinstance(wall, dict) and isinstance(wall.get("hand"), str):
        return wall["hand"]
    return (robot or run_description(run_dir)).hands[0].name


def _entry_hand(path: Path, summary: dict) -> str:
    """:func:`run_hand`, else (no ``scenario.json``: an old or partial folder) guessed from the summary."""
    try:
        return run_hand(path)
    except WbcError:
        return wall_hand(summary)


def load_entry(path: Path, problems: list[str]) -> RunEntry | None:
    """Read one run folder; append what is wrong to ``problems``; None if it has no usable summary."""
    scenario, controller = path.parent.name, path.name
    try:
        with snapshot(path, (SUMMARY, METADATA)) as files:     # both of the same run
            summary = check_summary(parse_json(read_bytes(files, path, SUMMARY, "a JSON object"), path / SUMMARY),
                                    path / SUMMARY)
            meta = files[METADATA].read() if files[METADATA] is not None else None
    except ResultsError as exc:             # missing, corrupt or mistyped: one line naming the file
        problems.append(f"{exc}; skipped")
        return None
    entry = RunEntry(scenario, controller, path, summary, hand=_entry_hand(path, summary))
    try:
        if meta is None:
            raise ResultsError(f"{path / METADATA}: missing (expected a JSON object)")
        entry.metadata = parse_json(meta, path / METADATA)
    except ResultsError as exc:
        problems.append(f"{exc} (versions unknown)")
    if (path / "log.parquet").exists():
        entry.log_path = path / "log.parquet"
    if (path / "fig3.png").exists():
        entry.fig3 = read_png(path / "fig3.png", problems)
    poster = path / "poster.png"
    if poster.exists():
        data = poster.read_bytes()
        if data.startswith(PNG_MAGIC):
            entry.poster = data
        else:
            problems.append(f"{path}: poster.png is not a PNG file; not shown")
    if (path / "video.mp4").exists():
        entry.video = path / "video.mp4"
    return entry


TUNE_FOLDERS = ("tune", "tuned")   # wbc tune's studies (OUT/tune) and curated overlays (results/tuned): not run folders


def scan(results_dir: Path | str) -> tuple[list[RunEntry], list[str]]:
    """Every run folder ``<results>/<scenario>/<controller>/`` (names starting with '.' and the
    studies of ``wbc tune`` in ``tune/`` and ``tuned/`` skipped)."""
    root = Path(results_dir)
    if not root.is_dir():
        raise WbcError(f"{root}: not a results folder")
    entries, problems = [], []
    for sdir in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")
                       and p.name not in TUNE_FOLDERS):
        runs = sorted(p for p in sdir.iterdir() if p.is_dir() and not p.name.startswith("."))
        if not runs and not any(sdir.glob("*.csv")):
            problems.append(f"{sdir}: no run folders")
        for rdir in runs:
            entry = load_entry(rdir, problems)
            if entry is not None:
                entries.append(entry)
    return entries, problems


def read_png(path: Path, problems: list[str]) -> bytes | None:
    """The bytes of a PNG file, or None (and a problem) when it is not one."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        problems.append(f"{path}: unreadable ({exc.strerror})")
        return None
    if not data.startswith(PNG_MAGIC):
        problems.append(f"{path}: not a PNG file; not shown")
        return None
    return data


def benchmark_rows(results_dir: Path, problems: list[str]) -> list[dict]:
    """The rows of ``results_dir/benchmark.csv`` (wall hand as ``hand.*``), [] if there is none."""
    path = results_dir / "benchmark.csv"
    if not path.is_file():
        return []
    try:
        df = pd.read_csv(path)
    except Exception as exc:  # noqa: BLE001 - an unreadable table is a reported problem
        problems.append(f"{path}: unreadable ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})")
        return []
    if not {"scenario", "controller"} <= set(df.columns):
        problems.append(f"{path}: no scenario/controller columns; not shown")
        return []
    return [{k: v for k, v in row.items() if not (isinstance(v, float) and math.isnan(v))}
            for row in df.to_dict("records")]
