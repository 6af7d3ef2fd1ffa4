"""``wbc curate``: copy the curated outputs of run folders into ``results/`` (the one command
that changes committed results).

Every other command writes run folders under ``--out`` (default ``runs/``, git-ignored). Curating
copies, per scenario, the comparison tables and figures (``compare.{csv,md}``, ``compare{,-log}.{png,svg,pdf}``) and,
per controller, what a reader needs without the log (``summary.json``, ``metadata.json``,
``fig3.*``, ``poster.png``), plus ``benchmark.{csv,md}``; and per ``wbc tune`` study
``OUT/tune/<name>/<controller>/`` its overlay as ``results/tuned/<name>/<controller>.toml`` (what
``--tuned results/tuned`` applies) beside its ``tune.json``, ``trials.csv`` and figures. It never copies logs, videos or
scenario dumps, and it never deletes a file of the destination: a figure that is not in the
source stays as it is. A curated table (``.md``) ends with the line ``made with mujoco X, pin Y,
numpy Z`` read from the ``metadata.json`` of the runs it lists (every version that differs between
them, with its count of runs): numbers move in their last digits with these versions.
"""

from __future__ import annotations

import csv
import json
from collections import Counter
from pathlib import Path

from wbc.errors import WbcError
from wbc.results.outputs import CURATED_MARKER, SLUG, OutputError, check_slug, confine, write_bytes, write_text
from wbc.results.store import snapshot

SCENARIO_FILES = ("compare.csv", "compare.md", *(f"{stem}.{ext}" for stem in ("compare", "compare-log")
                                                  for ext in ("png", "svg", "pdf")))
RUN_FILES = ("summary.json", "metadata.json", "fig3.png", "fig3.svg", "fig3.pdf", "poster.png")
TOP_FILES = ("benchmark.csv", "benchmark.md")
STUDY_FILES = ("tune.json", "trials.csv", "history.png", "importances.png", "pareto.png")
OVERLAY = "tuned.toml"          # OUT/tune/<name>/<controller>/tuned.toml -> results/tuned/<name>/<controller>.toml
MARKER_TEXT = "Curated results: written by `wbc curate` only (run, compare, benchmark and sweep refuse it as --out).\n"


def _real_dirs(folder: Path) -> list[Path]:
    """Visible sub-folders of ``folder`` that are folders themselves (symbolic links skipped)."""
    return sorted(p for p in folder.iterdir() if p.is_dir() and not p.is_symlink() and not p.name.startswith("."))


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


def _with_versions(data: bytes, csv_path: Path, runs: Path) -> bytes:
    """The markdown table ``data`` with the versions line of the runs of its ``csv_path``
    (replacing an older one); ``data`` unchanged when their metadata cannot be read."""
    line = versions_line(_table_metadata(csv_path, runs))
    if not line:
        return data
    lines = data.decode("utf-8").rstrip("\n").split("\n")
    while lines and (lines[-1].startswith(MADE_WITH) or not lines[-1].strip()):
        lines.pop()
    return ("\n".join(lines) + f"\n\n{line}\n").encode("utf-8")


def _is_dir(p: Path) -> bool:
    return p.is_dir() and not p.is_symlink()


def curated_scenarios(dest: Path) -> list[str]:
    """Scenario folders ``dest`` already holds (what a bare ``wbc curate`` refreshes)."""
    if not dest.is_dir():
        return []
    return [p.name for p in _real_dirs(dest)]


def _read(folder: Path, names: tuple[str, ...]) -> dict[str, bytes]:
    """The regular files among ``names`` in ``folder``, all read from the same folder (a run being
    rewritten gives its old or its new files, never a mix); symbolic links are not followed."""
    out = {}
    with snapshot(folder, names) as files:
        for name, fh in files.items():
            if fh is not None and not (folder / name).is_symlink():
                out[name] = fh.read()
    return out


def curate(source: Path | str = "runs", dest: Path | str = "results",
           scenarios: list[str] | None = None, force: bool = False) -> list[Path]:
    """Copy curated files from ``source`` to ``dest``; return the files written.

    ``scenarios`` default: those already curated in ``dest`` that ``source`` has. A named
    scenario that ``source`` lacks is an error (nothing is copied), and so is a table
    (``benchmark.*``, ``compare.*``) that lacks runs the curated one holds, unless ``force``
    (:func:`check_no_subset`); a name is a slug (never a path), every destination stays inside
    ``dest`` and symbolic links of ``source`` are not followed. ``dest`` gets the marker that
    makes other commands refuse it as ``--out``."""
    source, dest = Path(source), Path(dest)
    if not source.is_dir():
        raise WbcError(f"{source}: not a results folder (run `wbc compare` or `wbc benchmark` first)")
    if source.resolve() == dest.resolve():
        raise OutputError(f"--to {dest}: the same folder as --out {source}")
    if scenarios:
        for s in scenarios:
            check_slug(s, "wbc curate", "SCENARIOS")
        missing = [s for s in scenarios if (not (source / s).is_dir() or (source / s).is_symlink())
                   and not _is_dir(source / "tune" / s)]
        if missing:
            have = ", ".join(curated_scenarios(source)) or "none"
            raise WbcError(f"{source}: no run folders for {', '.join(missing)} (has: {have})")
        names = list(scenarios)
        studies = [s for s in scenarios if _is_dir(source / "tune" / s)]
        names = [s for s in names if _is_dir(source / s)]
    else:
        names = [s for s in curated_scenarios(dest) if (source / s).is_dir() and not (source / s).is_symlink()
                 and s not in ("tune", "tuned")]
        studies = [s for s in curated_scenarios(dest / "tuned") if _is_dir(source / "tune" / s)]
    blobs: list[tuple[Path, bytes]] = []
    top = _read(source, TOP_FILES)
    blobs += [(confine(dest, f), top[f]) for f in TOP_FILES if f in top]
    for study in studies:                   # wbc tune: the overlay, its scores and figures
        for ctrl in _real_dirs(source / "tune" / study):
            files = _read(ctrl, (OVERLAY, *STUDY_FILES))
            if OVERLAY in files:
                blobs.append((confine(dest, "tuned", study, f"{ctrl.name}.toml"), files[OVERLAY]))
                blobs += [(confine(dest, "tuned", study, ctrl.name, f), files[f]) for f in STUDY_FILES if f in files]
    for name in names:
        sdir = source / name
        found = _read(sdir, SCENARIO_FILES)
        blobs += [(confine(dest, name, f), found[f]) for f in SCENARIO_FILES if f in found]
        for run in _real_dirs(sdir):
            if not SLUG.fullmatch(run.name):        # not a run folder of ours
                continue
            files = _read(run, RUN_FILES)
            if "summary.json" in files:
                blobs += [(confine(dest, name, run.name, f), files[f]) for f in RUN_FILES if f in files]
    if not force:
        check_no_subset(blobs, source, dest)
    written = []
    if blobs:
        write_text(confine(dest, CURATED_MARKER), MARKER_TEXT)
    for dst, data in blobs:
        if dst.is_symlink():
            raise OutputError(f"{dst}: a symbolic link in the curated folder; refused")
        if dst.suffix == ".md":             # a table: the versions its runs were made with
            data = _with_versions(data, (source / dst.relative_to(dest)).with_suffix(".csv"), source)
        write_bytes(dst, data)
        written.append(dst)
    return written


def table_runs(text: str) -> list[str]:
    """The runs of a curated table's CSV text, ``scenario/controller`` per row (``controller``
    alone when the table has no scenario column); [] when it cannot be read as CSV."""
    import csv as csv_module
    import io

    try:
        rows = list(csv_module.DictReader(io.StringIO(text, newline="")))
    except csv_module.Error:
        return []
    return [f"{r['scenario']}/{r.get('controller', '')}" if "scenario" in r else str(r.get("controller", ""))
            for r in rows]


def check_no_subset(blobs: list[tuple[Path, bytes]], source: Path, dest: Path) -> None:
    """Refuse (one line) to replace a curated table (``benchmark.csv``/``compare.csv``) by one
    that lacks any of its runs, e.g. a one-controller compare or a subset benchmark over the
    full committed one; ``wbc curate --force`` replaces it anyway. ``blobs``: (destination, new
    bytes) of what would be written from ``source`` into ``dest``."""
    for dst, data in blobs:
        if dst.suffix != ".csv" or not dst.is_file():
            continue
        try:
            old_text = dst.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            continue
        old, new = table_runs(old_text), set(table_runs(data.decode("utf-8", errors="replace")))
        lost = [r for r in old if r not in new]
        if lost:
            src = source / dst.relative_to(dest)
            shown = ", ".join(lost[:3]) + (f" and {len(lost) - 3} more" if len(lost) > 3 else "")
            raise WbcError(f"{dst}: would replace {len(old)} runs by {len(new)} from {src} (missing: {shown}); "
                           f"nothing curated; rerun the missing runs or use `wbc curate --force`")
