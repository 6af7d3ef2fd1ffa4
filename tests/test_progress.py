"""Long commands report progress (tqdm on stderr, only on a terminal) and ``--video`` renders
after the runs at normal priority instead of waiting at nice 19 for a free CPU."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from tests.conftest import scenario_variant
from wbc.sim.runner import run, write_results


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    """OUT/stand-short/{pd-hold,rns}: 0.1 s stand runs."""
    out = tmp_path_factory.mktemp("runs")
    sc = scenario_variant("stand", lambda raw: raw.update(duration=0.1, name="stand-short"), source="stand-short")
    return out, [write_results(run(sc, c), out) for c in ("pd-hold", "rns")]


def test_bars_are_off_on_request_and_off_a_terminal(monkeypatch):
    from wbc.cli.progress import frame_counter, progress_bar

    assert progress_bar(10, "x", "run", enabled=False) is None
    monkeypatch.setattr("sys.stderr", io.StringIO())          # not a terminal: tqdm draws nothing
    bar = progress_bar(10, "x", "run")
    assert bar.disable
    bar.close()
    from tqdm import tqdm

    bar = tqdm(total=None, file=io.StringIO())
    on_frame = frame_counter(bar)
    on_frame(3, 7)                                           # the renderer's count sets the total
    on_frame(5, 7)
    assert (bar.n, bar.total) == (5, 7)
    bar.close()


def test_video_renders_after_every_run_at_normal_priority(tmp_path, monkeypatch):
    """``run --video``: no render starts while runs simulate (a low-priority worker then starves
    on a busy machine); after the last run, each run folder is rendered in turn with a frame bar."""
    import os

    import wbc.render.gl_backend
    import wbc.render.video
    from wbc.cli.main import cli

    out = tmp_path / "runs"
    calls = []

    def fake_render_run(dest, opts, out_dir=None, backend=None, on_frame=None):
        calls.append((Path(dest).name, sorted(p.parent.name for p in out.glob("*/*/summary.json")),
                      os.getpriority(os.PRIO_PROCESS, 0), callable(on_frame)))
        on_frame(1, 1)
        return wbc.render.video.VideoResult(str(Path(dest) / "video.mp4"), str(Path(dest) / "poster.png"), 1, 0.1, 10.0, backend)

    def no_background(*a, **k):
        raise AssertionError("a render started while runs still simulate")
    monkeypatch.setattr(wbc.render.gl_backend, "choose_backend", lambda b=None: "egl")
    monkeypatch.setattr(wbc.render.video, "render_run", fake_render_run)
    monkeypatch.setattr(wbc.render.video, "start_render", no_background)
    res = CliRunner().invoke(cli, ["run", "stand", "--set", "duration=0.05", "-c", "pd-hold", "-c", "rns",
                                   "--video", "--out", str(out)])
    assert res.exit_code in (0, 1), res.output
    base = os.getpriority(os.PRIO_PROCESS, 0)
    assert calls == [("pd-hold", ["pd-hold", "rns"], base, True), ("rns", ["pd-hold", "rns"], base, True)]


def test_render_worker_reports_every_frame(short_runs, tmp_path):
    from tests.test_video import _gl_backend
    from wbc.render.video import RenderJob, RenderOptions

    backend = _gl_backend()
    frames = []
    job = RenderJob(short_runs[1][0], RenderOptions(fps=30.0, width=64, height=48, msaa=0), tmp_path, backend)
    res = job.wait(lambda done, total: frames.append((done, total)))
    assert res.frames == 4                                   # floor(0.1 s · 30/s) + 1
    assert frames == [(k, 4) for k in range(1, 5)]
    assert json.loads(json.dumps(res.__dict__))["video"].endswith("video.mp4")


def test_report_counts_its_figures(short_runs):
    from wbc.report.page import build_report

    out, _ = short_runs
    seen = []
    build_report(out, on_plot=lambda done, total: seen.append((done, total)))
    assert seen[0] == (0, 1) and seen[-1] == (1, 1)
    seen.clear()
    build_report(out, on_plot=lambda done, total: seen.append((done, total)))   # from the cache
    assert seen == [(1, 1)]


@pytest.mark.slow
def test_timing_reports_its_stages():
    from wbc.cli.bench import run_bench

    seen = []
    run_bench(["pd-hold"], samples=20, scenario="stand", on_stage=lambda *a: seen.append(a))
    assert [w for w, _, _ in seen] == ["mj_step", "RobotState update", "tasks.update", "stand run",
                                       "pd-hold run", "done"]
    assert [d for _, d, _ in seen] == [0, 1, 2, 3, 4, 5] and {t for _, _, t in seen} == {5}
