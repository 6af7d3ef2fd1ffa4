"""``wbc timing``: per-step timing of the harness and the controllers (ratios to ``mj_step`` of
the same run, real-time factors), or, with ``--render``, of the offscreen renderer."""

from __future__ import annotations

from pathlib import Path

import click

from wbc import controller as registry
from wbc.cli.view import parse_size


@click.command("timing")
@click.option("-n", "--samples", default=None, type=click.IntRange(min=1),
              help="Timed calls per measurement [default: 2000; with --render: 150 frames].")
@click.option("-c", "--controller", "controllers", multiple=True,
              help="Controllers to time (default: every registered controller that loads).")
@click.option("--scenario", default=None,
              help="Scenario for controller timing [default: paper-wipe, or paper-wipe-ROBOT with --robot].")
@click.option("--robot", default=None, help="Robot (shipped name or description .toml) replacing the scenario's.")
@click.option("--render", is_flag=True, help="Time the offscreen renderer per OpenGL back end instead [frames/s].")
@click.option("--run-dir", type=click.Path(exists=True, file_okay=False, path_type=Path), default=None,
              help="With --render: the run folder to replay (default: a fresh paper-wipe run of pd-hold).")
@click.option("--size", default="640x480", show_default=True, callback=parse_size,
              help="With --render: frame size WIDTHxHEIGHT [px].")
@click.option("--progress/--no-progress", default=True, show_default=True,
              help="Show a progress bar of the measurements on stderr (only on a terminal).")
def timing_cmd(samples: int | None, controllers: tuple[str, ...], scenario: str | None, robot: str | None,
               render: bool, run_dir: Path | None, size, progress: bool = True) -> None:
    """Per-step timing: median/p99 of RobotState update, mj_step and controller steps, real-time factors.

    With --render: rendering rates [frames/s] per OpenGL back end."""
    if render:
        _time_render(run_dir, samples or 150, size)
        return
    from wbc.cli.bench import run_bench

    from wbc.cli.progress import progress_bar

    names = list(controllers) or [n for n, s in registry.plugin_status().items() if s == "ok"]
    bar = progress_bar(None, "timing", "stage", progress)

    def stage(what: str, done: int, total: int) -> None:
        if bar is not None:
            bar.total = total
            bar.set_postfix_str(what, refresh=False)
            bar.update(done - bar.n)
            bar.refresh()
    try:
        table = run_bench(names, samples=samples or 2000, scenario=scenario, robot=robot, on_stage=stage)
    finally:
        if bar is not None:
            bar.close()
    click.echo(table, nl=False)


def _time_render(run_dir: Path | None, frames: int, size) -> None:
    import tempfile

    from wbc.render.bench import bench_render

    with tempfile.TemporaryDirectory() as tmp:
        if run_dir is None:
            from wbc.sim.runner import run, write_results

            run_dir = write_results(run("paper-wipe", "pd-hold"), tmp)
        click.echo(bench_render(run_dir, frames, *size), nl=False)
