"""The scoreboard's text table stays aligned whatever the values (1e300 N·m, 1e-30 m), and a
run folder's row is named by the controller the run recorded, not by the folder."""

from __future__ import annotations

import json
import shutil

import pytest

from wbc.results.scoreboard import HEADLINE, fmt, read_runs, render, scoreboard


def _row(controller: str, tau: float, com: float = 1e-3) -> dict:
    return {"scenario": "stand", "controller": controller, "status": "ok", "tau_peak_after_startup": tau,
            "com_err_max": com, "p_peak_after_startup": 0.01, "l_peak_after_startup": 0.001, "foot_drift_max": 0.0,
            "hand.pos_err_rms_task": 1e-3}


@pytest.mark.parametrize("value, shown", [(1e300, "1e+300"), (-2.5e12, "-2.5e+12"), (123456.0, "123000"),
                                          (1.23, "1.23"), (1e-9, "<0.001")])
def test_large_values_are_three_significant_digits(value, shown):
    tau = next(m for m in HEADLINE if m.key == "tau_peak_after_startup")
    assert fmt(value, tau) == shown


def test_columns_stay_aligned_with_huge_values():
    """Every line of the table is as wide as the header, and a 1e300 torque takes 6 characters
    (it took 301, pushing every later column out of line)."""
    text = render(scoreboard([_row("rns", 1e300), _row("osc", 2.0), _row("qp", 1e-300)], {}), "txt")   # one line a run
    lines = text.splitlines()[:5]
    assert len({len(ln) for ln in lines}) == 1, lines
    assert "1e+300" in text and max(len(ln) for ln in lines) < 250


def test_rows_are_named_by_the_recorded_controller(tmp_path):
    """A copied run folder (``pd-hold`` → ``pd-hold-copy``) is the run of pd-hold: its row says so
    (metadata.json's controller), as the summary's own ``controller`` field would."""
    from wbc.sim.runner import run, write_results
    from wbc.scenario import load_scenario, resolve_scenario_path

    path = tmp_path / "s.toml"
    path.write_text(resolve_scenario_path("stand").read_text().replace("duration = 5.0", "duration = 0.01"))
    out = tmp_path / "out"
    folder = write_results(run(load_scenario(path), "pd-hold"), out)
    shutil.move(folder, folder.with_name("pd-hold-copy"))
    rows = read_runs(out)
    assert [r["controller"] for r in rows] == ["pd-hold"]
    summary = folder.with_name("pd-hold-copy") / "summary.json"
    data = json.loads(summary.read_text())
    data["controller"] = "tuned-pd"
    summary.write_text(json.dumps(data))
    assert [r["controller"] for r in read_runs(out)] == ["tuned-pd"]
