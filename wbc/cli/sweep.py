"""``wbc sweep SWEEP.toml``: the command line of :mod:`wbc.sweep.run` (progress bar, executors, stats)."""

from __future__ import annotations

import dataclasses
import resource
import sys
import time
from pathlib import Path

import click


def _progress_bar(total: int, enabled: bool):
    """A bar of runs done / failed / remaining with an ETA, and its per-result callback."""
    if not enabled or not total:
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=total, desc="sweep", unit="run", file=sys.stderr, mininterval=0.5)
    failed = [0]

    def on_result(run, row) -> None:
        if row.get("status") != "ok":
            failed[0] += 1
        bar.set_postfix_str(f"failed {failed[0]}, remaining {bar.total - bar.n - 1}", refresh=False)
        bar.update(1)
    return bar, on_result


@click.command("sweep")
@click.argument("sweep_file", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("runs"), show_default=True,
              help="Results folder; the sweep writes OUT/<sweep name>/{table.parquet,table.csv,rows.jsonl,*.png}.")
@click.option("--executor", type=click.Choice(["local", "dask"]), default="local", show_default=True,
              help="local: a process pool on this machine; dask: a Dask distributed cluster.")
@click.option("--scheduler", metavar="ADDRESS", default=None,
              help="Dask scheduler address (tcp://HOST:PORT); without it --executor dask starts a LocalCluster.")
@click.option("--cluster", metavar="CLASS", default=None,
              help="With --executor dask: start a cluster of this class (e.g. dask_jobqueue.SLURMCluster, "
                   "configured in ~/.config/dask/jobqueue.yaml) with -j workers.")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes of the local pool or of the LocalCluster [default: one per CPU].")
@click.option("--force", is_flag=True, help="Run every run again, even those already in the table.")
@click.option("--dry-run", is_flag=True, help="Validate every run and print how many would run; run nothing.")
@click.option("--plot/--no-plot", default=True, show_default=True,
              help="Write the metric-vs-parameter figures and the success-region map.")
@click.option("--progress/--no-progress", default=True, show_default=True, help="Show a progress bar.")
@click.option("--set", "sets", multiple=True, metavar="KEY.PATH=VALUE",
              help="Add an override to the sweep's [set] table for every run (repeatable).")
def sweep_cmd(sweep_file: Path, out: Path, executor: str, scheduler: str | None, cluster: str | None,
              jobs: int | None, force: bool,
              dry_run: bool, plot: bool, progress: bool, sets: tuple[str, ...]) -> None:
    """Run a sweep: scenarios x robots x overrides x seeds x controllers, one row per run.

    Only runs missing from the table run (each is keyed by its resolved scenario, controller
    and code); an interrupted sweep resumes where it stopped."""
    from wbc.sweep import run as sweep
    from wbc.sweep.executors import DaskExecutor, LocalPool
    from wbc.scenario.overrides import parse_assignments
    from wbc.sweep.table import SweepTable

    if (scheduler or cluster) and executor != "dask":
        raise click.UsageError("--scheduler and --cluster need --executor dask")
    if scheduler and cluster:
        raise click.UsageError("give --scheduler or --cluster, not both")
    spec = sweep.load_sweep(sweep_file)
    if sets:
        spec = dataclasses.replace(spec, fixed={**spec.fixed, **parse_assignments(sets)})
    runs = sweep.expand(spec)                      # every scenario validated before anything runs
    done = {} if force else SweepTable(sweep.sweep_folder(spec, out)).finished()
    n_todo = len({r.run_id for r in runs if r.run_id not in done})
    click.echo(f"{spec.name}: {len(runs)} runs, {n_todo} to run, {len(runs) - n_todo} already in the table",
               err=True)
    if dry_run:
        return
    if not n_todo:                                 # nothing to run: start no cluster
        ex = LocalPool(1)
    elif executor == "dask":
        ex = DaskExecutor(scheduler, jobs, cluster)
    else:
        ex = LocalPool(jobs)
    t0 = time.perf_counter()
    if isinstance(ex, DaskExecutor):
        ex.__enter__()
    t_start = time.perf_counter() - t0
    bar, on_result = _progress_bar(n_todo, progress)
    try:
        outcome = sweep.run_sweep(spec, out, ex, force=force, runs=runs, on_result=on_result)
    finally:
        if bar is not None:
            bar.close()
        if isinstance(ex, DaskExecutor):
            ex.__exit__(None, None, None)
    df = outcome.table
    if outcome.ran:
        ran = df[df["run_id"].isin(set(outcome.ran))]
        busy = float(ran["wall_s"].sum())
        slots = getattr(ex, "slots", None) or 1
        per_run = outcome.elapsed_s / len(outcome.ran)
        click.echo(f"{len(outcome.ran)} runs in {outcome.elapsed_s:.1f} s on {ex.label} "
                   f"(+{t_start:.1f} s start-up): {len(outcome.ran) / outcome.elapsed_s:.2f} runs/s, "
                   f"mean run {busy / len(ran):.3f} s, scheduling overhead "
                   f"{max(per_run * slots - busy / len(ran), 0.0) * 1e3:.1f} ms/run "
                   f"({max(1 - busy / (outcome.elapsed_s * slots), 0.0):.1%} of worker time); "
                   f"client peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB",
                   err=True)
    from wbc.report.sweep_plots import status_text

    click.echo(status_text(df))
    if plot and not df.empty:
        from wbc.report.sweep_plots import plot_sweep

        for path in plot_sweep(outcome.folder):
            click.echo(f"written: {path}", err=True)
    click.echo(f"written: {outcome.folder / 'table.parquet'} {outcome.folder / 'table.csv'}", err=True)
