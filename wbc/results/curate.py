"""``wbc curate``: copy the curated outputs of run folders into ``results/`` (the one command
that changes committed results).

Every other command writes run folders under ``--out`` (default ``runs/``, git-ignored). Curating
copies, per scenario, the comparison tables and figures (``compare.{csv,md}``, ``compare{,-log}.{png,svg,pdf}``) and,
per controller, what a reader needs without the log (``summary.json``, ``metadata.json``,
``fig3.*``, ``poster.png``), plus ``benchmark.{csv,md}``. It never copies logs, videos or
scenario dumps, and it never deletes a file of the destination: a figure that is not in the
source stays as it is.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from wbc.errors import WbcError

SCENARIO_FILES = ("compare.csv", "compare.md", *(f"{stem}.{ext}" for stem in ("compare", "compare-log")
                                                  for ext in ("png", "svg", "pdf")))
RUN_FILES = ("summary.json", "metadata.json", "fig3.png", "fig3.svg", "fig3.pdf", "poster.png")
TOP_FILES = ("benchmark.csv", "benchmark.md")


def _copy_atomic(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=dst.parent, prefix=f".{dst.name}.", suffix=".tmp")
    os.close(fd)
    try:
        shutil.copyfile(src, tmp)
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
           scenarios: list[str] | None = None) -> list[Path]:
    """Copy curated files from ``source`` to ``dest``; return the files written.

    ``scenarios`` default: those already curated in ``dest`` that ``source`` has. A named
    scenario that ``source`` lacks is an error (nothing is copied)."""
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
    written = []
    for src, dst in pairs:
        if src.is_file() and src.resolve() != dst.resolve():
            _copy_atomic(src, dst)
            written.append(dst)
    return written
