"""``wbc timing`` prints every figure of its table from runs stepped by the step engine (the
numbers are timings and never asserted; what is checked is that each figure is there and
finite, and that every logged step is timed)."""

from __future__ import annotations

import math
from pathlib import Path

from wbc.cli.bench import run_bench
from wbc.sim.runner import Run
from wbc.scenario import load_scenario


def _rows(table: str) -> dict[str, list[str]]:
    lines = [ln for ln in table.splitlines() if ln.startswith("| ") and not ln.startswith("| what")]
    return {cells[0]: cells[1:] for cells in ([c.strip() for c in ln.strip("|").split("|")] for ln in lines)}


def test_timing_table_has_every_figure(tmp_path: Path):
    text = Path(load_scenario("stand").source).read_text().replace("duration = 5.0", "duration = 0.2")
    (tmp_path / "short.toml").write_text(text.replace('name = "stand"', 'name = "short"'))
    table = run_bench(["pd-hold"], samples=20, scenario=str(tmp_path / "short.toml"))
    assert table.splitlines()[0].endswith("; state update reference")
    rows = _rows(table)
    for what in ("RobotState update", "mj_step", "tasks.update (short)", "pd-hold compute",
                 "pd-hold control step (tasks + compute)", "pd-hold state + control step",
                 "pd-hold run (short, ok, per simulated s)"):
        assert what in rows, (what, list(rows))
        assert math.isfinite(float(rows[what][0])) and float(rows[what][2]) > 0, (what, rows[what])
    assert float(rows["pd-hold run (short, ok, per simulated s)"][6]) > 0      # real-time factor (CPU)
    # the bars table: each figure is the main table's x mj_step, beside its bar and whether it is met
    bars = {"RobotState update / mj_step": ("RobotState update", 1.5),
            "tasks.update / mj_step": ("tasks.update (short)", 0.5),
            "whole-run step, pd-hold / mj_step": ("pd-hold run (short, ok, per simulated s)", 4.0)}
    for figure, (what, bar) in bars.items():
        ratio, shown_bar, met = rows[figure]
        assert float(ratio) == float(rows[what][2]) and float(shown_bar) == bar, (figure, rows[figure])
        assert met == ("yes" if float(ratio) <= bar else "no"), (figure, rows[figure])


def test_every_logged_step_is_timed():
    """The engine times every control step, the first (cold) one included: one row per control
    step, each with a positive tasks.update time and control step time."""
    sc = load_scenario("stand")
    result, engine = Run(sc, "pd-hold").stepped()
    n = engine.row
    assert n == len(result.log) == sc.n_steps // sc.control_every + 1
    tasks = engine.recorder.raw["time_tasks_us"][:n]
    control = result.log["time_control_us"].to_numpy()
    assert (tasks > 0).all() and (control > 0).all()
