"""``wbc curate``: copy the curated outputs of run folders into ``results/`` (the one command
that changes committed results).

Every other command writes run folders under ``--out`` (default ``runs/``, git-ignored). Curating
copies, per scenario, the comparison tables and figures (``compare.{csv,md}``, ``compare{,-log}.{png,svg,pdf}``) and,
per controller, what a reader needs without the log (``summary.json``, ``metadata.json``,
``fig3.*``, ``poster.png``), plus ``benchmark.{csv,md}``. It never copies logs, videos or
scenario dumps, and it never deletes a file of the destination: a figure that is not in the
source stays as it is. A curated table (``.md``) ends with the line ``made with mujoco X, pin Y,
numpy Z`` read from the ``metadata.json`` of the runs it lists (every version that differs between
them, with its count of runs): numbers move in their last digits with these versions.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import tempfile
from collections import Counter
from pathlib import Path

from wbc.errors import WbcError

SCENARIO_FILES = ("compare.csv", "compare.md", *(f"{stem}.{ext}" for stem in ("compare", "compare-log")
                                                  for ext in ("png", "svg", "pdf")))
RUN_FILES = ("summary.json", "metadata.json", "fig3.png", "fig3.svg", "fig3.pdf", "poster.png")
TOP_FILES = ("benchmark.csv", "benchmark.md")


MADE_WITH = "made with"
VERSIONS = (("mujoco", "mujoco"), ("pin", "pinocchio"), ("numpy", "numpy"))   # (shown as, metadata key)


def versions_line(metadata: list[dict]) -> str:
    """``made with mujoco X, pin Y, numpy Z`` of runs' metadata; a package whose version differs
    between runs lists each version with its count of runs (``pin 4.1.0 (59 runs) / 3.8.0 (6 runs)``).
    Empty without metadata."""
    parts = []
    for shown, key in VERSIONS:
        seen = Counter(str(m[key]) for m in metadata if m.get(key))
        if len(seen) == 1:
            parts.append(f"{shown} {next(iter(seen))}")
        elif seen:
            parts.append(f"{shown} " + " / ".join(f"{v} ({n} run{'s' * (n > 1)})" for v, n in seen.most_common()))
    return f"{MADE_WITH} {', '.join(parts)}" if parts else ""


def _table_metadata(csv_path: Path, runs: Path) -> list[dict]:
    """The metadata of the runs a table lists: ``runs/<scenario>/<controller>/metadata.json`` of
    the rows of ``csv_path`` (the runs beside the table when it has no scenario column)."""
    try:
        rows = list(csv.DictReader(csv_path.open(newline="")))
    except OSError:
        return []
    out = []
    for row in rows:
        folder = runs / row["scenario"] if row.get("scenario") else csv_path.parent
        try:
            out.append(json.loads((folder / row.get("controller", "") / "metadata.json").read_text()))
        except (OSError, ValueError, TypeError):
            continue
    return out


def _with_versions(table: Path, runs: Path) -> str | None:
    """The text of markdown ``table`` with its versions line (replacing an older one), or None."""
    line = versions_line(_table_metadata(table.with_suffix(".csv"), runs))
    if not line:
        return None
    lines = table.read_text().rstrip("\n").split("\n")
    while lines and (lines[-1].startswith(MADE_WITH) or not lines[-1].strip()):
        lines.pop()
    return "\n".join(lines) + f"\n\n{line}\n"


def _copy_atomic(src: Path, dst: Path, text: str | None = None) -> None:
    """``src`` (or ``text``, when given) to ``dst`` under a temporary name, renamed into place."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=dst.parent, prefix=f".{dst.name}.", suffix=".tmp")
    os.close(fd)
    try:
        if text is None:
            shutil.copyfile(src, tmp)
        else:
            Path(tmp).write_text(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, dst)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def curated_scenarios(dest: Path) -> list[str]:
    """Scenario folders ``dest`` already holds (what a bare ``wbc curate`` refreshes)."""
    if not dest.is_dir():
        return []
    return sorted(p.name for p in dest.iterdir() if p.is_dir() and not p.name.startswith("."))


def curate(source: Path | str = "runs", dest: Path | str = "results",
           scenarios: list[str] | None = None, force: bool = False) -> list[Path]:
    """Copy curated files from ``source`` to ``dest``; return the files written.

    ``scenarios`` default: those already curated in ``dest`` that ``source`` has. A named
    scenario that ``source`` lacks is an error (nothing is copied), and so is a table
    (``benchmark.*``, ``compare.*``) that lacks runs the curated one holds, unless ``force``
    (:func:`check_no_subset`)."""
    source, dest = Path(source), Path(dest)
    if not source.is_dir():
        raise WbcError(f"{source}: not a results folder (run `wbc compare` or `wbc benchmark` first)")
    if scenarios:
        missing = [s for s in scenarios if not (source / s).is_dir()]
        if missing:
            have = ", ".join(curated_scenarios(source)) or "none"
            raise WbcError(f"{source}: no run folders for {', '.join(missing)} (has: {have})")
        names = list(scenarios)
    else:
        names = [s for s in curated_scenarios(dest) if (source / s).is_dir()]
    pairs = [(source / f, dest / f) for f in TOP_FILES]
    for name in names:
        sdir = source / name
        pairs += [(sdir / f, dest / name / f) for f in SCENARIO_FILES]
        for run in sorted(p for p in sdir.iterdir() if p.is_dir() and not p.name.startswith(".")):
            if (run / "summary.json").is_file():
                pairs += [(run / f, dest / name / run.name / f) for f in RUN_FILES]
    if not force:
        check_no_subset(pairs)
    written = []
    for src, dst in pairs:
        if src.is_file() and src.resolve() != dst.resolve():
            _copy_atomic(src, dst, _with_versions(src, source) if src.suffix == ".md" else None)
            written.append(dst)
    return written


def table_runs(csv: Path) -> list[str]:
    """The runs of a curated table, ``scenario/controller`` per row (``controller`` alone when the
    table has no scenario column); [] when the file cannot be read as CSV."""
    import csv as csv_module

    try:
        with csv.open(newline="") as fh:
            rows = list(csv_module.DictReader(fh))
    except (OSError, UnicodeDecodeError, csv_module.Error):
        return []
    return [f"{r['scenario']}/{r.get('controller', '')}" if "scenario" in r else str(r.get("controller", ""))
            for r in rows]


def check_no_subset(pairs: list[tuple[Path, Path]]) -> None:
    """Refuse (one line) to replace a curated table (``benchmark.csv``/``compare.csv`` and its
    ``.md``) by one that lacks any of its runs, e.g. a one-controller compare or a subset
    benchmark over the full committed one; ``wbc curate --force`` replaces it anyway."""
    for src, dst in pairs:
        if dst.suffix != ".csv" or not (src.is_file() and dst.is_file()) or src.resolve() == dst.resolve():
            continue
        old, new = table_runs(dst), set(table_runs(src))
        lost = [r for r in old if r not in new]
        if lost:
            shown = ", ".join(lost[:3]) + (f" and {len(lost) - 3} more" if len(lost) > 3 else "")
            raise WbcError(f"{dst}: would replace {len(old)} runs by {len(new)} from {src} (missing: {shown}); "
                           f"nothing curated; rerun the missing runs or use `wbc curate --force`")
