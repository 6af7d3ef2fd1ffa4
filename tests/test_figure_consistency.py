"""Figures agree with each other and with the scoreboard: one colour per controller whichever
controllers are present, the scoreboard's units, plain tick labels, the reference in the legend,
marker labels that do not overprint, the wall hand of the scenario (not a fixed right hand), and
sweep figures with named axes, constants shown as constants and failures off the axis."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tests.conftest import scenario_variant
from tests.test_plots import synthetic_log
from wbc.report import plots
from wbc.report.colours import CONTROLLER_COLOURS, PLUGIN_COLOURS, controller_colour


def _line_colours(fig) -> list[str]:
    return [ln.get_color() for ax in fig.axes[:9] for ln in ax.get_lines() if len(ln.get_xdata()) > 2]


def test_a_controller_keeps_its_colour_whoever_else_is_plotted(robot):
    one = plots.compare_figure({"rns": synthetic_log(robot, 1)})
    three = plots.compare_figure({"qp": synthetic_log(robot, 2), "my-plugin": synthetic_log(robot, 3),
                                  "rns": synthetic_log(robot, 1)})
    assert set(_line_colours(one)) == {CONTROLLER_COLOURS["rns"]}
    assert set(_line_colours(three)) == {CONTROLLER_COLOURS["rns"], CONTROLLER_COLOURS["qp"],
                                         controller_colour("my-plugin")}
    legend = {t.get_text(): h.get_color() for t, h in zip(three.legends[0].get_texts(), three.legends[0].legend_handles)}
    assert legend == {"qp": "#d62728", "my-plugin": controller_colour("my-plugin"), "rns": "#1f77b4"}
    assert {"rns", "rns-ns", "osc", "qp", "pd-hold", "placo"} <= set(CONTROLLER_COLOURS)
    assert len(set(CONTROLLER_COLOURS.values())) == len(CONTROLLER_COLOURS)
    assert controller_colour("my-plugin") in PLUGIN_COLOURS
    assert not set(PLUGIN_COLOURS) & set(CONTROLLER_COLOURS.values())
    assert controller_colour("my-plugin") == controller_colour("my-plugin")          # from the name only


def test_fig3_uses_the_scoreboard_units(robot):
    from wbc.results.scoreboard import HEADLINE

    units = {m.key: m.unit for m in HEADLINE}
    log = synthetic_log(robot)
    fig = plots.fig3_figure(log)
    assert fig.axes[1].get_ylabel() == f"force error [{units['hand.force_err_rms_task']}]"       # mN
    assert fig.axes[3].get_ylabel() == f"linear momentum [{units['p_peak_after_startup']}]"                    # g m/s
    assert fig.axes[4].get_ylabel() == f"angular momentum [{units['l_peak_after_startup']}]"                   # g m²/s
    assert np.allclose(fig.axes[1].get_lines()[0].get_ydata(), log["right_hand.force_err_x"] * 1e3)
    assert np.allclose(fig.axes[3].get_lines()[0].get_ydata(), log["p_x"] * 1e3)
    assert np.allclose(fig.axes[4].get_lines()[0].get_ydata(), log["l_x"] * 1e3)


def test_tick_labels_are_plain_numbers_in_the_unit_shown(robot):
    log = synthetic_log(robot)
    for a in "xyz":
        log[f"com_err_{a}"] *= 1e-5                     # CoM errors of a few µm: 0.00x mm on the axis
    fig = plots.fig3_figure(log)
    fig.draw_without_rendering()
    ax = fig.axes[2]
    assert ax.yaxis.get_offset_text().get_text() == ""  # no ×10⁻³ above the axis
    pairs = [(t.get_text(), v) for t, v in zip(ax.get_yticklabels(), ax.get_yticks()) if t.get_text()]
    assert len(pairs) >= 3
    for text, value in pairs:                           # each label is its tick's value in mm
        assert float(text.replace("−", "-")) == pytest.approx(value, abs=1e-12) and len(text) <= 9, text


def test_the_reference_curve_is_in_the_legend(robot):
    log = synthetic_log(robot)
    log["right_hand.pos_des_z"] = np.linspace(0.0, 0.02, len(log))      # a moving reference
    log["right_hand.force_des_x"] = np.linspace(0.0, 3.0, len(log))
    for fig in (plots.fig3_figure(log), plots.compare_figure({"rns": log, "qp": log})):
        for ax in fig.axes[:2]:
            assert "reference" in [t.get_text() for t in ax.get_legend().get_texts()], ax.get_title()


def test_close_marker_labels_do_not_overprint(robot):
    from wbc.report.marks import label_rows

    assert label_rows([1.0, 2.0, 2.01, 2.02, 6.0], span=10.0) == [0, 0, 1, 2, 0]
    fig = plots.fig3_figure(synthetic_log(robot), markers=[(1.0, "phase"), (1.01, "push")])
    offsets = [a.xyann[1] for a in fig.axes[0].texts if a.get_text() in ("phase", "push")]
    assert len(offsets) == 2 and offsets[0] != offsets[1]


@pytest.fixture(scope="module")
def left_hand_run(tmp_path_factory):
    """0.3 s of paper-wipe with the wall, the force task and the motion on the left hand."""
    from wbc.sim.runner import run, write_results

    def mutate(raw):
        raw.update(duration=0.3, name="left-wipe")
        raw["wall"]["hand"] = "left_hand"
        raw["switch"]["time"] = 0.2
        hands = raw["tasks"]["hands"]
        hands["left_hand"], hands["right_hand"] = hands["right_hand"], hands["left_hand"]
        for segments in (hands["left_hand"]["position"]["z"], hands["left_hand"]["force"]["x"]):
            for seg in segments:                       # the 4 s task in 0.2 s
                seg["until"] /= 20.0
    sc = scenario_variant("paper-wipe", mutate, source="left-wipe")
    return write_results(run(sc, "rns"), tmp_path_factory.mktemp("runs"))


@pytest.mark.slow
def test_fig3_and_the_report_follow_the_wall_hand(left_hand_run):
    from wbc.results.runs import load_entry

    fig = plots.fig3_figure(pd.read_parquet(left_hand_run / "log.parquet"), hand="left_hand")
    assert fig.axes[1].get_title() == "(b) Left hand force error" and fig.axes[1].get_lines()
    out = plots.plot_run(left_hand_run)
    assert out.is_file()
    problems: list[str] = []
    assert load_entry(left_hand_run, problems).hand == "left_hand", problems


# -- sweeps ----------------------------------------------------------------------------------------
def _sweep_table() -> pd.DataFrame:
    rows = []
    for c in ("pd-hold", "rns"):
        for k, f in enumerate((2.0, 10.0, 30.0)):
            ok = f < 30.0
            rows.append({"controller": c, "disturbances.pushes.0.force.0": f, "status": "ok" if ok else "fell",
                         "t_end": 2.0 if ok else 0.7, "tau_peak_after_startup": 1.107 + 1e-13 * k,      # a 1e-13 spread
                         "com_err_max": 0.002 * (1 + k) * (2 if c == "rns" else 1)})
    return pd.DataFrame(rows)


def test_sweep_axes_are_named_with_units_and_constants_shown_as_such():
    from wbc.report.sweep_plots import metric_figure, parameter_label

    assert parameter_label("disturbances.pushes.0.force.0") == "push 1 force x [N]"
    assert parameter_label("tasks.com.kp") == "CoM gain K_p [1/s²]"
    assert parameter_label("something.else") == "something.else"
    fig = metric_figure(_sweep_table(), "disturbances.pushes.0.force.0", ["com_err_max", "tau_peak_after_startup"])
    fig.draw_without_rendering()
    com, strip, tau = fig.axes[0], fig.axes[1], fig.axes[2]
    assert com.get_title() == "CoM err max [mm]"
    assert np.allclose(sorted(com.get_lines()[0].get_ydata()), [2.0, 4.0])        # in mm, as the scoreboard
    assert tau.get_title().startswith("torque peak [N m] — constant")
    assert [t.get_text() for t in tau.get_yticklabels()] == ["1.107"]             # not 1.10700000000001
    assert strip.get_xlabel() == "push 1 force x [N]"


def test_sweep_failures_sit_in_a_strip_one_row_per_controller():
    from wbc.report.sweep_plots import metric_figure

    fig = metric_figure(_sweep_table(), "disturbances.pushes.0.force.0", ["com_err_max"])
    main, strip = fig.axes[0], fig.axes[1]
    assert not [ln for ln in main.get_lines() if ln.get_marker() == "x"]
    crosses = [ln for ln in strip.get_lines() if ln.get_marker() == "x"]
    assert [tuple(ln.get_ydata()) for ln in crosses] == [(0.0,), (1.0,)]          # one row each
    assert [ln.get_color() for ln in crosses] == [controller_colour("pd-hold"), controller_colour("rns")]
    assert all(tuple(ln.get_xdata()) == (30.0,) for ln in crosses)


def test_sweep_status_counts_are_a_table_not_a_crosstab(tmp_path):
    import json

    from wbc.report.sweep_plots import report_section, status_table, status_text

    df = _sweep_table()
    t = status_table(df)
    assert t.to_dict("records") == [
        {"controller": "pd-hold", "runs": 3, "ok": 2, "fell": 1, "stayed ok [%]": 66.7},
        {"controller": "rns", "runs": 3, "ok": 2, "fell": 1, "stayed ok [%]": 66.7}]
    assert status_text(df).splitlines()[0].split() == ["controller", "runs", "ok", "fell", "stayed", "ok", "[%]"]
    folder = tmp_path / "s"
    folder.mkdir()
    df.to_parquet(folder / "table.parquet")
    (folder / "sweep.json").write_text(json.dumps({"name": "s", "parameters": ["disturbances.pushes.0.force.0"],
                                                   "runs": 6}))
    html = report_section(tmp_path)
    assert "<th>stayed ok [%]</th>" in html and 'class="dataframe' not in html and "status" not in html.split("<table")[1][:200]


def test_sweep_run_end_is_drawn_over_every_run():
    """t_end of the ok runs is always the duration: the panel shows how long every run lasted."""
    from wbc.report.sweep_plots import metric_figure

    fig = metric_figure(_sweep_table(), "disturbances.pushes.0.force.0", ["t_end"])
    line = fig.axes[0].get_lines()[0]
    assert fig.axes[0].get_title() == "run end t_end, every run [s]"
    assert list(line.get_xdata()) == [2.0, 10.0, 30.0] and list(line.get_ydata()) == [2.0, 2.0, 0.7]
