"""Command line: ``wbc list | run | compare | benchmark | plot | bench``."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click

from wbc import controller as registry
from wbc.errors import WbcError
from wbc.sweep_cli import sweep_cmd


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


_SET_HELP = ("Override a scenario value before validation, as if the file said so "
             "(repeatable): e.g. --set wall.stiffness=2000 --set disturbances.pushes.0.force=[5,0,0].")


def _set_option(cmd):
    return click.option("--set", "sets", multiple=True, metavar="KEY.PATH=VALUE", help=_SET_HELP)(cmd)


def _load_scenario(scenario: str, sets: tuple[str, ...]):
    """The scenario with its ``--set`` overrides (applied to the raw file, then validated)."""
    from wbc import overrides

    return overrides.load(scenario, overrides.parse_assignments(sets))


def _run_one(scenario, name: str, results: Path, progress: bool, plot: bool):
    from wbc.runner import Run, write_results

    bar, update = _progress(scenario.n_steps, f"{scenario.name}/{name}", progress)
    try:
        result = Run(scenario, name).execute(update)
    finally:
        if bar is not None:
            bar.close()
    dest = write_results(result, results)
    if plot:
        from wbc.plots import plot_run

        plot_run(dest)
    return result, dest


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="wbc")
def cli() -> None:
    """Compare whole-body controllers of humanoid robots on identical MuJoCo experiments."""


@cli.command("list")
def list_cmd() -> None:
    """List the shipped scenarios and the registered controllers (with plugin load status)."""
    from wbc.scenario import load_scenario, shipped_scenarios

    click.echo("scenarios:")
    for name in shipped_scenarios():
        try:
            sc = load_scenario(name)
            click.echo(f"  {name:<22} {sc.duration:5.1f} s  {sc.description.splitlines()[0] if sc.description else ''}")
        except WbcError as exc:
            click.echo(f"  {name:<22} INVALID: {exc}")
    click.echo("controllers:")
    for name, status in registry.plugin_status().items():
        click.echo(f"  {name:<22} {status}")


@cli.command("run")
@click.argument("scenario")
@click.option("-c", "--controller", "controllers", multiple=True, required=True,
              help="Registered controller name (repeatable).")
@click.option("--results", type=click.Path(path_type=Path), default=Path("results"), show_default=True,
              help="Folder receiving results/<scenario>/<controller>/.")
@click.option("--progress/--no-progress", default=True, show_default=True)
@click.option("--plot/--no-plot", default=False, show_default=True, help="Also write fig3.png.")
@_set_option
def run_cmd(scenario: str, controllers: tuple[str, ...], results: Path, progress: bool, plot: bool,
            sets: tuple[str, ...]) -> None:
    """Run SCENARIO (shipped name or .toml path) with each -c controller; print the summary."""
    from wbc.tables import summary_frame, to_markdown

    sc = _load_scenario(scenario, sets)
    summaries = []
    for name in controllers:
        registry.load_factory(name)            # unknown names fail before any run starts
    for name in controllers:
        result, dest = _run_one(sc, name, results, progress, plot)
        summaries.append({"controller": name, **result.summary})
        click.echo(f"{name}: {result.status}{' (' + result.reason + ')' if result.reason else ''} -> {dest}",
                   err=True)
    click.echo(to_markdown(summary_frame(summaries, sc.wall.hand)), nl=False)
    if any(s["status"] != "ok" for s in summaries):
        sys.exit(1)


@cli.command("compare")
@click.argument("scenario", required=False)
@click.option("--all", "all_", is_flag=True, help="Every scenario: the same as `wbc benchmark`.")
@click.option("-c", "--controller", "controllers", multiple=True,
              help="Controllers to compare (default: every registered controller that loads).")
@click.option("--results", type=click.Path(path_type=Path), default=Path("results"), show_default=True)
@click.option("--progress/--no-progress", default=True, show_default=True)
@click.option("--plot/--no-plot", default=True, show_default=True,
              help="Write fig3.png per run and an overlay figure compare.png.")
@_set_option
def compare_cmd(scenario: str | None, all_: bool, controllers: tuple[str, ...], results: Path, progress: bool,
                plot: bool, sets: tuple[str, ...]) -> None:
    """Run SCENARIO for every controller; print a markdown table, write compare.csv/.md.
    With --all, run the whole benchmark instead (see `wbc benchmark`)."""
    if all_:
        if scenario:
            raise click.UsageError("give either SCENARIO or --all, not both")
        _benchmark((), controllers, results, None, False, False, progress, sets)
        return
    if not scenario:
        raise click.UsageError("missing SCENARIO (or --all)")
    from wbc.tables import summary_frame, to_markdown, write_tables

    sc = _load_scenario(scenario, sets)
    names = list(controllers) or [n for n, s in registry.plugin_status().items() if s == "ok"]
    summaries, logs = [], {}
    for name in names:
        try:
            result, _ = _run_one(sc, name, results, progress, plot)
        except WbcError as exc:          # a controller that cannot even start is a row, not a crash
            summaries.append({"controller": name, "status": "error", "t_end": 0.0, "reason": str(exc)})
            click.echo(f"{name}: error: {exc}", err=True)
            continue
        summaries.append({"controller": name, **result.summary})
        logs[name] = result.log
    df = summary_frame(summaries, sc.wall.hand)
    csv, md = write_tables(df, results / sc.name / "compare")
    if plot and logs:
        from wbc.plots import plot_compare

        plot_compare(logs, results / sc.name / "compare.png", title=sc.name)
    click.echo(to_markdown(df), nl=False)
    click.echo(f"written: {csv} {md}", err=True)


@cli.command("benchmark")
@click.option("-s", "--scenario", "scenarios", multiple=True,
              help="Scenarios (default: every shipped scenario).")
@click.option("-c", "--controller", "controllers", multiple=True,
              help="Controllers (default: every registered controller that loads).")
@click.option("--results", type=click.Path(path_type=Path), default=Path("results"), show_default=True)
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes [default: one per CPU].")
@click.option("--force", is_flag=True, help="Re-run every pair, even those up to date.")
@click.option("--plot/--no-plot", default=False, show_default=True, help="Write fig3.png per run.")
@click.option("--progress/--no-progress", default=True, show_default=True)
@_set_option
def benchmark_cmd(scenarios, controllers, results: Path, jobs, force: bool, plot: bool, progress: bool,
                  sets: tuple[str, ...]) -> None:
    """Run every scenario × controller (only what changed), write results/benchmark.{csv,md}."""
    _benchmark(scenarios, controllers, results, jobs, force, plot, progress, sets)


def _benchmark(scenarios, controllers, results, jobs, force, plot, progress, sets=()) -> None:
    from wbc import benchmark
    from wbc.overrides import parse_assignments

    pairs = benchmark.suite(scenarios, controllers, parse_assignments(sets))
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
    click.echo(to_markdown_headline(df), nl=False)
    click.echo(f"{len(todo)} runs in {time.perf_counter() - t0:.1f} s; written: {csv} {md}", err=True)


def to_markdown_headline(df) -> str:
    from wbc.benchmark import headline
    from wbc.tables import to_markdown

    return to_markdown(headline(df))


@cli.command("plot")
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("-o", "--output", type=click.Path(path_type=Path), default=None,
              help="PNG path (default RUN_DIR/fig3.png).")
def plot_cmd(run_dir: Path, output: Path | None) -> None:
    """Plot a run folder in the layout of the paper's Fig. 3 (9 panels)."""
    from wbc.plots import plot_run

    click.echo(str(plot_run(run_dir, output)))


@cli.command("bench")
@click.option("-n", "--samples", default=2000, show_default=True, help="Timed calls per measurement.")
@click.option("-c", "--controller", "controllers", multiple=True,
              help="Controllers to time (default: every registered controller that loads).")
@click.option("--scenario", default="paper-wipe", show_default=True, help="Scenario for controller timing.")
def bench_cmd(samples: int, controllers: tuple[str, ...], scenario: str) -> None:
    """Print median/p99 of RobotState update, mj_step, controller steps and run real-time factors."""
    from wbc.bench import run_bench

    names = list(controllers) or [n for n, s in registry.plugin_status().items() if s == "ok"]
    click.echo(run_bench(names, samples=samples, scenario=scenario), nl=False)


# -- seeing results: wbc video | report | view | bench-render, and --video on run/compare -------
def _parse_size(ctx, param, value: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in value.lower().split("x"))
    except ValueError:
        raise click.BadParameter(f"expected WIDTHxHEIGHT in pixels, e.g. 640x480, got {value!r}") from None
    return w, h


def _render_options(fps: float, size: tuple[int, int], msaa: int):
    from wbc.video import RenderOptions

    return RenderOptions(fps=fps, width=size[0], height=size[1], msaa=msaa).validate("--fps/--size/--msaa")


_RENDER_OPTIONS = (
    click.option("--fps", type=float, default=30.0, show_default=True, help="Video frame rate [1/s]."),
    click.option("--size", default="640x480", show_default=True, callback=_parse_size,
                 help="Frame size WIDTHxHEIGHT [px] (even numbers)."),
    click.option("--msaa", type=click.Choice(["0", "2", "4", "8"]), default="0", show_default=True,
                 help="Anti-aliasing samples (0 = off, fastest; 4 = smoother edges, ~2x CPU per frame)."),
    click.option("--backend", type=click.Choice(["egl", "osmesa"]), default=None,
                 help="Offscreen OpenGL back end (default: $MUJOCO_GL, else egl, else osmesa)."),
)


def _echo_video(res) -> None:
    click.echo(f"{res.video} ({res.frames} frames, {res.render_fps:.1f} frames/s with {res.backend}), {res.poster}",
               err=True)


@cli.command("video")
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("-o", "--output", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Folder for video.mp4 and poster.png (default RUN_DIR).")
def video_cmd(run_dir: Path, output: Path | None, fps: float, size, msaa: str, backend: str | None) -> None:
    """Render a run folder offscreen: RUN_DIR/video.mp4 (H.264) and RUN_DIR/poster.png."""
    from wbc.video import render_run

    res = render_run(run_dir, _render_options(fps, size, int(msaa)), output, backend)
    _echo_video(res)
    click.echo(res.video)


for _opt in reversed(_RENDER_OPTIONS):
    _opt(video_cmd)


def _with_video(cmd: click.Command) -> None:
    """Add --video (+ render options) to a command that runs scenarios through ``_run_one``: each
    finished run starts rendering in a worker process while the next run simulates."""
    inner = cmd.callback

    def callback(*args, video: bool, fps: float, size, msaa: str, backend: str | None, **kwargs):
        global _run_one
        if not video:
            return inner(*args, **kwargs)
        from wbc.video import choose_backend, start_render

        opts = _render_options(fps, size, int(msaa))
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
                    _echo_video(job.wait())
                except WbcError as exc:
                    click.echo(f"wbc: video failed: {exc}", err=True)

    cmd.callback = callback
    for opt in (click.option("--video/--no-video", default=False, show_default=True,
                             help="Also write video.mp4 and poster.png per run."), *_RENDER_OPTIONS):
        opt(cmd)


_with_video(run_cmd)
_with_video(compare_cmd)


@cli.command("report")
@click.argument("results_dir", type=click.Path(exists=True, file_okay=False, path_type=Path), default=Path("results"))
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="HTML path (default RESULTS_DIR/report.html).")
def report_cmd(results_dir: Path, output: Path | None) -> None:
    """One self-contained HTML page of every run folder: table, plots, posters, metadata."""
    from wbc.report import build_report

    path, problems = build_report(results_dir, output)
    for p in problems:
        click.echo(f"wbc: report: {p}", err=True)
    click.echo(str(path))


@cli.command("view")
@click.argument("scenario")
@click.option("-c", "--controller", required=True, help="Registered controller name.")
@click.option("--speed", type=float, default=1.0, show_default=True, help="Simulated seconds per wall second.")
def view_cmd(scenario: str, controller: str, speed: float) -> None:
    """Open the interactive MuJoCo viewer and step CONTROLLER on SCENARIO live (needs a display)."""
    from wbc.viewer import view

    view(scenario, controller, speed)


@cli.command("bench-render")
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False, path_type=Path), required=False)
@click.option("-n", "--frames", default=150, show_default=True, help="Frames per measurement.")
@click.option("--size", default="640x480", show_default=True, callback=_parse_size, help="WIDTHxHEIGHT [px].")
def bench_render_cmd(run_dir: Path | None, frames: int, size) -> None:
    """Print rendering rates [frames/s] per OpenGL back end (default run: paper-wipe with pd-hold)."""
    import tempfile

    from wbc.video import bench_render

    with tempfile.TemporaryDirectory() as tmp:
        if run_dir is None:
            from wbc.runner import run, write_results

            run_dir = write_results(run("paper-wipe", "pd-hold"), tmp)
        click.echo(bench_render(run_dir, frames, *size), nl=False)


cli.add_command(sweep_cmd)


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
