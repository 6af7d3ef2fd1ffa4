"""``wbc tune SCENARIO -c CONTROLLER``: the command line of :mod:`wbc.sweep.tune` (progress bar
with the best value so far, executors, throughput)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import click


@click.command("tune")
@click.argument("scenario")
@click.option("-c", "--controller", required=True, help="The controller to tune (one per study).")
@click.option("--tune-file", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="Variants, held-out variants and spaces (docs/tuning.md) [default: scenarios/tune/<SCENARIO>.toml "
                   "if shipped, else one nominal variant]. SCENARIO may itself be a tune file.")
@click.option("--trials", type=click.IntRange(min=1), default=None, help="Trials of the study [default: the tune file's].")
@click.option("--batch", type=click.IntRange(min=1), default=None,
              help="Trials asked, run and told together [default: the tune file's]; part of the study's identity.")
@click.option("--seed", type=click.IntRange(min=0), default=None, help="Sampler seed [default: the tune file's].")
@click.option("--objective", type=click.Choice(["score", "pareto"]), default=None,
              help="score: one normalised headline score (TPE); pareto: tracking vs effort (NSGA-II).")
@click.option("--executor", type=click.Choice(["local", "dask"]), default="local", show_default=True,
              help="local: a process pool on this machine; dask: a Dask distributed cluster.")
@click.option("--scheduler", metavar="ADDRESS", default=None,
              help="Dask scheduler address (tcp://HOST:PORT); without it --executor dask starts a LocalCluster.")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes of the local pool or of the LocalCluster [default: one per CPU].")
@click.option("--storage", metavar="URL", default=None,
              help="Optuna RDB storage URL (e.g. postgresql://user@host/db) [default: OUT/tune/<name>/<controller>/study.journal].")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("runs"), show_default=True,
              help="Results folder; the study writes OUT/tune/<tune name>/<controller>/.")
@click.option("--progress/--no-progress", default=True, show_default=True, help="Show a progress bar.")
def tune_cmd(scenario: str, controller: str, tune_file: Path | None, trials: int | None, batch: int | None,
             seed: int | None, objective: str | None, executor: str, scheduler: str | None, jobs: int | None,
             storage: str | None, out: Path, progress: bool) -> None:
    """Tune CONTROLLER's settings and task gains on SCENARIO (Optuna); write the tuned overlay.

    Each trial is scored on the tune file's variants, the best re-scored on its held-out ones.
    An interrupted study resumes with exactly the missing trials (and runs)."""
    from wbc import controller as registry
    from wbc.sweep import tunefile
    from wbc.sweep.executors import DaskExecutor, LocalPool
    from wbc.sweep.tune import Tuner

    if scheduler and executor != "dask":
        raise click.UsageError("--scheduler needs --executor dask")
    registry.load_factory(controller)                       # a typo fails before anything runs
    if tunefile.is_tune_file(scenario):
        spec = tunefile.load_tune(scenario)
    else:
        path = tune_file or tunefile.shipped_tune_file(scenario)
        spec = tunefile.load_tune(path) if path else tunefile.default_spec(scenario)
        if path is not None and Path(spec.scenario).stem != Path(scenario).stem:
            spec = dataclasses.replace(spec, scenario=scenario)
    spec = dataclasses.replace(spec, **{k: v for k, v in (("trials", trials), ("batch", batch), ("seed", seed),
                                                          ("objective", objective)) if v is not None})
    from wbc.results.outputs import prepare_results

    prepare_results(out, "--out")
    ex = DaskExecutor(scheduler, jobs) if executor == "dask" else LocalPool(jobs)
    bar = None
    if progress:
        from wbc.cli.progress import progress_bar

        bar = progress_bar(spec.trials, f"tune {spec.name}/{controller}", "trial", True, leave=True)

    def on_start(done: int, best: float) -> None:         # a resumed study: its trials told before
        if bar is not None and done:
            bar.update(min(done, spec.trials))
            bar.set_postfix_str(f"best {best:.4g}", refresh=False)

    def on_trial(number: int, values: tuple, best: float) -> None:
        if bar is not None:
            bar.set_postfix_str(f"best {best:.4g}", refresh=False)
            bar.update(1)
    if isinstance(ex, DaskExecutor):
        ex.__enter__()
    try:
        tuner = Tuner(spec, controller, out, ex, storage=storage, on_trial=on_trial, on_start=on_start)
        outcome = tuner.run(spec.trials)
    finally:
        if bar is not None:
            bar.close()
        if isinstance(ex, DaskExecutor):
            ex.__exit__(None, None, None)
    tp, best, held = outcome.throughput, outcome.best, outcome.held_out
    click.echo(f"{spec.name} x {controller}: {outcome.told} trials told now, {outcome.ran} runs made now")
    click.echo(f"best trial {best['number']}: {', '.join(f'{v:.4g}' for v in best['values'])} (untuned {', '.join(f'{v:.4g}' for v in tuner.untuned)}); "
               + ("held-out: untuned " + ", ".join(f"{v:.4g}" for v in held["untuned"]) + ", tuned "
                  + ", ".join(f"{v:.4g}" for v in held["tuned"]) if held["variants"] else "no held-out variants"))
    for k, v in best["params"].items():
        click.echo(f"  {k} = {v!r}")
    if tp.runs:
        click.echo(f"{tp.runs} runs in {tp.elapsed_s:.1f} s on {getattr(ex, 'label', '')}: "
                   f"{3600 * tp.runs / len(spec.variants) / tp.elapsed_s:.0f} trials/h, overhead {tp.overhead:.1%} of worker time",
                   err=True)
    from wbc.report.tune_plots import plot_tune

    for p in plot_tune(outcome.folder):
        click.echo(f"written: {p}", err=True)
    click.echo(f"written: {outcome.folder / 'tuned.toml'} {outcome.folder / 'tune.json'}", err=True)
