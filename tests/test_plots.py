"""Figures: the 9-panel Fig. 3 layout for one log, several logs and a results folder."""

from __future__ import annotations

import pathlib
import tomllib

import matplotlib
import matplotlib.image as mpimg
import numpy as np
import pandas as pd
import pytest

from wbc.report import plots
from wbc.model import load_description
from wbc.sim.recorder import log_columns

TITLES = [
    "(a) Right hand position error", "(b) Right hand force error", "(c) CoM error",
    "(d) Linear momentum", "(e) Angular momentum about the CoM",
    "(f) Right leg joint velocities", "(g) Left leg joint velocities",
    "(h) Right arm joint velocities", "(i) Left arm joint velocities",
]


def synthetic_log(robot, seed: int = 0, n: int = 400, force_axes=(True, False, False)):
    """Seeded sine waves in every log column; force columns nonzero only on ``force_axes``."""
    rng = np.random.default_rng(seed)
    cols = log_columns(robot)
    t = np.arange(n) * 0.005
    amp, freq, phase = (rng.uniform(lo, hi, len(cols))
                        for lo, hi in ((0.1, 1.0), (0.2, 3.0), (0, 6)))
    data = amp * np.sin(2 * np.pi * freq * t[:, None] + phase)
    log = pd.DataFrame(data, columns=cols)
    log["t"] = t
    for h in robot.hand_names:
        for a, f in zip("xyz", force_axes):
            if not f:
                for q in ("force", "force_des", "force_err"):
                    log[f"{h}.{q}_{a}"] = 0.0
    return log


def assert_png(path: pathlib.Path) -> None:
    assert path.is_file()
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] >= 800 and img.shape[1] >= 1000
    assert float(img[..., :3].std()) > 0.0
    assert not list(path.parent.glob(f".{path.name}.*"))     # no temp file left behind


def test_infer_force_axes(robot):
    log = synthetic_log(robot, force_axes=(True, False, True))
    assert plots.infer_force_axes(log, "right_hand") == (True, False, True)
    log.loc[:, [c for c in log if ".force" in c]] = 0.0
    log["right_hand.force_des_y"] = 2.0       # a desired force alone marks a force axis
    assert plots.infer_force_axes(log, "right_hand") == (False, True, False)


def test_fig3_figure_layout(robot):
    fig = plots.fig3_figure(synthetic_log(robot), title="synthetic", limbs=robot.description.limbs)
    assert len(fig.axes) >= 9
    assert [ax.get_title() for ax in fig.axes[:9]] == TITLES
    assert all(ax.get_xlabel() == "time [s]" for ax in fig.axes[:9])
    labels = lambda ax: [ln.get_label() for ln in ax.get_lines()]  # noqa: E731
    assert labels(fig.axes[0]) == ["y", "z"]                      # motion axes only
    assert labels(fig.axes[1]) == ["x"]                           # force axis only
    limbs = load_description("hoap2").limbs
    assert labels(fig.axes[5]) == list(limbs["right_leg"])
    assert labels(fig.axes[8]) == list(limbs["left_arm"])
    assert fig._suptitle.get_text() == "synthetic"


def test_fig3_units(robot):
    log = synthetic_log(robot)
    fig = plots.fig3_figure(log)
    y = fig.axes[2].get_lines()[0].get_ydata()                    # CoM error x in mm
    assert np.allclose(y, log["com_err_x"] * 1e3)
    fig = plots.fig3_figure(log, force_axes=(False, False, False))
    assert len(fig.axes[0].get_lines()) == 3 and not fig.axes[1].get_lines()


def test_plot_fig3_writes_png(robot, tmp_path):
    backend = matplotlib.get_backend()
    out = plots.plot_fig3(synthetic_log(robot), tmp_path / "sub" / "fig3.png", title="t")
    assert out == tmp_path / "sub" / "fig3.png"
    assert_png(out)
    assert matplotlib.get_backend() == backend


def test_missing_columns_are_reported(robot):
    log = synthetic_log(robot).drop(columns=["p_x"])
    with pytest.raises(ValueError, match="p_x"):
        plots.fig3_figure(log)


def test_plot_compare(robot, tmp_path):
    logs = {"alpha": synthetic_log(robot, 1), "beta": synthetic_log(robot, 2, n=300)}
    fig = plots.compare_figure(logs, title="two", limbs=robot.description.limbs)
    assert len(fig.axes) >= 9
    assert [ax.get_title() for ax in fig.axes[:5]] == TITLES[:5]
    assert fig.axes[5].get_title().startswith(TITLES[5])
    assert len(fig.axes[5].get_lines()) == 2                      # one norm per controller
    assert len(fig.axes[2].get_lines()) == 6                      # 3 axes x 2 controllers
    colours = {ln.get_color() for ln in fig.axes[5].get_lines()}
    assert len(colours) == 2
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["alpha", "beta"]
    norm = fig.axes[6].get_lines()[0].get_ydata()
    cols = [f"dq.{j}" for j in load_description("hoap2").limbs["left_leg"]]
    assert np.allclose(norm, np.linalg.norm(logs["alpha"][cols].to_numpy(), axis=1))
    assert_png(plots.plot_compare(logs, tmp_path / "compare.png"))
    with pytest.raises(ValueError):
        plots.compare_figure({})


@pytest.mark.slow
def test_plot_run_on_real_results(tmp_path):
    from wbc.sim.runner import run, write_results
    from wbc.scenario import load_scenario, parse_scenario

    raw = tomllib.loads(pathlib.Path(load_scenario("stand").source).read_text())
    raw["duration"] = 0.2
    result = run(parse_scenario(raw, "stand-short"), "pd-hold")
    run_dir = write_results(result, tmp_path / "results")
    out = plots.plot_run(run_dir)
    assert out == run_dir / "fig3.png"
    assert_png(out)
    other = plots.plot_run(run_dir, tmp_path / "elsewhere.png")
    assert_png(other)
    from click.testing import CliRunner

    from wbc.cli.main import cli

    res = CliRunner().invoke(cli, ["plot", str(run_dir), "-o", str(tmp_path / "x.svg")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "x.svg").read_bytes().lstrip().startswith(b"<?xml")


@pytest.mark.slow
@pytest.mark.parametrize("ext", ["svg", "pdf"])
def test_vector_formats_follow_the_extension(tmp_path, robot, ext):
    """``-o x.svg`` writes an SVG document, ``x.pdf`` a PDF file (not PNG bytes); an unknown
    extension is one clear error."""
    import xml.etree.ElementTree as ET

    from wbc.errors import WbcError

    log = synthetic_log(robot)
    out = plots.plot_fig3(log, tmp_path / f"fig.{ext}", markers=[(0.5, "phase")])
    data = out.read_bytes()
    if ext == "svg":
        root = ET.fromstring(data)
        assert root.tag == "{http://www.w3.org/2000/svg}svg"
        assert len(root.findall(".//{http://www.w3.org/2000/svg}path")) > 100        # vector curves
    else:
        assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")
    with pytest.raises(WbcError, match=r"\.png, \.svg, \.pdf"):
        plots.plot_fig3(log, tmp_path / "fig.jpg")


def test_compare_leaves_out_the_reference_and_has_a_log_view(robot):
    logs = {"pd-hold": synthetic_log(robot, 1), "alpha": synthetic_log(robot, 2)}
    fig = plots.compare_figure(logs, markers=[(0.5, "switch")])
    colours = {line.get_color() for ax in fig.axes[:9] for line in ax.get_lines()}
    from wbc.report.colours import controller_colour

    assert controller_colour("pd-hold") not in colours and controller_colour("alpha") in colours   # pd-hold left out
    assert len(fig.legends) == 1 and [t.get_text() for t in fig.legends[0].get_texts()] == ["alpha"]
    assert any(abs(line.get_xdata()[0] - 0.5) < 1e-12 for line in fig.axes[0].get_lines()
               if len(line.get_xdata()) == 2)                 # the marker line
    both = plots.compare_figure(logs, baseline=True)
    assert [t.get_text() for t in both.legends[0].get_texts()] == ["pd-hold", "alpha"]
    logfig = plots.compare_figure(logs, log_scale=True, limbs=robot.description.limbs)
    panels = [ax for ax in logfig.axes if ax.get_title()][:9]
    assert all(ax.get_yscale() == "log" for ax in panels)
    ys = panels[2].get_lines()[0].get_ydata()                 # (c) CoM error magnitude [mm]
    cols = [f"com_err_{a}" for a in "xyz"]
    assert np.allclose(ys, np.maximum(np.linalg.norm(logs["alpha"][cols].to_numpy(), axis=1) * 1e3, 1e-12))
