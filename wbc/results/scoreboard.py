"""The scoreboard: per scenario (and robot) × controller, pass/fail against the metric bounds of
``tests/thresholds.toml`` and a rank per headline metric.

Ranking rule, per (scenario, robot) group and headline metric (all "lower is better"):

* only runs with status ``ok`` of non-reference controllers are ranked; a reference controller
  (``pd-hold``: it tracks nothing, so its momenta are low for the wrong reason) is shown with
  its values but never ranked, and a failed run is not ranked;
* a value below the metric's floor counts as the floor (differences under it are numerical
  noise, e.g. 6e-16 N against 5e-12 N), and two values tie when they differ by at most
  ``TIE_RTOL`` relative;
* rank = 1 + the number of ranked runs strictly better (outside the tie tolerance), so tied
  runs share a rank and rank 1 is "best".

Values are shown in the unit of the column header with one format (3 significant digits,
positional; below the floor as ``<floor``). The full metric set stays in the CSV files.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from wbc.results.runs import RunEntry, benchmark_rows, scan
from wbc.results.thresholds import violations
from wbc.results.thresholds import default_path, load

TIE_RTOL = 0.05                       # [-] values within 5 % tie
REFERENCE_CONTROLLERS = frozenset({"pd-hold"})


@dataclass(frozen=True)
class Metric:
    key: str            # summary key; hand.* = the scenario's wall hand
    label: str          # column header (without unit)
    unit: str           # display unit
    scale: float        # display value = SI value * scale
    floor: float        # [SI] values below are equal


HEADLINE = (
    Metric("hand.pos_err_rms_task", "hand pos err rms", "mm", 1e3, 1e-6),
    Metric("hand.force_err_rms_task", "hand force err rms", "mN", 1e3, 1e-4),
    Metric("com_err_max", "CoM err max", "mm", 1e3, 1e-6),
    Metric("p_peak", "lin mom peak", "g m/s", 1e3, 1e-5),
    Metric("l_peak", "ang mom peak", "g m²/s", 1e3, 1e-6),
    Metric("foot_drift_max", "foot drift max", "mm", 1e3, 1e-6),
    Metric("tau_peak", "torque peak", "N m", 1.0, 1e-3),
    Metric("time_control_median_us", "control step", "µs", 1.0, 1.0),
)
ID_COLUMNS = ("scenario", "robot", "controller", "status", "checks")


def header(m: Metric) -> str:
    return f"{m.label} [{m.unit}]"


def fmt(value, m: Metric) -> str:
    """One number format: 3 significant digits, positional, in the display unit; '<floor' below
    the floor; '—' when missing."""
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        return "—"
    if abs(value) < m.floor:
        return "<" + _positional(m.floor * m.scale)
    return _positional(value * m.scale)


def _positional(x: float) -> str:
    import numpy as np

    return np.format_float_positional(x, precision=3, unique=True, fractional=False, trim="-")


def is_reference(controller: str) -> bool:
    return controller in REFERENCE_CONTROLLERS


def ranks(values: dict[str, float | None], floor: float, rtol: float = TIE_RTOL) -> dict[str, int]:
    """Competition ranks (1 = best, ties share) of the finite values, lower is better, each
    value raised to ``floor`` first; two values tie when |a − b| ≤ rtol·max(a, b)."""
    v = {k: max(float(x), floor) for k, x in values.items()
         if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)}

    def better(a: float, b: float) -> bool:
        return b - a > rtol * max(abs(a), abs(b))
    return {k: 1 + sum(better(o, x) for o in v.values()) for k, x in v.items()}


def checks(row: dict, bounds: dict | None) -> tuple[bool | None, list[str]]:
    """(passed, violation messages); passed is None when the pair has no bounds."""
    if not bounds:
        return None, []
    msgs = violations(row["scenario"], row["controller"], row, bounds)
    return not msgs, msgs


def scoreboard(rows: pd.DataFrame | list[dict], thresholds: dict | None = None) -> list[dict]:
    """One dict per run: ids, status, ``passed``/``violations``, ``reference``, and per headline
    metric ``{"value": SI, "display": str, "rank": int | None}``.

    ``rows``: benchmark rows (``scenario``, ``controller``, ``status``, metrics with the wall
    hand as ``hand.*``, optionally ``robot``). ``thresholds``: (scenario, controller) -> bounds
    (default: the project's ``tests/thresholds.toml`` if present)."""
    records = rows.to_dict("records") if isinstance(rows, pd.DataFrame) else list(rows)
    if thresholds is None:
        thresholds = _default_thresholds()
    out = []
    for r in records:
        r = {k: v for k, v in r.items() if not (isinstance(v, float) and math.isnan(v))}
        passed, msgs = checks(r, thresholds.get((r.get("scenario"), r.get("controller"))))
        out.append({"scenario": r.get("scenario", ""), "robot": str(r.get("robot", "") or ""),
                    "controller": r.get("controller", ""), "status": r.get("status", "?"),
                    "reference": is_reference(str(r.get("controller", ""))),
                    "passed": passed, "violations": msgs,
                    "metrics": {m.key: {"value": _finite(r.get(m.key)), "display": fmt(r.get(m.key), m),
                                        "rank": None} for m in HEADLINE}})
    groups: dict[tuple[str, str], list[dict]] = {}
    for rec in out:
        groups.setdefault((rec["scenario"], rec["robot"]), []).append(rec)
    for recs in groups.values():
        ranked = [rec for rec in recs if rec["status"] == "ok" and not rec["reference"]]
        for m in HEADLINE:
            rk = ranks({rec["controller"]: rec["metrics"][m.key]["value"] for rec in ranked}, m.floor)
            for rec in ranked:
                rec["metrics"][m.key]["rank"] = rk.get(rec["controller"])
    return out


def _finite(x):
    ok = isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
    return float(x) if ok else None


def _default_thresholds() -> dict:
    return load() if default_path().is_file() else {}


def read_runs(out: Path | str, scenarios=()) -> list[dict]:
    """Benchmark-style rows of every run folder ``out/<scenario>/<controller>/`` (summary and
    metadata; the wall hand's metrics renamed ``hand.*``), plus the rows of ``out/benchmark.csv``
    of pairs without a folder (the rows the report shows)."""
    entries, problems = scan(out)
    rows, _ = all_rows(Path(out), entries, problems)
    return [r for r in rows if not scenarios or r["scenario"] in scenarios]


def row_of(scenario: str, controller: str, summary: dict, hand: str, robot: str = "") -> dict:
    """A summary as a scoreboard row: the wall hand's metrics renamed ``hand.*``."""
    row = {"scenario": scenario, "robot": robot or "", "controller": controller}
    for key, value in summary.items():
        if key != "scenario":
            row["hand." + key[len(hand) + 1:] if key.startswith(hand + ".") else key] = value
    return row


def all_rows(results_dir: Path, entries: list[RunEntry], problems: list[str]) -> tuple[list[dict], list[RunEntry]]:
    """Scoreboard rows: every run folder, plus the ``benchmark.csv`` rows of pairs without one
    (returned also as entries for the details table)."""
    rows = [row_of(e.scenario, e.controller, e.summary, e.hand, e.metadata.get("robot", "")) for e in entries]
    have = {(e.scenario, e.controller) for e in entries}
    extra = []
    for r in benchmark_rows(results_dir, problems):
        if (r["scenario"], r["controller"]) in have:
            continue
        rows.append({"robot": "", **r})
        summary = {k: v for k, v in r.items() if k not in ("scenario", "controller")}
        extra.append(RunEntry(r["scenario"], r["controller"], results_dir / r["scenario"] / r["controller"],
                              summary, hand="hand"))
    order = {s: i for i, s in enumerate(dict.fromkeys(r["scenario"] for r in rows))}
    rows.sort(key=lambda r: order[r["scenario"]])
    return rows, extra


# -- rendering ----------------------------------------------------------------------------------
def _check_text(rec: dict) -> str:
    if rec["passed"] is None:
        return "—"
    return "pass" if rec["passed"] else f"FAIL ({len(rec['violations'])})"


def _cell(rec: dict, m: Metric, md: bool = False) -> str:
    cell = rec["metrics"][m.key]
    text, rank = cell["display"], cell["rank"]
    if rank is None:
        return text
    if md and rank == 1:
        return f"**{text}** (1)"
    return f"{text} ({rank})"


def _show_robot(board: list[dict]) -> bool:
    return len({rec["robot"] for rec in board if rec["robot"]}) > 1


def table_rows(board: list[dict], md: bool = False) -> tuple[list[str], list[list[str]]]:
    metrics = [m for m in HEADLINE if any(rec["metrics"][m.key]["value"] is not None for rec in board)]
    robot = _show_robot(board)
    head = ["scenario", *(["robot"] if robot else []), "controller", "status", "checks", *map(header, metrics)]
    body = []
    for rec in board:
        name = rec["controller"] + (" (ref)" if rec["reference"] else "")
        body.append([rec["scenario"], *([rec["robot"]] if robot else []), name, rec["status"], _check_text(rec),
                     *(_cell(rec, m, md) for m in metrics)])
    return head, body


def render(board: list[dict], fmt_: str = "table") -> str:
    """``table`` (aligned text), ``md``, ``csv`` (values in SI units, ranks) or ``json``."""
    if fmt_ == "json":
        return json.dumps({"tie_rtol": TIE_RTOL, "reference_controllers": sorted(REFERENCE_CONTROLLERS),
                           "metrics": [{"key": m.key, "label": m.label, "unit": m.unit, "scale": m.scale,
                                        "floor_si": m.floor} for m in HEADLINE],
                           "rows": board}, indent=2, default=_json_default) + "\n"
    if fmt_ == "csv":
        return to_frame(board).to_csv(index=False)
    head, body = table_rows(board, md=fmt_ == "md")
    n_id = len(head) - sum(1 for h in head if h.endswith("]"))
    if fmt_ == "md":
        lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" if i < n_id else "--:" for i in range(len(head))) + "|"]
        lines += ["| " + " | ".join(r) + " |" for r in body]
        return "\n".join(lines) + "\n" + legend() + "\n"
    widths = [max(len(h), *(len(r[i]) for r in body)) if body else len(h) for i, h in enumerate(head)]

    def line(cells):
        return "  ".join(c.ljust(w) if i < n_id else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))
    return "\n".join([line(head), line(["-" * w for w in widths]), *map(line, body)]) + "\n" + legend() + "\n"


def legend() -> str:
    return (f"(n) = rank among the ok runs of the scenario, 1 = best; values within {TIE_RTOL:.0%} "
            "or below the shown floor tie; (ref) = reference controller, shown but not ranked; "
            "checks: bounds of tests/thresholds.toml.")


def to_frame(board: list[dict]) -> pd.DataFrame:
    """One row per run: ids, checks, and per headline metric its SI value and rank."""
    rows = []
    for rec in board:
        row = {k: rec[k] for k in ("scenario", "robot", "controller", "status", "reference", "passed")}
        row["violations"] = "; ".join(rec["violations"])
        for m in HEADLINE:
            row[m.key] = rec["metrics"][m.key]["value"]
            row[m.key + ".rank"] = rec["metrics"][m.key]["rank"]
        rows.append(row)
    return pd.DataFrame(rows)


def _json_default(x):
    import numpy as np

    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    raise TypeError(type(x))
