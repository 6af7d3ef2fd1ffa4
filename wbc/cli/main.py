"""Command line: ``wbc list | show | run | compare | benchmark | scoreboard | curate | plot | timing |
video | report | view``.

Vocabulary (the same on every command): ``--out DIR`` is the folder of run folders
``DIR/<scenario>/<controller>/`` (default ``runs/``, git-ignored); ``-o/--output FILE`` names one
output file; curated files in ``results/`` change only through ``wbc curate``.
"""

from __future__ import annotations

import math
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
from wbc.cli.tune import tune_cmd


def _progress(total: int, label: str, enabled: bool):
    from wbc.cli.progress import progress_bar

    bar = progress_bar(total, label, "step", enabled)
    if bar is None:
        return None, None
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
    _rendered(dest)
    return result, dest


def _rendered(dest: Path) -> None:
    """Called with every run folder a command has written (``--video`` starts its render here)."""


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
        click.echo(f"{name}: {row['status']}: {row['reason']}", err=True)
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


def _load_scenario(scenario: str, sets: tuple[str, ...], time_limit: float | None = None, tuned: dict | None = None):
    """The scenario with its ``--set`` overrides and ``--time-limit`` (applied to the raw file,
    then validated), then the tuned overlays ``tuned`` (the variant ``<name>@tuned-<hash>``)."""
    from wbc.scenario import overrides

    return overrides.load(scenario, _with_limit(overrides.parse_assignments(sets), time_limit), tuned)


TIME_LIMIT_HELP = ("Wall-clock limit of each run [s] (the scenario's time_limit; default 60 s + 100 x "
                   "the simulated duration): a run still going then ends with status timeout.")


TUNED_HELP = ("Folder of tuned overlays (`wbc tune` writes OUT/tune; curated: results/tuned): each controller "
              "runs with its overlay <DIR>/<scenario>/<controller>/tuned.toml or <DIR>/<scenario>/<controller>.toml, "
              "if there is one (a variant <scenario>@<hash>, beside the untuned runs).")


def _tuned_option():
    return click.option("--tuned", type=click.Path(exists=True, file_okay=False, path_type=Path), default=None,
                        metavar="DIR", help=TUNED_HELP)


def _overlays(tuned: Path | None, scenario: str, controllers) -> dict:
    """The tuned overlays of ``controllers`` on ``scenario`` in the folder ``tuned`` ({} without)."""
    if tuned is None:
        return {}
    from wbc.sweep.tune import tuned_overrides

    return tuned_overrides(tuned, scenario, controllers)


def _time_limit_option():
    return click.option("--time-limit", type=click.FloatRange(min=0.0, min_open=True), default=None,
                        metavar="S", help=TIME_LIMIT_HELP)


def _with_limit(sets: dict, time_limit: float | None) -> dict:
    """``--time-limit S`` is the override ``time_limit = S``."""
    return sets if time_limit is None else {**sets, "time_limit": time_limit}


def _check_names(controllers) -> None:
    """A controller name that is not registered (a typo) fails with one line listing the
    available ones, before anything runs or is written; a registered plugin that fails to load
    is left to become an ``error`` row."""
    for name in controllers:
        if name not in registry.available():
            registry.load_factory(name)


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
@click.option("--plugin", "plugins", multiple=True, metavar="MODULE",
              help=f"Import MODULE first (repeatable; adds to ${registry.PLUGINS_ENV}, comma-separated): "
                   "controllers it registers with wbc.controller.register() are then available.")
def cli(plugins: tuple[str, ...]) -> None:
    """Compare whole-body controllers of humanoid robots on identical MuJoCo experiments."""
    if plugins:
        import os

        known = [m for m in os.environ.get(registry.PLUGINS_ENV, "").split(",") if m.strip()]
        os.environ[registry.PLUGINS_ENV] = ",".join(dict.fromkeys([*known, *plugins]))
    registry.import_plugins()                  # a broken module is one line before any command runs


@cli.command("run")
@click.argument("scenario")
@click.option("-c", "--controller", "controllers", multiple=True, required=True,
              help="Registered controller name (repeatable).")
@_out_option()
@_progress_option()
@click.option("--plot/--no-plot", default=False, show_default=True, help="Also write fig3.png per run.")
@_set_option()
@_time_limit_option()
@_tuned_option()
def run_cmd(scenario: str, controllers: tuple[str, ...], out: Path, progress: bool, plot: bool,
            sets: tuple[str, ...], time_limit: float | None, tuned: Path | None) -> None:
    """Run SCENARIO (shipped name or .toml path) with each -c controller; print the summary."""
    from wbc.results.outputs import prepare_results
    from wbc.results.scoreboard import render, row_of, scoreboard

    sc = _load_scenario(scenario, sets, time_limit, _overlays(tuned, scenario, controllers))
    prepare_results(out, "--out")              # outputs checked before anything is simulated
    summaries = []
    _PLOT_FAILURES.clear()
    _check_names(controllers)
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
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="Worker processes (the benchmark's pool); the numbers are those of -j 1.")
@_set_option()
@_time_limit_option()
@_tuned_option()
def compare_cmd(scenario: str, controllers: tuple[str, ...], out: Path, progress: bool, plot: bool,
                baseline: bool, jobs: int, sets: tuple[str, ...], time_limit: float | None,
                tuned: Path | None) -> None:
    """Run SCENARIO for every controller; print its scoreboard, write compare.csv/.md/.png."""
    from wbc.results.outputs import confine, prepare_results
    from wbc.results.scoreboard import render, row_of, scoreboard
    from wbc.results.tables import summary_frame, write_tables

    results = out
    _check_names(controllers)
    names = list(controllers) or [n for n, s in registry.plugin_status().items() if s == "ok"]
    overlays = _overlays(tuned, scenario, names)
    sc = _load_scenario(scenario, sets, time_limit, overlays)
    prepare_results(results, "--out")          # outputs checked before anything is simulated
    _PLOT_FAILURES.clear()
    summaries, logs, written = [], {}, []
    try:
        attempts = _attempt_here(sc, names, results, progress, plot) if jobs == 1 else \
            _attempt_in_pool(scenario, sets, time_limit, sc, names, results, jobs, progress, plot, overlays)
        for name, (row, log) in zip(names, attempts):
            summaries.append(row)
            if log is not None:
                logs[name] = log
    finally:                                   # always the scoreboard of what finished
        if summaries:
            board = scoreboard([row_of(sc.name, s["controller"], s, sc.wall.hand, sc.robot.name)
                                for s in summaries])
            written += write_tables(summary_frame(summaries, sc.wall.hand, full=True),
                                    confine(results, sc.name, "compare"), render(board, "md"))
            click.echo(render(board, "table"), nl=False)
    if summaries:
        written += _compare_figures(sc, results, logs, plot, baseline)
    if written:
        click.echo(f"written: {' '.join(str(p) for p in written)}", err=True)
    if _PLOT_FAILURES:
        sys.exit(1)        # the runs are recorded (error rows included); a plot failed


COMPARE_FIGURES = {stem: log_scale for stem, log_scale in (("compare", False), ("compare-log", True))}
FIGURE_EXTENSIONS = (".png", ".svg", ".pdf")


def _compare_figures(sc, results: Path, logs: dict, plot: bool, baseline: bool) -> list[Path]:
    """The overlay figures of a rewritten ``compare.csv`` (returned: those drawn): the PNGs (with
    ``plot``) and every ``compare{,-log}.{png,svg,pdf}`` the folder already held are drawn from
    this command's logs; one that cannot be drawn (no run finished, or the plot failed) is
    removed, so no figure of an earlier comparison stays beside the new table."""
    from wbc.results.outputs import confine

    folder = confine(results, sc.name)
    targets = [folder / f"{stem}{ext}" for stem in COMPARE_FIGURES for ext in FIGURE_EXTENSIONS
               if (plot and ext == ".png") or (folder / f"{stem}{ext}").is_file()]
    if not logs:
        for dest in targets:
            dest.unlink(missing_ok=True)
        return []
    from wbc.report.marks import scenario_markers, scenario_phases
    from wbc.report.plots import plot_compare

    drawn = []
    for dest in targets:
        try:
            drawn.append(plot_compare(logs, dest, title=sc.name, limbs=sc.robot.limbs, hand=sc.wall.hand,
                                      markers=scenario_markers(sc), phases=scenario_phases(sc), baseline=baseline,
                                      log_scale=COMPARE_FIGURES[dest.stem]))
        except Exception as exc:  # noqa: BLE001 - reported as a plot failure, not a controller error
            dest.unlink(missing_ok=True)
            _plot_failed(f"{dest}: {type(exc).__name__}: {exc}")
    return drawn


def _attempt_here(sc, names: list[str], results: Path, progress: bool, plot: bool):
    """(summary row, log or None) per controller of ``names``, run one after another in this process."""
    for name in names:
        row, result = _attempt(sc, name, results, progress, plot)
        yield row, None if result is None else result.log


def _attempt_in_pool(scenario: str, sets, time_limit, sc, names: list[str], results: Path, jobs: int, progress: bool,
                     plot: bool, overlays: dict | None = None):
    """(summary row, log or None) per controller of ``names``, in that order, run as the
    benchmark runs its pairs (:func:`wbc.sweep.benchmark.run_suite`, ``jobs`` processes): each run
    is the same as in this process, its row and log are read back from its run folder."""
    import json

    from wbc.results.outputs import confine
    from wbc.results.store import UNDEFINED, read_run
    from wbc.scenario.overrides import parse_assignments
    from wbc.sweep import benchmark

    ov = tuple((k, json.dumps(v)) for k, v in _with_limit(parse_assignments(sets), time_limit).items())
    tuned = tuple((k, json.dumps(v)) for k, v in (overlays or {}).items())
    pairs = [benchmark.Pair(scenario, name, ov, tuned) for name in names]
    from wbc.cli.progress import progress_bar

    bar = progress_bar(len(pairs), f"{sc.name} (-j {jobs})", "run", progress)

    rows = {}

    def done(pair, row):
        rows[pair.controller] = row
        line = f"{pair.controller}: {row.get('status')}{' (' + row['reason'] + ')' if row.get('reason') else ''}"
        if bar is not None:
            bar.write(line, file=sys.stderr)
            bar.update(1)
        else:
            click.echo(line, err=True)
    try:
        benchmark.run_suite(pairs, results, jobs=jobs, force=True, plot=plot, on_done=done)
    finally:
        if bar is not None:
            bar.close()
    for name in names:
        row = rows[name]
        if "wall_s" not in row:                 # not started (load or reset failed): nothing written
            yield {**row, "reason": f"start: {row.get('reason', '')}"}, None
            continue
        dest = confine(results, sc.name, name)
        log, summary, _ = read_run(dest)
        _rendered(dest)
        undefined = summary.pop(UNDEFINED, [])  # null in the file, NaN in memory (as in -j 1)
        yield {"controller": name, **{k: math.nan if k in undefined and v is None else v
                                      for k, v in summary.items()}}, log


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
@_time_limit_option()
@_tuned_option()
def benchmark_cmd(scenarios, controllers, out: Path, jobs, force: bool, plot: bool, progress: bool,
                  sets: tuple[str, ...], time_limit: float | None, tuned: Path | None) -> None:
    """Run every scenario × controller (only what changed), write OUT/benchmark.{csv,md}, print the scoreboard.
    With --set, every scenario gets the overrides; with --tuned, every scenario its controllers' overlays."""
    _benchmark(scenarios, controllers, out, jobs, force, plot, progress, sets, time_limit, tuned)


def _benchmark(scenarios, controllers, results, jobs, force, plot, progress, sets=(), time_limit=None,
               tuned=None) -> None:
    from wbc.results.outputs import prepare_results
    from wbc.scenario.overrides import parse_assignments
    from wbc.sweep import benchmark

    pairs = benchmark.suite(scenarios, controllers, _with_limit(parse_assignments(sets), time_limit))   # validated first
    if tuned is not None:               # every controller's overlay on each scenario: one variant per scenario
        import json

        from wbc.sweep.tune import tuned_overrides

        names = list(dict.fromkeys(p.controller for p in pairs))
        extra = {s: tuple((k, json.dumps(v)) for k, v in tuned_overrides(tuned, s, names).items())
                 for s in dict.fromkeys(p.scenario for p in pairs)}
        pairs = [benchmark.Pair(p.scenario, p.controller, p.overrides, extra[p.scenario]) for p in pairs]
        for p in pairs[::max(len(names), 1)]:
            p.load()                    # an overlay that does not fit fails before anything runs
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
    finished: dict = {}
    try:
        df = benchmark.run_suite(pairs, results, jobs=jobs, force=force, plot=plot, on_done=done,
                                 finished=finished)
    except KeyboardInterrupt:           # a signal to the command: the table of what finished
        if finished:
            import pandas as pd

            csv, md = benchmark.write_benchmark(pd.DataFrame([finished[p] for p in pairs if p in finished]),
                                                results)
            click.echo(f"\ninterrupted: {len(finished)} of {len(pairs)} pairs written: {csv} {md}", err=True)
        raise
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
@click.option("--format", "fmt", type=click.Choice(["table", "md", "csv", "json", "txt"]), default=None,
              help="Terminal table (fits the terminal or COLUMNS), markdown, CSV, JSON (a list of rows) or "
                   "txt (the table at full width) [default: the extension of -o, else table].")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write to this file instead of stdout; the format follows the extension: .json, .csv, .md or .txt.")
def scoreboard_cmd(out: Path, scenarios: tuple[str, ...], fmt: str | None, output: Path | None) -> None:
    """Per scenario (and robot) × controller: pass/fail against tests/thresholds.toml and a rank per headline metric.

    A run folder that cannot be read is named on stderr and left out (exit status 1)."""
    from wbc.results.scoreboard import format_of, read_runs, render, scoreboard

    if output is not None:
        by_name = format_of(output)                 # a bad extension fails before anything is read
        if fmt is not None and fmt != by_name and not (fmt == "table" and by_name == "txt"):
            raise WbcError(f"{output}: --format {fmt} but the extension says {by_name}")
        fmt = by_name
    problems: list[str] = []
    rows = read_runs(out, (), problems)
    have = sorted({r["scenario"] for r in rows})
    unknown = [s for s in scenarios if s not in have]
    if unknown:
        raise WbcError(f"{out}: no runs of scenario {', '.join(map(repr, unknown))}; "
                       f"it has: {', '.join(have) or 'none'}")
    text = render(scoreboard([r for r in rows if not scenarios or r["scenario"] in scenarios]), fmt or "table")
    skipped = [p for p in problems if p.endswith("skipped")]
    for p in skipped:
        click.echo(f"wbc: {p}", err=True)
    if output is None:
        click.echo(text, nl=False)
    else:
        from wbc.results.outputs import write_text

        write_text(output, text)
        click.echo(str(output))
    if skipped:
        sys.exit(1)


@cli.command("curate")
@click.argument("scenarios", nargs=-1)
@_out_option()
@click.option("--to", "dest", type=click.Path(file_okay=False, path_type=Path), default=Path("results"),
              show_default=True, help="Folder of curated (committed) results.")
@click.option("--force", is_flag=True,
              help="Replace a curated table even by one that lacks some of its runs.")
def curate_cmd(scenarios: tuple[str, ...], out: Path, dest: Path, force: bool) -> None:
    """Copy tables, figures, summaries and metadata of OUT into results/ (the only command that changes it).

    Without SCENARIOS: benchmark.{csv,md} and every scenario results/ already holds. Logs, videos
    and scenario dumps are never copied; nothing in results/ is deleted. A table that lacks runs
    the curated one holds is refused (one line naming them) unless --force."""
    from wbc.results.curate import curate

    written = curate(out, dest, list(scenarios) or None, force=force)
    for path in written:
        click.echo(str(path))
    click.echo(f"{len(written)} files curated from {out} into {dest}", err=True)


@cli.command("show")
@click.argument("scenario")
@_set_option()
@click.option("--format", "fmt", type=click.Choice(["toml", "json"]), default="toml", show_default=True,
              help="TOML (a scenario file again: it loads to the same values) or JSON.")
def show_cmd(scenario: str, sets: tuple[str, ...], fmt: str) -> None:
    """Print SCENARIO resolved, every default filled in, as the controllers see it (tasks, feet,
    wall, disturbances, each controller's settings)."""
    from wbc.scenario import overrides
    from wbc.scenario.show import show

    click.echo(show(scenario, overrides.parse_assignments(sets), fmt), nl=False)


@cli.command("plot")
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("-o", "--output", type=click.Path(), default=None,
              help="Figure file; the format follows the extension: .png, .svg or .pdf (default RUN_DIR/fig3.png). "
                   "A bare file name (fig3.pdf) is written into RUN_DIR; a path with a folder (./fig3.pdf) "
                   "is taken as given.")
def plot_cmd(run_dir: Path, output: str | None) -> None:
    """Plot a run folder as the 9 panels of the paper's figure 3 (PNG, SVG or PDF)."""
    from wbc.report.plots import figure_format, plot_run

    dest = None if output is None else plot_destination(run_dir, output)
    if dest is not None:
        figure_format(dest)                         # a bad extension fails before anything is read
    click.echo(str(plot_run(run_dir, dest)))


def plot_destination(run_dir: Path, output: str) -> Path:
    """Where ``plot -o OUTPUT`` writes: a bare file name lands in the run folder (next to its
    fig3.png, never in whatever folder the command ran from); a path with a folder part as given."""
    return run_dir / output if "/" not in output and "\\" not in output else Path(output)


cli.add_command(click.Command("bench", callback=timing_cmd.callback, params=timing_cmd.params, hidden=True,
                              help="Alias of `wbc timing`."))


def _with_video(cmd: click.Command) -> None:
    """Add --video (+ render options) to a command whose runs end in ``_rendered``: once every
    run has simulated, each is rendered in turn at normal priority, with a bar of its frames (a
    render never competes with a simulation whose step times are measured, and never waits at
    low priority for a CPU that other users hold)."""
    inner = cmd.callback

    def callback(*args, video: bool, fps: float, size, msaa: str, backend: str | None, **kwargs):
        global _rendered
        if not video:
            return inner(*args, **kwargs)
        from wbc.render.gl_backend import choose_backend

        opts = render_options(fps, size, int(msaa))
        chosen = choose_backend(backend)                    # fails before any run starts
        dests, rendered, interrupted = [], _rendered, False
        _rendered = dests.append
        try:
            return inner(*args, **kwargs)
        except SystemExit:                                  # a failed run is still rendered
            raise
        except BaseException:
            interrupted = True
            raise
        finally:
            _rendered = rendered
            if not interrupted:
                _render_all(dests, opts, chosen, kwargs.get("progress", True))

    cmd.callback = callback
    for opt in (click.option("--video/--no-video", default=False, show_default=True,
                             help="Also write video.mp4 and poster.png per run (rendered after the runs)."),
                *RENDER_OPTIONS):
        opt(cmd)


def _render_all(dests: list[Path], opts, backend: str, progress: bool) -> None:
    from wbc.cli.progress import frame_counter, progress_bar
    from wbc.render.video import render_run

    for dest in dests:
        bar = progress_bar(None, f"video {dest.parent.name}/{dest.name}", "frame", progress)
        try:
            echo_video(render_run(dest, opts, backend=backend, on_frame=frame_counter(bar)))
        except WbcError as exc:
            click.echo(f"wbc: video failed: {exc}", err=True)
        finally:
            if bar is not None:
                bar.close()


_with_video(run_cmd)
_with_video(compare_cmd)


for _cmd in (list_cmd, timing_cmd, video_cmd, report_cmd, view_cmd, robot_group, sweep_cmd, tune_cmd):
    cli.add_command(_cmd)


def main() -> None:
    """Entry point: user errors become one line on stderr and exit status 2, never a traceback;
    SIGINT and SIGTERM stop the command after it wrote what finished, with 128 + the signal's
    number (:mod:`wbc.interrupts`)."""
    import signal

    from wbc import interrupts

    from wbc.state_update import state_update_path

    try:
        state_update_path()                     # a bad WBC_STATE_UPDATE: one line, before anything runs
        with interrupts.handling(signal.SIGINT, signal.SIGTERM):
            cli.main(standalone_mode=False)
    except (click.exceptions.Abort, KeyboardInterrupt):
        click.echo(f"wbc: interrupted by {signal.Signals(interrupts.exit_status() - 128).name}", err=True)
        sys.exit(interrupts.exit_status())
    except click.BadParameter as exc:         # e.g. a path that does not exist: one line, not a usage text
        click.echo(f"wbc: error: {exc.format_message()}", err=True)
        sys.exit(2)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except WbcError as exc:
        click.echo(f"wbc: error: {exc}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
