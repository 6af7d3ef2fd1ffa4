"""Headline peaks measure the controller, not the plant settling: the momentum and torque peaks
the scoreboard ranks skip the start-up window (wbc.sim.metrics.STARTUP_WINDOW); the all-time peaks
stay in the summary under their old keys."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.conftest import short_variant
from wbc.sim.metrics import STARTUP_WINDOW
from wbc.sim.runner import run
from wbc.results.scoreboard import HEADLINE


@pytest.fixture(scope="module")
def hold():
    return run(short_variant("paper-wipe", 0.2), "pd-hold")


def test_the_all_time_momentum_peak_is_the_plant_settling(hold):
    log, s = hold.log, hold.summary
    t = log["t"].to_numpy()
    p = np.linalg.norm(log[["p_x", "p_y", "p_z"]].to_numpy(), axis=1)
    assert t[np.argmax(p)] <= 0.003 and s["p_peak"] == pytest.approx(p.max(), rel=1e-12)
    # the plant released at t = 0 settles within the window: its momentum falls by 40x (measured)
    assert s["p_peak_after_startup"] < s["p_peak"] / 20
    assert s["p_peak_after_startup"] == pytest.approx(p[t >= STARTUP_WINDOW].max(), rel=1e-12)
    assert s["l_peak_after_startup"] < s["l_peak"] / 20
    assert s["tau_peak_after_startup"] <= s["tau_peak"]


def test_the_scoreboard_ranks_the_peaks_after_the_start_up():
    keys = {m.key for m in HEADLINE}
    assert {"p_peak_after_startup", "l_peak_after_startup", "tau_peak_after_startup"} <= keys
    assert not keys & {"p_peak", "l_peak", "tau_peak"}


def test_a_run_that_ends_within_the_window_has_no_peak_after_it():
    s = run(short_variant("stand", STARTUP_WINDOW / 2), "pd-hold").summary
    assert math.isnan(s["p_peak_after_startup"]) and s["p_peak"] > 0


def test_a_run_recorded_before_the_new_peaks_shows_its_all_time_peak_marked():
    from wbc.results.scoreboard import ALL_TIME, render, scoreboard

    old = [{"scenario": "sc", "controller": c, "status": "ok", "p_peak": v} for c, v in (("rns", 1e-3), ("qp", 2e-3))]
    board = scoreboard(old, thresholds={})
    cells = [rec["metrics"]["p_peak_after_startup"] for rec in board]
    assert [c["display"] for c in cells] == ["1" + ALL_TIME, "2" + ALL_TIME] and [c["rank"] for c in cells] == [1, 2]
    assert "the all-time peak of a run recorded before that" in render(board, "txt")
    # beside runs that have the new peak, an old run's value is shown but never ranked with them
    new = [{"scenario": "sc", "controller": c, "status": "ok", "p_peak": 9.0, "p_peak_after_startup": v}
           for c, v in (("osc", 3e-3), ("rns-ns", 1e-3))]
    board = scoreboard(old + new, thresholds={})
    assert [rec["metrics"]["p_peak_after_startup"]["rank"] for rec in board] == [None, None, 2, 1]
    assert board[2]["metrics"]["p_peak_after_startup"]["display"] == "3"
