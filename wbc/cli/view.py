"""Commands that look at things: ``wbc list``, ``video``, ``report``, ``view`` and the render
options ``--video`` adds to ``run``/``compare`` (registered on the group by :mod:`wbc.cli`)."""

from __future__ import annotations

from pathlib import Path

import click

from wbc import controller as registry
from wbc.errors import WbcError


@click.command("list")
def list_cmd() -> None:
    """List the shipped scenarios, the registered controllers (with plugin load status) and robots."""
    import shutil
    import textwrap

    from wbc.scenario.load import load_scenario, shipped_scenarios

    width = max(60, min(shutil.get_terminal_size((100, 24)).columns, 120))

    def row(name: str, text: str) -> None:
        click.echo(textwrap.fill(text, width, initial_indent=f"  {name:<24}", subsequent_indent=" " * 26))
    click.echo("scenarios:")
    for name in shipped_scenarios():
        try:
            sc = load_scenario(name)
            row(name, f"{sc.duration:g} s: {first_paragraph(sc.description)}")
        except WbcError as exc:
            row(name, f"INVALID: {exc}")
    click.echo("controllers:")
    for name, status in registry.plugin_status().items():
        row(name, status)
    from wbc.model.description import load_description, shipped_robots

    click.echo("robots:")
    for name in shipped_robots():
        try:
            d = load_description(name)
            row(name, f"{d.mjcf.name}: hands {', '.join(h.name for h in d.hands)}; "
                      f"feet {', '.join(f.name for f in d.feet)}; postures {', '.join(d.postures)}")
        except WbcError as exc:
            row(name, f"INVALID: {exc}")


def first_paragraph(text: str) -> str:
    """The first paragraph of ``text`` as one line (whole sentences, never cut mid-phrase)."""
    return " ".join(text.strip().split("\n\n")[0].split()) if text else ""


def parse_size(ctx, param, value: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in value.lower().split("x"))
    except ValueError:
        raise click.BadParameter(f"expected WIDTHxHEIGHT in pixels, e.g. 640x480, got {value!r}") from None
    return w, h



def render_options(fps: float, size: tuple[int, int], msaa: int):
    from wbc.render.video import RenderOptions

    return RenderOptions(fps=fps, width=size[0], height=size[1], msaa=msaa).validate("--fps/--size/--msaa")


RENDER_OPTIONS = (
    click.option("--fps", type=float, default=30.0, show_default=True, help="Video frame rate [1/s]."),
    click.option("--size", default="640x480", show_default=True, callback=parse_size,
                 help="Frame size WIDTHxHEIGHT [px] (even numbers)."),
    click.option("--msaa", type=click.Choice(["0", "2", "4", "8"]), default="4", show_default=True,
                 help="Anti-aliasing samples (4 = smooth edges; 0 = off, about half the CPU per frame)."),
    click.option("--backend", type=click.Choice(["egl", "osmesa"]), default=None,
                 help="Offscreen OpenGL back end (default: $MUJOCO_GL, else egl, else osmesa)."),
)


def echo_video(res) -> None:
    click.echo(f"{res.video} ({res.frames} frames, {res.render_fps:.1f} frames/s with {res.backend}), {res.poster}",
               err=True)


@click.command("video")
@click.argument("run_dirs", nargs=-1, required=True, type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Video file (.mp4); the poster is written beside it as .png (default RUN_DIR/video.mp4; "
                   "several runs: side-by-side.mp4 in the first run's scenario folder).")
@click.option("--progress/--no-progress", default=True, show_default=True,
              help="Show a progress bar of frames on stderr (only on a terminal).")
def video_cmd(run_dirs: tuple[Path, ...], output: Path | None, progress: bool, fps: float, size, msaa: str,
              backend: str | None) -> None:
    """Render a run folder offscreen: RUN_DIR/video.mp4 (H.264) and RUN_DIR/poster.png.

    Several RUN_DIRS: one video with the runs side by side, in sync."""
    from wbc.cli.progress import frame_counter, progress_bar
    from wbc.render.video import render_run

    if output is not None and output.suffix.lower() != ".mp4":
        raise click.BadParameter(f"expected a file name ending in .mp4, got {str(output)!r}", param_hint="-o/--output")
    bar = progress_bar(None, "video", "frame", progress)
    try:
        if len(run_dirs) > 1:
            from wbc.render.side_by_side import render_side_by_side

            res = render_side_by_side(list(run_dirs), output or run_dirs[0].parent / "side-by-side.mp4",
                                      render_options(fps, size, int(msaa)), backend, frame_counter(bar))
        else:
            res = render_run(run_dirs[0], render_options(fps, size, int(msaa)), output, backend, frame_counter(bar))
    finally:
        if bar is not None:
            bar.close()
    echo_video(res)
    click.echo(res.video)


for _opt in reversed(RENDER_OPTIONS):
    _opt(video_cmd)


@click.command("report")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Folder of run folders to report [default: runs/ if it exists, else the curated results/].")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="HTML file (default OUT/report.html).")
@click.option("--progress/--no-progress", default=True, show_default=True,
              help="Show a progress bar of the figures drawn on stderr (only on a terminal).")
def report_cmd(out: Path | None, output: Path | None, progress: bool) -> None:
    """One self-contained HTML page of a results folder: scoreboard, table, figures, posters, metadata."""
    from wbc.cli.progress import frame_counter, progress_bar
    from wbc.report.page import build_report

    if out is None:
        out = Path("runs") if Path("runs").is_dir() else Path("results")
    bar = progress_bar(None, "report figures", "figure", progress)
    try:
        path, problems = build_report(out, output, on_plot=frame_counter(bar))
    finally:
        if bar is not None:
            bar.close()
    for p in problems:
        click.echo(f"wbc: report: {p}", err=True)
    click.echo(str(path))


@click.command("view")
@click.argument("scenario")
@click.option("-c", "--controller", required=True, help="Registered controller name.")
@click.option("--speed", type=float, default=1.0, show_default=True, help="Simulated seconds per wall second.")
def view_cmd(scenario: str, controller: str, speed: float) -> None:
    """Open the interactive MuJoCo viewer and step CONTROLLER on SCENARIO live (needs a display)."""
    from wbc.render.viewer import view

    view(scenario, controller, speed)
