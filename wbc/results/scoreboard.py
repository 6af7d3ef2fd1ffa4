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
  runs share a rank and rank 1 is "best";
* a group ranks only when it has at least two ranked runs (a lone run has no rank), and runs of
  different versions of a scenario (``scenario_hash`` of their metadata) are never ranked
  together: each version is its own group;
* the control-step time is shown but never ranked (:data:`NOISY`): it is the wall-clock median
  of each run's own process, taken at different moments on a possibly shared machine; ``wbc
  timing`` times every controller in one process.

A ``FAIL`` names its violated bounds (metric, bound, value) in notes under the table.

Values are shown in the unit of the column header with one format (3 significant digits,
positional; below the floor as ``<floor``). The full metric set stays in the CSV files.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from wbc.results.outputs import format_by_extension
from wbc.results.runs import RunEntry, benchmark_rows, scan
from wbc.results.thresholds import default_path, load, violations

TIE_RTOL = 0.05                       # [-] values within 5 % tie
REFERENCE_CONTROLLERS = frozenset({"pd-hold"})


@dataclass(frozen=True)
class Metric:
    key: str            # summary key; hand.* = the scenario's wall hand
    label: str          # column header (without unit)
    unit: str           # display unit
    scale: float        # display value = SI value * scale
    floor: float        # [SI] values below are equal
    ranked: bool = True  # False: shown, never ranked (see NOISY)
    fallback: str = ""   # summary key shown (marked ALL_TIME) for a run made before ``key`` existed


HEADLINE = (
    Metric("hand.pos_err_rms_task", "hand pos err rms", "mm", 1e3, 1e-6),
    Metric("hand.force_err_rms_task", "hand force err rms", "mN", 1e3, 1e-4),
    Metric("com_err_max", "CoM err max", "mm", 1e3, 1e-6),
    Metric("p_peak_after_startup", "lin mom peak", "g m/s", 1e3, 1e-5, fallback="p_peak"),
    Metric("l_peak_after_startup", "ang mom peak", "g m²/s", 1e3, 1e-6, fallback="l_peak"),
    Metric("foot_drift_max", "foot drift max", "mm", 1e3, 1e-6),
    Metric("tau_peak_after_startup", "torque peak", "N m", 1.0, 1e-3, fallback="tau_peak"),
    Metric("time_control_median_us", "control step", "µs", 1.0, 1.0, ranked=False),
)
NOISY = tuple(m.key for m in HEADLINE if not m.ranked)
ALL_TIME = "*"        # marks a fallback value: the all-time peak of a run recorded before the start-up-free one
ID_COLUMNS = ("scenario", "robot", "controller", "status", "checks")
TUNED = "@tuned-"     # the variant of a scenario run with tuned overlays (``--tuned``): <scenario>@tuned-<hash>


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
    """3 significant digits, positional between 1e-4 and 1e6 (display units), ``%.3g`` outside
    (1e+300, not 301 digits that push every later column out of line)."""
    import numpy as np

    if x != 0 and not 1e-4 <= abs(x) < 1e6:
        return f"{x:.3g}"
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
                    "scenario_hash": str(r.get("scenario_hash", "") or ""),
                    "controller": r.get("controller", ""), "status": r.get("status", "?"),
                    "reference": is_reference(str(r.get("controller", ""))),
                    "passed": passed, "violations": msgs,
                    "metrics": {m.key: _metric_cell(r, m) for m in HEADLINE}})
    for recs in groups(out).values():
        ranked = [rec for rec in recs if rec["status"] == "ok" and not rec["reference"]]
        if len(ranked) < 2:
            continue
        for m in HEADLINE:
            if not m.ranked:
                continue
            # values of one kind only: the metric itself, or (no run has it) its all-time fallback
            kind = m.key if any(rec["metrics"][m.key]["key"] == m.key for rec in ranked) else m.fallback
            same = [rec for rec in ranked if rec["metrics"][m.key]["key"] == kind]
            rk = ranks({rec["controller"]: rec["metrics"][m.key]["value"] for rec in same}, m.floor)
            for rec in same:
                rec["metrics"][m.key]["rank"] = rk.get(rec["controller"])
    return out


def _metric_cell(r: dict, m: Metric) -> dict:
    """``{"value", "display", "rank", "key"}`` of metric ``m`` in row ``r``; ``key`` names the
    summary key shown: ``m.fallback`` (marked :data:`ALL_TIME`) for a run recorded before
    ``m.key`` existed."""
    key = m.key if r.get(m.key) is not None or not m.fallback or r.get(m.fallback) is None else m.fallback
    value = r.get(key)
    display = fmt(value, m)
    return {"value": _finite(value), "display": display + (ALL_TIME if key != m.key and display != "—" else ""),
            "rank": None, "key": key}


def groups(board: list[dict]) -> dict[tuple[str, str, str], list[dict]]:
    """The runs ranked together, by (scenario, robot, scenario hash); a run whose hash is not
    known (a table row of an older version of wbc) joins the scenario's most common version."""
    from collections import Counter

    common: dict[tuple[str, str], Counter] = {}
    for rec in board:
        if rec.get("scenario_hash"):
            common.setdefault((rec["scenario"], rec["robot"]), Counter())[rec["scenario_hash"]] += 1
    out: dict[tuple[str, str, str], list[dict]] = {}
    for rec in board:
        sr = (rec["scenario"], rec["robot"])
        h = rec.get("scenario_hash") or (common[sr].most_common(1)[0][0] if sr in common else "")
        out.setdefault((*sr, h), []).append(rec)
    return out


def _finite(x):
    ok = isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
    return float(x) if ok else None


def _default_thresholds() -> dict:
    return load() if default_path().is_file() else {}


def read_runs(out: Path | str, scenarios=(), problems: list[str] | None = None) -> list[dict]:
    """Benchmark-style rows of every run folder ``out/<scenario>/<controller>/`` (summary and
    metadata; the wall hand's metrics renamed ``hand.*``; named by the controller the run
    recorded), plus the rows of ``out/benchmark.csv`` of pairs without a folder (the rows the
    report shows). What was skipped or is unreadable is appended to ``problems``."""
    entries, found = scan(out)
    rows, _ = all_rows(Path(out), entries, found)
    if problems is not None:
        problems.extend(found)
    return [r for r in rows if not scenarios or r["scenario"] in scenarios]


def row_of(scenario: str, controller: str, summary: dict, hand: str, robot: str = "") -> dict:
    """A summary as a scoreboard row: the wall hand's metrics renamed ``hand.*``."""
    row = {"scenario": scenario, "robot": robot or "", "controller": controller}
    for key, value in summary.items():
        if key not in ("scenario", "controller"):
            row["hand." + key[len(hand) + 1:] if key.startswith(hand + ".") else key] = value
    return row


def recorded_controller(entry: RunEntry) -> str:
    """The controller a run recorded (``summary.json``'s ``controller``, else ``metadata.json``'s),
    not the name of its folder (a copied or renamed folder keeps its run's name)."""
    for source in (entry.summary, entry.metadata):
        name = source.get("controller")
        if isinstance(name, str) and name:
            return name
    return entry.controller


def all_rows(results_dir: Path, entries: list[RunEntry], problems: list[str]) -> tuple[list[dict], list[RunEntry]]:
    """Scoreboard rows: every run folder, plus the ``benchmark.csv`` rows of pairs without one
    (returned also as entries for the details table)."""
    rows = [{**row_of(e.scenario, recorded_controller(e), e.summary, e.hand, e.metadata.get("robot", "")),
             "scenario_hash": e.metadata.get("scenario_hash", "")} for e in entries]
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
DEFAULT_WIDTH = 100          # [columns] the text table's width when the terminal's is unknown


def terminal_width() -> int:
    """``COLUMNS``, else the terminal's width, else :data:`DEFAULT_WIDTH`."""
    import shutil

    return shutil.get_terminal_size((DEFAULT_WIDTH, 24)).columns


def failures(board: list[dict]) -> list[dict]:
    """The records that failed their checks, numbered in board order (the ``[k]`` of the table)."""
    return [rec for rec in board if rec["passed"] is False]


def _check_text(rec: dict, index: dict[int, int]) -> str:
    if rec["passed"] is None:
        return "—"
    if rec["passed"]:       # a run that is not ok passes only a row expecting that: a known failure
        return "pass" if rec["status"] == "ok" else "known"
    return f"FAIL [{index[id(rec)]}]"


def notes(board: list[dict]) -> tuple[dict[int, int], list[str]]:
    """({id(record): note number}, one line per violated bound: ``[k] scenario/controller:
    metric = value > max bound (why)``)."""
    index, lines = {}, []
    for k, rec in enumerate(failures(board), 1):
        index[id(rec)] = k
        lines += [f"[{k}] {msg}" for msg in rec["violations"]]
    return index, lines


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


def scenario_label(rec: dict, board: list[dict]) -> str:
    """The scenario's name, with ``#<hash>`` when the board holds runs of several versions of it."""
    versions = {r["scenario_hash"] for r in board if r["scenario"] == rec["scenario"] and r["scenario_hash"]}
    return str(rec["scenario"]) + (f" #{rec['scenario_hash'][:8]}" if len(versions) > 1 and rec["scenario_hash"] else "")


def _metrics(board: list[dict]) -> list[Metric]:
    return [m for m in HEADLINE if any(rec["metrics"][m.key]["value"] is not None for rec in board)]


def table_rows(board: list[dict], md: bool = False) -> tuple[list[str], list[list[str]]]:
    metrics = _metrics(board)
    robot = _show_robot(board)
    index, _ = notes(board)
    head = ["scenario", *(["robot"] if robot else []), "controller", "status", "checks", *map(header, metrics)]
    body = []
    for rec in board:
        body.append([scenario_label(rec, board), *([rec["robot"]] if robot else []), _name(rec), str(rec["status"]),
                     _check_text(rec, index), *(_cell(rec, m, md) for m in metrics)])
    return head, body


def _name(rec: dict) -> str:
    return str(rec["controller"]) + (" (ref)" if rec["reference"] else "")


def tuned_pairs(board: list[dict]) -> list[tuple[str, str, list[dict], list[dict]]]:
    """(scenario, robot, untuned records, tuned records) of every scenario of the board that has
    runs of its tuned variant (``<scenario>@tuned-<hash>``) beside its own."""
    grouped = groups(board)
    plain = {(s, r): recs for (s, r, _), recs in grouped.items() if TUNED not in s}
    return [(s.split(TUNED)[0], r, plain[(s.split(TUNED)[0], r)], recs) for (s, r, _), recs in grouped.items()
            if TUNED in s and (s.split(TUNED)[0], r) in plain]


def side_by_side_rows(board: list[dict]) -> tuple[list[str], list[list[str]]]:
    """Untuned and tuned values and ranks per scenario × controller and ranked metric:
    ``untuned (rank) → tuned (rank)``; ranks are those within each group."""
    metrics = [m for m in _metrics(board) if m.ranked]
    head = ["scenario", "controller", "status", *map(header, metrics)]
    body = []
    for scenario, robot, plain, tuned in tuned_pairs(board):
        by = {rec["controller"]: rec for rec in plain}
        tb = {rec["controller"]: rec for rec in tuned}
        for c in dict.fromkeys([*by, *tb]):
            d, t = by.get(c), tb.get(c)
            status = f"{d['status'] if d else '—'} → {t['status'] if t else '—'}"
            body.append([scenario + (f" ({robot})" if robot and _show_robot(board) else ""), _name(d or t), status,
                         *(f"{_cell(d, m) if d else '—'} → {_cell(t, m) if t else '—'}" for m in metrics)])
    return head, body


SIDE_BY_SIDE = "untuned → tuned (wbc tune overlays, --tuned): values (rank within each group)"


def render(board: list[dict], fmt_: str = "table", width: int | None = None) -> str:
    """:func:`render_board`, then (table, txt, md) the untuned and tuned runs side by side when the
    board holds both (:func:`side_by_side_rows`)."""
    text = render_board(board, fmt_, width)
    if fmt_ in ("json", "csv") or not tuned_pairs(board):
        return text
    head, body = side_by_side_rows(board)
    if fmt_ == "md":
        lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" if i < 3 else "--:" for i in range(len(head))) + "|"]
        return text + f"\n{SIDE_BY_SIDE}\n\n" + "\n".join(lines + ["| " + " | ".join(r) + " |" for r in body]) + "\n"
    return text + f"\n{SIDE_BY_SIDE}\n" + "\n".join(_aligned([head], body, 3)) + "\n"


def render_board(board: list[dict], fmt_: str = "table", width: int | None = None) -> str:
    """``table`` (aligned text fitting ``width`` columns, default :func:`terminal_width`), ``md``,
    ``txt`` (the table at its full width), ``csv`` (values in SI units, integer ranks) or ``json``."""
    if fmt_ == "json":
        return json.dumps({"tie_rtol": TIE_RTOL, "reference_controllers": sorted(REFERENCE_CONTROLLERS),
                           "metrics": [{"key": m.key, "label": m.label, "unit": m.unit, "scale": m.scale,
                                        "floor_si": m.floor, "ranked": m.ranked, "fallback": m.fallback}
                                       for m in HEADLINE],
                           "rows": board}, indent=2, default=_json_default) + "\n"
    if fmt_ == "csv":
        return to_frame(board).to_csv(index=False)
    _, bounds = notes(board)
    if fmt_ == "md":
        head, body = table_rows(board, md=True)
        n_id = len(head) - sum(1 for h in head if h.endswith("]"))
        lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" if i < n_id else "--:" for i in range(len(head))) + "|"]
        lines += ["| " + " | ".join(r) + " |" for r in body]
        foot = ["", *(f"- {n}" for n in bounds)] if bounds else []
        return "\n".join([*lines, *foot]) + "\n\n" + legend(board) + "\n"
    if fmt_ == "txt":
        width = 10 ** 6
    width = terminal_width() if width is None else width
    text = _wide(board)
    if max(map(len, text)) > width:
        text = _narrow(board, width)
    return "\n".join([*text, *_wrap(bounds, width), *_wrap([legend(board)], width)]) + "\n"


def _wrap(paragraphs: list[str], width: int) -> list[str]:
    import textwrap

    return [ln for p in paragraphs for ln in textwrap.wrap(p, max(width, 40), subsequent_indent="    ")]


def _aligned(head_lines: list[list[str]], body: list[list[str]], n_id: int) -> list[str]:
    """Columns padded to their widths: ids left, numbers right, two spaces apart."""
    rows = [*head_lines, *body]
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]

    def line(cells):
        return "  ".join(c.ljust(w) if i < n_id else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()
    return [*map(line, head_lines), line(["-" * w for w in widths]), *map(line, body)]


def _wide(board: list[dict]) -> list[str]:
    head, body = table_rows(board)
    return _aligned([head], body, len(head) - sum(1 for h in head if h.endswith("]")))


def _narrow(board: list[dict], width: int) -> list[str]:
    """The layouts for a narrower terminal, the first that fits ``width``: the metric labels
    wrapped over lines above their unit; then also one section per scenario (and robot,
    version) instead of the scenario column, with the metric columns split into as many blocks
    as ``width`` needs (each block repeats controller, status and checks)."""
    one = _wrapped(board, width, sections=False)
    return one if max(map(len, one)) <= width else _wrapped(board, width, sections=True)


def _wrapped(board: list[dict], width: int, sections: bool) -> list[str]:
    import textwrap

    metrics = _metrics(board)
    index, _ = notes(board)
    robot = _show_robot(board) and not sections
    names = [*([] if sections else ["scenario"]), *(["robot"] if robot else []), "controller", "status", "checks"]
    ids = [[*([] if sections else [scenario_label(rec, board)]), *([rec["robot"]] if robot else []),
            _name(rec), str(rec["status"]), _check_text(rec, index)] for rec in board]
    id_w = [max(len(h), *(len(r[i]) for r in ids)) for i, h in enumerate(names)]
    cells = {m.key: [_cell(rec, m) for rec in board] for m in metrics}
    heads = {}
    for m in metrics:
        w = max(6, len(m.unit) + 2, *(len(c) for c in cells[m.key]), *map(len, m.label.split()))
        heads[m.key] = [*textwrap.wrap(m.label, w, break_long_words=False), f"[{m.unit}]"]
    # a block: the id columns, then metric columns, two spaces apart
    start = sum(id_w) + 2 * (len(id_w) - 1)
    blocks, block, used = [], [], start
    for m in metrics:
        w = max(len(x) for x in (*heads[m.key], *cells[m.key]))
        if block and sections and used + 2 + w > width:
            blocks.append(block)
            block, used = [], start
        block.append(m)
        used += 2 + w
    blocks.append(block)
    out = []
    show_robot = _show_robot(board)
    for b, block in enumerate(blocks):
        depth = max((len(heads[m.key]) for m in block), default=1)
        head_lines = []
        for d in range(depth):
            row = list(names) if d == depth - 1 else [""] * len(names)
            for m in block:
                h = heads[m.key]
                row.append(h[d - (depth - len(h))] if d >= depth - len(h) else "")
            head_lines.append(row)
        body, titles = [], {}
        for recs in groups(board).values() if sections else [board]:
            if sections:
                rec0 = recs[0]
                titles[len(body)] = scenario_label(rec0, board) + (
                    f" ({rec0['robot']})" if show_robot and rec0["robot"] else "")
                body.append([""] * len(head_lines[0]))
            for rec in recs:
                i = next(j for j, r in enumerate(board) if r is rec)
                body.append([*ids[i], *(cells[m.key][i] for m in block)])
        table = _aligned(head_lines, body, len(names))
        for k, title in titles.items():                   # section lines: the name alone
            table[len(head_lines) + 1 + k] = title
        if b:
            out.append("")
        out += table
    return out


def legend(board: list[dict] | None = None) -> str:
    fallback = any(cell["key"] != key for rec in board or () for key, cell in rec["metrics"].items())
    return (f"(n) = rank among the ok runs of the scenario (at least two), 1 = best; values within "
            f"{TIE_RTOL:.0%} or below the shown floor tie; (ref) = reference controller, shown but not ranked; "
            "control step: each run's own wall-clock median, not ranked (noisy across runs; compare with "
            "`wbc timing`); checks: bounds of tests/thresholds.toml, FAIL [k] = the violated bounds "
            "listed as [k], known = a run that is not ok (saturated, fell, …) as its row expects: a "
            "known failure, gated against getting worse, never a pass; peaks skip the 50 ms start-up"
            + (f" ({ALL_TIME}: the all-time peak of a run recorded before that; rerun it)" if fallback else "")
            + ".")


def to_frame(board: list[dict]) -> pd.DataFrame:
    """One row per run: ids, checks, and per headline metric its SI value and rank (integers,
    empty when not ranked)."""
    rows = []
    for rec in board:
        row = {k: rec[k] for k in ("scenario", "robot", "controller", "status", "reference", "passed")}
        row["violations"] = "; ".join(rec["violations"])
        for m in HEADLINE:
            row[m.key] = rec["metrics"][m.key]["value"]
            row[m.key + ".rank"] = rec["metrics"][m.key]["rank"]
        rows.append(row)
    df = pd.DataFrame(rows)
    for m in HEADLINE:
        if m.key + ".rank" in df:
            df[m.key + ".rank"] = df[m.key + ".rank"].astype("Int64")
    return df


FORMATS = {".json": "json", ".csv": "csv", ".md": "md", ".txt": "txt"}


def format_of(path: Path | str) -> str:
    """The scoreboard format named by a file's extension (``-o sb.json``); else a one-line error."""
    return format_by_extension(path, FORMATS, "scoreboard")


def _json_default(x):
    import numpy as np

    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    raise TypeError(type(x))
