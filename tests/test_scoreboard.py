"""The scoreboard: ranks with ties and floors, the reference-controller rule, threshold checks,
and its formats (wbc.results.scoreboard, ``wbc scoreboard``)."""

from __future__ import annotations

import io
import json

import pandas as pd
import pytest
from click.testing import CliRunner

from wbc.results.scoreboard import HEADLINE, TIE_RTOL, fmt, ranks, render, scoreboard

POS = "hand.pos_err_rms_task"


def test_ranks_tie_within_the_tolerance_and_below_the_floor():
    r = ranks({"a": 1.0, "b": 1.0 + TIE_RTOL / 2, "c": 2.0, "d": 5e-8, "e": 6e-16, "f": None,
               "g": float("nan")}, floor=1e-6)
    assert r == {"d": 1, "e": 1, "a": 3, "b": 3, "c": 5}          # competition ranks, ties share
    assert ranks({"a": 1.0, "b": 1.0 + 2 * TIE_RTOL}, floor=0.0) == {"a": 1, "b": 2}


def _row(controller, status="ok", **metrics):
    return {"scenario": "sc", "controller": controller, "status": status, **metrics}


def test_reference_and_failed_runs_are_shown_but_never_ranked():
    board = scoreboard([_row("pd-hold", **{POS: 1e-9, "l_peak_after_startup": 1e-5}),    # lowest, tracks nothing
                        _row("rns", **{POS: 2e-4, "l_peak_after_startup": 0.4}),
                        _row("qp", **{POS: 1e-4, "l_peak_after_startup": 0.4}),
                        _row("osc", status="fell", **{POS: 1e-6, "l_peak_after_startup": 0.1})], thresholds={})
    by = {rec["controller"]: rec for rec in board}
    assert by["pd-hold"]["reference"] and by["pd-hold"]["metrics"][POS]["rank"] is None
    assert by["osc"]["metrics"][POS]["rank"] is None
    assert by["qp"]["metrics"][POS]["rank"] == 1 and by["rns"]["metrics"][POS]["rank"] == 2
    assert by["qp"]["metrics"]["l_peak_after_startup"]["rank"] == by["rns"]["metrics"]["l_peak_after_startup"]["rank"] == 1
    assert by["pd-hold"]["metrics"][POS]["display"] == "<0.001"            # below the 1 um floor, in mm
    assert by["qp"]["metrics"][POS]["display"] == "0.1"


def test_groups_are_per_scenario_and_robot():
    rows = [{**_row("rns", **{POS: 1e-3}), "robot": "hoap2"}, {**_row("qp", **{POS: 2e-3}), "robot": "hoap2"},
            {**_row("qp", **{POS: 5e-3}), "robot": "talos"}]
    board = scoreboard(rows, thresholds={})
    assert [rec["metrics"][POS]["rank"] for rec in board] == [1, 2, None]     # a lone run has no rank
    assert "robot" in render(board, "table").splitlines()[0]


def test_checks_use_the_threshold_bounds_with_the_hand_alias():
    bounds = {("sc", "rns"): {"right_hand.pos_err_rms_task": {"max": 1e-3}, "status": {"equals": "ok"}},
              ("sc", "qp"): {"right_hand.pos_err_rms_task": {"max": 1e-3}}}
    board = scoreboard([_row("rns", **{POS: 5e-4}), _row("qp", **{POS: 2e-3}), _row("osc", **{POS: 1e-4})],
                       thresholds=bounds)
    by = {rec["controller"]: rec for rec in board}
    assert by["rns"]["passed"] is True and by["osc"]["passed"] is None
    assert by["qp"]["passed"] is False and "right_hand.pos_err_rms_task = 0.002 > max 0.001" in by["qp"]["violations"][0]
    table = render(board, "table")
    assert "FAIL [1]" in table and "pass" in table
    # the violated bound is named under the table: metric, value and bound
    assert "[1] sc/qp: right_hand.pos_err_rms_task = 0.002 > max 0.001" in table
    assert "- [1] sc/qp: right_hand.pos_err_rms_task = 0.002 > max 0.001" in render(board, "md")


def test_a_run_that_fails_as_its_row_expects_is_known_never_pass():
    """model-mismatch/rns saturates (6.5e4 N m commanded against 9 N m motors) and its row
    expects exactly that: the checks say a known failure, not pass."""
    bounds = {("sc", "rns"): {"status": {"equals": "saturated"}}, ("sc", "qp"): {"status": {"equals": "ok"}}}
    sat = {**_row("rns", **{POS: 5e-4}), "status": "saturated", "tau_peak_after_startup": 6.5e4}
    board = scoreboard([sat, _row("qp", **{POS: 2e-4})], thresholds=bounds)
    by = {rec["controller"]: rec for rec in board}
    assert by["rns"]["passed"] is True and by["qp"]["passed"] is True
    rows = [[c.strip() for c in line.split("|")] for line in render(board, "md").splitlines() if line.startswith("| sc |")]
    checks = {cols[2]: cols[4] for cols in rows}          # | scenario | controller | status | checks | …
    assert checks == {"rns": "known", "qp": "pass"}


def test_one_number_format_and_at_most_eight_headline_columns_with_units():
    assert len(HEADLINE) <= 8 and all(m.unit for m in HEADLINE)
    m = HEADLINE[0]                                   # m -> mm, floor 1 um
    assert [fmt(x, m) for x in (1.2345e-4, 0.012345, 12.345, 2e-7, None)] == ["0.123", "12.3", "12300", "<0.001", "—"]


@pytest.fixture()
def results(tmp_path):
    for controller, pos in (("rns", 3e-4), ("qp", 1e-4), ("pd-hold", 1e-2)):
        d = tmp_path / "paper-wipe" / controller
        d.mkdir(parents=True)
        summary = {"status": "ok", "right_hand.pos_err_rms_task": pos, "right_hand.force_err_rms_task": 0.01,
                   "com_err_max": 1e-4, "l_peak_after_startup": float("inf")}
        (d / "summary.json").write_text(json.dumps(summary))
        (d / "metadata.json").write_text(json.dumps({"robot": "hoap2", "scenario": "paper-wipe"}))
    return tmp_path


def test_cli_formats_json_csv_md(results):
    from wbc.cli.main import cli

    res = CliRunner().invoke(cli, ["scoreboard", "--out", str(results), "--format", "json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)                      # strict JSON: no NaN/Infinity
    assert data["tie_rtol"] == TIE_RTOL and len(data["rows"]) == 3
    ranked = {r["controller"]: r["metrics"][POS]["rank"] for r in data["rows"]}
    assert ranked == {"qp": 1, "rns": 2, "pd-hold": None}
    assert all(r["metrics"]["l_peak_after_startup"]["value"] is None for r in data["rows"])        # inf is not a value
    res = CliRunner().invoke(cli, ["scoreboard", "--out", str(results), "--format", "csv"])
    df = pd.read_csv(io.StringIO(res.stdout))
    assert df.set_index("controller").loc["qp", POS] == pytest.approx(1e-4)
    assert df.set_index("controller").loc["qp", POS + ".rank"] == 1
    res = CliRunner().invoke(cli, ["scoreboard", "--out", str(results), "--format", "md"])
    assert "| paper-wipe | qp | ok |" in res.stdout and "**0.1** (1)" in res.stdout


# -- a scoreboard that fits, honest ranks, formats by extension -------------------------------------
def _full_board():
    rows = []
    for s, scenario in enumerate(("paper-wipe", "push-recovery-lateral", "model-mismatch")):
        for c, controller in enumerate(("rns", "rns-ns", "osc", "qp", "placo", "pd-hold")):
            k = 1 + c + 7 * s
            rows.append({"scenario": scenario, "controller": controller, "status": "ok",
                         **{m.key: k * 1.234567e-4 / m.scale * 1e3 for m in HEADLINE}})
    return scoreboard(rows, thresholds={("paper-wipe", "qp"): {"tau_peak": {"max": 1e-9, "why": "tight"}}})


@pytest.mark.parametrize("columns", [80, 100, 220])
def test_the_text_table_fits_the_terminal_width(monkeypatch, columns):
    monkeypatch.setenv("COLUMNS", str(columns))
    board = _full_board()
    text = render(board, "table")
    lines = text.splitlines()
    assert max(map(len, lines)) <= columns, max(lines, key=len)
    for rec in board:                          # every value is still shown, in a row naming the controller
        for m in HEADLINE:
            assert rec["metrics"][m.key]["display"] in text
    assert "[1] paper-wipe/qp: tau_peak" in text                   # the violated bound, under the table
    if columns == 220:                         # room enough: one line per run (labels wrapped over lines)
        assert [ln for ln in lines if ln.startswith("scenario ")][0].split()[:4] == [
            "scenario", "controller", "status", "checks"]
        assert sum(ln.startswith("push-recovery-lateral ") for ln in lines) == 6
    else:
        assert sum(ln == "push-recovery-lateral" for ln in lines) >= 2        # a section per block
    assert render(board, "table", width=100) == render(board, "table") if columns == 100 else True


def test_a_lone_run_shows_no_rank_and_the_control_step_is_never_ranked():
    board = scoreboard([_row("rns", **{POS: 1e-3, "time_control_median_us": 80.0})], thresholds={})
    assert all(cell["rank"] is None for cell in board[0]["metrics"].values())
    assert "(1)" not in render(board, "table")
    board = scoreboard([_row("rns", **{POS: 1e-3, "time_control_median_us": 80.0}),
                        _row("qp", **{POS: 2e-3, "time_control_median_us": 300.0})], thresholds={})
    assert [rec["metrics"][POS]["rank"] for rec in board] == [1, 2]
    assert [rec["metrics"]["time_control_median_us"]["rank"] for rec in board] == [None, None]


def test_runs_of_different_versions_of_a_scenario_are_never_ranked_together():
    rows = [{**_row("rns", **{POS: 1e-3}), "scenario_hash": "a" * 16},
            {**_row("qp", **{POS: 2e-3}), "scenario_hash": "a" * 16},
            {**_row("osc", **{POS: 3e-3}), "scenario_hash": ""},            # version unknown: the common one
            {**_row("qp", **{POS: 5e-4}), "scenario_hash": "b" * 16},
            {**_row("rns", **{POS: 9e-4}), "scenario_hash": "b" * 16}]
    board = scoreboard(rows, thresholds={})
    assert [rec["metrics"][POS]["rank"] for rec in board] == [1, 2, 3, 1, 2]
    text = render(board, "txt")
    assert "sc #aaaaaaaa" in text and "sc #bbbbbbbb" in text


def test_csv_ranks_are_integers():
    text = render(_full_board(), "csv")
    df = pd.read_csv(io.StringIO(text), dtype=str, keep_default_na=False)
    ranks_ = df[POS + ".rank"]
    assert set(ranks_[df["controller"] == "pd-hold"]) == {""}
    assert all(r.isdigit() for r in ranks_[df["controller"] != "pd-hold"]), list(ranks_)


@pytest.mark.parametrize("ext, check", [
    ("json", lambda t: json.loads(t)["rows"][0]["controller"]),
    ("csv", lambda t: pd.read_csv(io.StringIO(t))["controller"].tolist()),
    ("md", lambda t: t.startswith("| scenario |")),
    ("txt", lambda t: t.startswith("scenario") and "paper-wipe  " in t)])
def test_output_format_follows_the_extension(results, tmp_path, ext, check):
    from wbc.cli.main import cli

    dest = tmp_path / f"sb.{ext}"
    res = CliRunner().invoke(cli, ["scoreboard", "--out", str(results), "-o", str(dest)])
    assert res.exit_code == 0, res.output
    assert check(dest.read_text())


def test_unknown_scenario_or_extension_is_one_line_and_exit_2(results, tmp_path):
    from tests.test_faults import _run_main

    res = _run_main(["scoreboard", "--out", str(results), "-s", "paper-wpe"])
    assert res.exit_code == 2 and res.stdout == ""
    (line,) = res.stderr.strip().splitlines()
    assert "'paper-wpe'" in line and "it has: paper-wipe" in line
    res = _run_main(["scoreboard", "--out", str(results), "-o", str(tmp_path / "sb.xls")])
    assert res.exit_code == 2 and ".json, .csv, .md, .txt" in res.stderr and not (tmp_path / "sb.xls").exists()
