"""Command line: ``wbc list | run | compare | benchmark | scoreboard | curate | plot | timing |
video | report | view``.

Vocabulary (the same on every command): ``--out DIR`` is the folder of run folders
``DIR/<scenario>/<controller>/`` (default ``runs/``, git-ignored); ``-o/--output FILE`` names one
output file; curated files in ``results/`` change only through ``wbc curate``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click

from wbc import controller as registry
from wbc.cli.robot import robot_group
from wbc.cli.timing import timing_cmd
from wbc.cli.view import (
    RENDER_OPTIONS,
    echo_video,
    list_cmd,
    render_options,
    report_cmd,
    video_cmd,
    view_cmd,
)
from wbc.errors import WbcError
from wbc.cli.sweep import sweep_cmd


def _progress(total: int, label: str, enabled: bool):
    if not enabled:
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=total, desc=label, unit="step", leave=False, mininterval=0.5, file=sys.stderr)
    last = [0]

    def update(step: int) -> None:
        bar.update(step - last[0])
        last[0] = step
    return bar, update


def _run_one(scenario, name: str, results: Path, progress: bool, plot: bool):
    from wbc.sim.runner import Run, write_results

    bar, update = _progress(scenario.n_steps, f"{scenario.name}/{name}", progress)
    try:
        result = Run(scenario, name).execute(update)
    finally:
        if bar is not None:
            bar.close()
    dest = write_results(result, results)
    if plot:
        from wbc.report.plots import plot_run

        try:
            plot_run(dest)
        except Exception as exc:  # noqa: BLE001 - a plot failure is reported as one, the run stands
            _plot_failed(f"{dest}: {type(exc).__name__}: {exc}")
    return result, dest


_PLOT_FAILURES: list[str] = []     # plot failures of this command (it then exits with status 1)


def _plot_failed(what: str) -> None:
    _PLOT_FAILURES.append(what)
    click.echo(f"wbc: plot failed: {what}", err=True)


def _attempt(scenario, name: str, results: Path, progress: bool, plot: bool):
    """(summary row, result or None): a controller failing at load or reset is an error row
    (the other controllers still run); a failure during the run is already a recorded result."""
    from wbc.sim.runner import error_row

    try:
        result, dest = _run_one(scenario, name, results, progress, plot)
    except Exception as exc:  # noqa: BLE001 - a controller that cannot start is a row, not a crash
        row = error_row(scenario.name, name, exc, at="start")
        click.echo(f"{name}: error: {row['reason']}", err=True)
        return row, None
    click.echo(f"{name}: {result.status}{' (' + result.reason + ')' if result.reason else ''} -> {dest}",
               err=True)
    return {"controller": name, **result.summary}, result


OUT_HELP = "Folder of run folders OUT/<scenario>/<controller>/ (git-ignored; `wbc curate` copies to results/)."
PROGRESS_HELP = "Show a progress bar on stderr per run."


def _out_option(**kw):
    return click.option("--out", type=click.Path(path_type=Path), default=Path("runs"),
                        show_default=True, help=OUT_HELP, **kw)


SET_HELP = ("Override a scenario value before validation, as if the file said so (repeatable): "
            "e.g. --set wall.stiffness=2000 --set disturbances.pushes.0.force=[5,0,0].")


def _set_option():
    return click.option("--set", "sets", multiple=True, metavar="KEY.PATH=VALUE", help=SET_HELP)


def _load_scenario(scenario: str, sets: tuple[str, ...]):
    """The scenario with its ``--set`` overrides (applied to the raw file, then validated)."""
    from wbc.scenario import overrides
    return overrides.load(scenario, overrides.parse_assignments(sets))


def _progress_option():
    return click.option("--progress/--no-progress", default=True, show_default=True, help=PROGRESS_HELP)


class Group(click.Group):
    """A command list with whole sentences: the short help is never cut with '...'."""

    def format_commands(self, ctx, formatter) -> None:
        rows = [(name, cmd.get_short_help_str(limit=10_000)) for name, cmd in
                ((n, self.get_command(ctx, n)) for n in self.list_commands(ctx)) if cmd and not cmd.hidden]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


@click.group(cls=Group, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(package_name="wbc")
def cli() -> None:
    """Compare whole-body controllers of humanoid robots on identical MuJoCo experiments."""


@cli.command("run")
@click.argument("scenario")
@click.option("-c", "--controller", "controllers", multiple=True, required=True,
              help="Registered controller name (repeatable).")
@_out_option()
@_progress_option()
@click.option("--plot/--no-plot", default=False, show_default=True, help="Also write fig3.png per run.")
@_set_option()
def run_cmd(scenario: str, controllers: tuple[str, ...], out: Path, progress: bool, plot: bool,
            sets: tuple[str, ...]) -> None:
    """Run SCENARIO (shipped name or .toml path) with each -c controller; print the summary."""
    from wbc.results.outputs import prepare_results
    from wbc.results.scoreboard import render, row_of, scoreboard

    sc = _load_scenario(scenario, sets)
    prepare_results(out, "--out")              # outputs checked before anything is simulated
    summaries = []
    _PLOT_FAILURES.clear()
    for name in controllers:
        if name not in registry.available():   # a typo fails before any run starts
            registry.load_factory(name)
    try:
        for name in controllers:
            summaries.append(_attempt(sc, name, out, progress, plot)[0])
    finally:                                   # the scoreboard of what finished, even when interrupted
        if summaries:
            rows = [row_of(sc.name, s["controller"], s, sc.wall.hand, sc.robot.name) for s in summaries]
            click.echo(render(scoreboard(rows), "table"), nl=False)
    if any(s["status"] != "ok" for s in summaries) or _PLOT_FAILURES:
        sys.exit(1)


@cli.command("compare")
@click.argument("scenario")
@click.option("-c", "--controller", "controllers", multiple=True,
              help="Controllers to compare (default: every registered controller that loads).")
@_out_option()
@_progress_option()
@click.option("--plot/--no-plot", default=True, show_default=True,
              help="Write fig3.png per run and the overlay figures compare.png and compare-log.png (magnitudes, log axes).")
@click.option("--baseline/--no-baseline", default=False, show_default=True,
              help="Also draw the reference controller (pd-hold) in the overlay figures.")
@_set_option()
def compare_cmd(scenario: str, controllers: tuple[str, ...], out: Path, progress: bool, plot: bool,
                baseline: bool, sets: tuple[str, ...]) -> None:
    """Run SCENARIO for every controller; print its scoreboard, write compare.csv/.md/.png."""
    from wbc.results.outputs import confine, prepare_results
    from wbc.results.scoreboard import render, row_of, scoreboard
    from wbc.results.tables import summary_frame, write_tables

    results = out
    sc = _load_scenario(scenario, sets)
    prepare_results(results, "--out")          # outputs checked before anything is simulated
    _PLOT_FAILURES.clear()
    names = list(controllers) or [n for n, s in registry.plugin_status().items() if s == "ok"]
    summaries, logs = [], {}
    try:
        for name in names:
            row, result = _attempt(sc, name, results, progress, plot)
            summaries.append(row)
            if result is not None:
                logs[name] = result.log
    finally:                                   # always the scoreboard of what finished
        if summaries:
            board = scoreboard([row_of(sc.name, s["controller"], s, sc.wall.hand, sc.robot.name)
                                for s in summaries])
            csv, md = write_tables(summary_frame(summaries, sc.wall.hand, full=True),
                                   confine(results, sc.name, "compare"), render(board, "md"))
            click.echo(render(board, "table"), nl=False)
            click.echo(f"written: {csv} {md}", err=True)
    if plot and logs:
        from wbc.report.marks import scenario_markers
        from wbc.report.plots import plot_compare

        for stem, log_scale in (("compare", False), ("compare-log", True)):
            dest = confine(results, sc.name, f"{stem}.png")
            try:
                plot_compare(logs, dest, title=sc.name, limbs=sc.robot.limbs, hand=sc.wall.hand,
                             markers=scenario_markers(sc), baseline=baseline, log_scale=log_scale)
            except Exception as exc:  # noqa: BLE001 - reported as a plot failure, not a controller error
                _plot_failed(f"{dest}: {type(exc).__name__}: {exc}")
    if _PLOT_FAILURES:
        sys.exit(1)        # the runs are recorded (error rows included); a plot failed


@cli.command("benchmark")
@click.option("-s", "--scenario", "scenarios", multiple=True,
              help="Scenarios (default: every shipped scenario).")
@click.option("-c", "--controller", "controllers", multiple=True,
              help="Controllers (default: every registered controller that loads).")
@_out_option()
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes [default: one per CPU].")
@click.option("--force", is_flag=True, help="Re-run every pair, even those up to date.")
@click.option("--plot/--no-plot", default=False, show_default=True, help="Write fig3.png per run.")
@click.option("--progress/--no-progress", default=True, show_default=True, help="Show a progress bar on stderr.")
@_set_option()
def benchmark_cmd(scenarios, controllers, out: Path, jobs, force: bool, plot: bool, progress: bool,
                  sets: tuple[str, ...]) -> None:
    """Run every scenario × controller (only what changed), write OUT/benchmark.{csv,md}, print the scoreboard.
    With --set, every scenario gets the overrides."""
    _benchmark(scenarios, controllers, out, jobs, force, plot, progress, sets)


def _benchmark(scenarios, controllers, results, jobs, force, plot, progress, sets=()) -> None:
    from wbc.sweep import benchmark
    from wbc.results.outputs import prepare_results
    from wbc.scenario.overrides import parse_assignments

    pairs = benchmark.suite(scenarios, controllers, parse_assignments(sets))   # validated first
    prepare_results(results, "--out")          # outputs checked before anything is simulated
    todo, cached = benchmark.plan(pairs, results, force)
    click.echo(f"{len(pairs)} pairs: {len(todo)} to run, {len(cached)} up to date", err=True)
    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), desc="benchmark", unit="run", file=sys.stderr)

    def done(pair, row):
        if bar is not None:
            bar.set_postfix_str(f"{pair.scenario}/{pair.controller}: {row.get('status')}")
            bar.update(1)
    t0 = time.perf_counter()
    try:
        df = benchmark.run_suite(pairs, results, jobs=jobs, force=force, plot=plot, on_done=done)
    finally:
        if bar is not None:
            bar.close()
    csv, md = benchmark.write_benchmark(df, results)
    from wbc.results.scoreboard import render, scoreboard

    click.echo(render(scoreboard(df), "table"), nl=False)
    click.echo(f"{len(todo)} runs in {time.perf_counter() - t0:.1f} s; written: {csv} {md}", err=True)


@cli.command("scoreboard")
@_out_option()
@click.option("-s", "--scenario", "scenarios", multiple=True, help="Only these scenarios (repeatable).")
@click.option("--format", "fmt", type=click.Choice(["table", "md", "csv", "json"]), default="table",
              show_default=True, help="Terminal table, markdown, CSV or JSON (a list of rows).")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write to this file instead of stdout.")
def scoreboard_cmd(out: Path, scenarios: tuple[str, ...], fmt: str, output: Path | None) -> None:
    """Per scenario (and robot) × controller: pass/fail against tests/thresholds.toml and a rank per headline metric."""
    from wbc.results.scoreboard import read_runs, render, scoreboard

    text = render(scoreboard(read_runs(out, scenarios)), fmt)
    if output is None:
        click.echo(text, nl=False)
    else:
        from wbc.results.outputs import write_text

        write_text(output, text)
        click.echo(str(output))


@cli.command("curate")
@click.argument("scenarios", nargs=-1)
@_out_option()
@click.option("--to", "dest", type=click.Path(file_okay=False, path_type=Path), default=Path("results"),
              show_default=True, help="Folder of curated (committed) results.")
def curate_cmd(scenarios: tuple[str, ...], out: Path, dest: Path) -> None:
    """Copy tables, figures, summaries and metadata of OUT into results/ (the only command that changes it).

    Without SCENARIOS: benchmark.{csv,md} and every scenario results/ already holds. Logs, videos
    and scenario dumps are never copied; nothing in results/ is deleted."""
    from wbc.results.curate import curate

    written = curate(out, dest, list(scenarios) or None)
    for path in written:
        click.echo(str(path))
    click.echo(f"{len(written)} files curated from {out} into {dest}", err=True)


@cli.command("plot")
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("-o", "--output", type=click.Path(path_type=Path), default=None,
              help="Figure file; the format follows the extension: .png, .svg or .pdf (default RUN_DIR/fig3.png).")
def plot_cmd(run_dir: Path, output: Path | None) -> None:
    """Plot a run folder as the 9 panels of the paper's figure 3 (PNG, SVG or PDF)."""
    from wbc.report.plots import figure_format, plot_run

    if output is not None:
        figure_format(output)                       # a bad extension fails before anything is read

    click.echo(str(plot_run(run_dir, output)))


cli.add_command(click.Command("bench", callback=timing_cmd.callback, params=timing_cmd.params, hidden=True,
                              help="Alias of `wbc timing`."))


def _with_video(cmd: click.Command) -> None:
    """Add --video (+ render options) to a command that runs scenarios through ``_run_one``: each
    finished run starts rendering in a worker process while the next run simulates."""
    inner = cmd.callback

    def callback(*args, video: bool, fps: float, size, msaa: str, backend: str | None, **kwargs):
        global _run_one
        if not video:
            return inner(*args, **kwargs)
        from wbc.render.gl_backend import choose_backend
        from wbc.render.video import start_render

        opts = render_options(fps, size, int(msaa))
        chosen = choose_backend(backend)                    # fails before any run starts
        jobs, run_one = [], _run_one

        def run_and_render(*a, **k):
            result, dest = run_one(*a, **k)
            jobs.append(start_render(dest, opts, backend=chosen))
            return result, dest
        _run_one = run_and_render
        try:
            return inner(*args, **kwargs)
        finally:
            _run_one = run_one
            for job in jobs:
                try:
                    echo_video(job.wait())
                except WbcError as exc:
                    click.echo(f"wbc: video failed: {exc}", err=True)

    cmd.callback = callback
    for opt in (click.option("--video/--no-video", default=False, show_default=True,
                             help="Also write video.mp4 and poster.png per run."), *RENDER_OPTIONS):
        opt(cmd)


_with_video(run_cmd)
_with_video(compare_cmd)


for _cmd in (list_cmd, timing_cmd, video_cmd, report_cmd, view_cmd, robot_group, sweep_cmd):
    cli.add_command(_cmd)


def main() -> None:
    """Entry point: user errors become one line on stderr and exit status 2, never a traceback."""
    try:
        cli.main(standalone_mode=False)
    except click.exceptions.Abort:
        sys.exit(130)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except WbcError as exc:
        click.echo(f"wbc: error: {exc}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
