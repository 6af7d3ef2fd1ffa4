"""The report's compare figures: per scenario the controllers' logs overlaid in the Fig. 3 layout
(:func:`wbc.report.plots.compare_figure`), drawn in parallel processes and cached in
``<scenario>/.report-cache/`` keyed by the logs' size and mtime and the plotting code."""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

from wbc.errors import WbcError
from wbc.results.outputs import atomic_file, write_text
from wbc.results.runs import RunEntry
from wbc.results.scoreboard import is_reference
from wbc.results.store import METADATA, read_json, read_log, run_description

PLOT_DPI = 120                    # [dpi] of the compare figures drawn from logs (= wbc.report.plots.DPI)


def why(exc: Exception) -> str:
    """``Type: first line`` of an exception, for a problem line."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


PLOT_PREFIXES = ("com_err_", "p_", "l_", "dq.")


def read_plot_log(path: Path, hand: str):
    """The log columns the compare figure needs (t, hand errors/forces, CoM, momenta, joint speeds)."""
    def select(names: list[str]) -> list[str]:           # from the schema of the file that is read
        return [c for c in names if c == "t" or c.startswith(PLOT_PREFIXES)
                or c.startswith((f"{hand}.pos_err_", f"{hand}.pos_des_", f"{hand}.force_err_", f"{hand}.force_des_"))]

    return read_log(path, select=select)


def plot_task(scenario: str, runs: list[tuple[str, str, str]], limbs: dict) -> tuple[bytes | None, list[str], list[str]]:
    """Read the logs of ``runs`` = [(controller, log path, hand)] and draw the overlay figure.

    Returns (PNG bytes at ``PLOT_DPI`` or None, the controllers plotted, problems).
    """
    from wbc.report.marks import run_markers, run_phases   # matplotlib: only in the drawing processes
    from wbc.report.plots import compare_figure

    logs, problems = {}, []
    for controller, path, hand in runs:
        try:
            logs[controller] = read_plot_log(Path(path), hand)
        except Exception as exc:  # noqa: BLE001 - a corrupt log is a reported problem
            problems.append(f"{Path(path).parent}: unreadable log.parquet ({why(exc)}); not plotted")
    if not logs:
        return None, [], problems
    try:
        run_dir = Path(runs[0][1]).parent
        meta = read_json(run_dir / METADATA) if (run_dir / METADATA).is_file() else {}
        shown = [n for n in logs if not is_reference(n)] or list(logs)       # compare_figure's default
        fig = compare_figure(logs, title=f"{scenario}: {', '.join(shown)}", limbs=limbs,
                             hand=runs[0][2], markers=run_markers(run_dir, meta), phases=run_phases(run_dir, meta))
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=PLOT_DPI)
        fig.clear()
    except Exception as exc:  # noqa: BLE001 - e.g. a log without the needed columns
        problems.append(f"{scenario}: compare plot failed ({why(exc)})")
        return None, list(logs), problems
    return buf.getvalue(), shown, problems


CACHE_DIR = ".report-cache"        # per scenario folder: compare figures keyed by their inputs


def _plot_key(task: tuple) -> str:
    """Digest of what a compare figure depends on: the logs (path, size, mtime), hand, robot,
    DPI and the source of the plotting code (the contact phases come from the run's scenario,
    which the log's path names)."""
    import hashlib
    import importlib.util

    h = hashlib.sha256()
    for src in (*(importlib.util.find_spec(f"wbc.report.{m}").origin for m in ("plots", "phase_shading")),
                __file__):                                                             # no matplotlib import
        h.update(Path(src).read_bytes())
    scenario, runs, limbs = task
    h.update(json.dumps([scenario, limbs, PLOT_DPI]).encode())
    for controller, path, hand in runs:
        st = Path(path).stat()
        h.update(json.dumps([controller, path, hand, st.st_size, st.st_mtime_ns]).encode())
    return h.hexdigest()[:20]


def plot_all(by_scenario: dict[str, list[RunEntry]], workers: int | None = None, cache: bool = True,
             on_plot=None) -> dict:
    """scenario -> plot_task result. A figure whose inputs are unchanged is read from
    ``<scenario>/.report-cache/``; the others are drawn in parallel processes (fork) when there
    are several and more than one CPU. ``on_plot(done, total)`` after each figure."""
    tasks, done, cache_files = {}, {}, {}
    for scenario, entries in by_scenario.items():
        runs = [(e.controller, str(e.log_path), e.hand) for e in entries if e.log_path is not None]
        if not runs:
            continue
        try:
            limbs = {k: list(v) for k, v in run_description(entries[0].path).limbs.items()}
        except WbcError:
            limbs = {}                 # a folder without the embedded robot: joint panels stay empty
        task = (scenario, runs, limbs)
        if cache:
            try:
                f = entries[0].path.parent / CACHE_DIR / f"compare-{_plot_key(task)}.png"
                cache_files[scenario] = f
                if f.exists() and f.with_suffix(".json").exists():
                    done[scenario] = (f.read_bytes(), *json.loads(f.with_suffix(".json").read_text()))
                    continue
            except (OSError, ValueError):
                pass
        tasks[scenario] = task
    total = len(done) + len(tasks)

    def count() -> None:
        if on_plot is not None:
            on_plot(len(done) + len(fresh), total)
    fresh: dict = {}
    count()
    workers = min(len(tasks), os.cpu_count() or 1) if workers is None else workers
    if workers <= 1 or len(tasks) <= 1:
        for s, a in tasks.items():
            fresh[s] = plot_task(*a)
            count()
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("fork")) as pool:
            futures = {s: pool.submit(plot_task, *a) for s, a in tasks.items()}
            for s, fut in futures.items():
                fresh[s] = fut.result()
                count()
    for scenario, (png, plotted, problems) in fresh.items():
        f = cache_files.get(scenario)
        if f is not None and png is not None and not problems:
            try:
                f.parent.mkdir(exist_ok=True)
                for old in f.parent.glob("compare-*"):
                    old.unlink()
                with atomic_file(f, "wb") as fh:
                    fh.write(png)
                write_text(f.with_suffix(".json"), json.dumps([plotted, problems]))
            except OSError:
                pass                        # a read-only results folder still gets its report
    return {**done, **fresh}
