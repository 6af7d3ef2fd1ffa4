"""``wbc report``: one self-contained HTML page of a results folder (``results/report.html``).

The page holds: the scoreboard (:mod:`wbc.results.scoreboard`: checks and ranks of the headline
metrics) of every run folder ``<results>/<scenario>/<controller>/`` and of every row of
``<results>/benchmark.csv`` without a folder; the full metric table on demand (sortable by
clicking a header); per scenario the Fig. 3 layout with the controllers overlaid, drawn from the
logs (:func:`wbc.report.plots.compare_figure`) or, without logs (a curated folder), the committed
``compare.png``/``compare-log.png``, and a gallery of the runs' ``fig3.png`` and poster frames
(linking to the videos); and the run metadata (versions, git commit, scenario hashes, machine).
Images are embedded as base64 PNG at full resolution (a click enlarges them) and the script and
style are inline: the page needs no network and no other file, except the videos it links to.

A run folder that is missing files or holds unreadable ones is listed under "Problems" on the
page and returned to the caller (the CLI prints each on stderr); it never stops the report. A
folder without ``log.parquet`` (curated results keep none) is not a problem.

The compare figures cost most of the build (matplotlib, ≈1–2 s of CPU each): they are drawn in
parallel processes, one per scenario, and kept in ``<scenario>/.report-cache/`` keyed by the
logs' size and mtime and the plotting code, so a rebuild redraws only what changed.
"""

from __future__ import annotations

import datetime as _dt
import html
import math
import os
from pathlib import Path

from wbc.report import discussion, parts
from wbc.results.outputs import clean_leftovers, write_text
from wbc.report.parts import METRICS
from wbc.report.compare_plots import plot_all
from wbc.results.runs import RunEntry, read_png, scan
from wbc.results.scoreboard import all_rows, scoreboard

REPORT_NAME = "report.html"

META_KEYS = ("controller_version", "git_commit", "git_dirty", "scenario_hash", "wbc", "pinocchio", "mujoco", "numpy", "pandas",
             "python", "machine")


# -- HTML pieces --------------------------------------------------------------------------------
def _num(x):
    return x if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) else None


def _fmt(x) -> str:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return "—" if x is None else html.escape(str(x))
    if not math.isfinite(x):
        return "—"
    if x == 0 or 1e-3 <= abs(x) < 1e4:
        return f"{x:.4g}"
    return f"{x:.3e}"


def metric_value(entry: RunEntry, metric: str):
    key = entry.hand + metric[4:] if metric.startswith("hand.") else metric
    return entry.summary.get(key)


def table_html(entries: list[RunEntry]) -> str:
    """Every metric of every run (the details under the scoreboard), sortable."""
    metrics = [m for m in METRICS if any(metric_value(e, m) is not None for e in entries)]
    head = ["scenario", "controller", "status"] + metrics
    units = ["", "", ""] + [METRICS[m][0] for m in metrics]
    th = "".join(f'<th title="{html.escape(h)}{" [" + u + "]" if u else ""}">{html.escape(h)}'
                 f'{"<br><small>[" + html.escape(u) + "]</small>" if u else ""}</th>'
                 for h, u in zip(head, units))
    rows = []
    for i, e in enumerate(entries):
        status = str(e.summary.get("status", "?"))
        reason = e.summary.get("reason") or ""
        cells = [f'<td data-v="{html.escape(e.scenario)}">{html.escape(e.scenario)}</td>',
                 f'<td data-v="{html.escape(e.controller)}">{html.escape(e.controller)}</td>',
                 (f'<td data-v="{html.escape(status)}" class="st-{html.escape(status)}" '
                  f'title="{html.escape(str(reason))}">{html.escape(status)}</td>')]
        for m in metrics:
            v = metric_value(e, m)
            n = _num(v)
            cells.append(f'<td data-v="{"" if n is None else repr(float(n))}">{_fmt(v)}</td>')
        rows.append(f'<tr id="run-{html.escape(e.scenario)}-{html.escape(e.controller)}">{"".join(cells)}</tr>')
    return (f'<table class="bench sortable"><thead><tr>{th}</tr></thead>\n<tbody>\n'
            + "\n".join(rows) + "\n</tbody></table>")


def scenario_html(scenario: str, entries: list[RunEntry], out_dir: Path, problems: list[str], plot,
                  folder: Path) -> str:
    """The scenario's figures (drawn from logs, else the committed files) and its gallery of
    run figures and posters; '' when it has nothing to show (no empty placeholders)."""
    parts_ = []
    hashes = sorted({str(e.metadata["scenario_hash"]) for e in entries if e.metadata.get("scenario_hash")})
    if len(hashes) > 1:
        msg = f"{scenario}: runs of different scenario versions (hashes {', '.join(hashes)}): not comparable"
        problems.append(msg)
        parts_.append(f'<p class="warn">{html.escape(msg)}</p>')
    png, plotted, plot_problems = plot if plot is not None else (None, [], [])
    problems.extend(plot_problems)
    for msg in plot_problems:
        parts_.append(f'<p class="warn">{html.escape(msg)}</p>')
    if png is not None:
        parts_.append(parts.figure_html(png, f"Fig. 3 layout of {scenario}, controllers overlaid",
                                        f"Fig. 3 layout of {html.escape(', '.join(plotted))} (drawn from the logs), "
                                        "one fixed colour per controller; axis panels: x solid, y dashed, z dotted, "
                                        "grey: the hand references (right axis), dashed verticals: phases; joint "
                                        "panels: norm of each limb's joint velocities."))
    for name, what in parts.COMPARE_FIGURES:
        if (png is not None and name == "compare.png") or not (folder / name).is_file():
            continue
        data = read_png(folder / name, problems)
        if data is not None:
            parts_.append(parts.figure_html(data, f"{scenario}: {what}",
                                            f"<code>{html.escape(name)}</code>: {html.escape(what)}."))
    cards = []
    for e in entries:
        label = f"{html.escape(e.controller)} ({html.escape(str(e.summary.get('status', '?')))})"
        if e.fig3 is not None:
            cards.append(parts.figure_html(e.fig3, f"Fig. 3 layout of {e.controller}", f"{label}: fig3.png"))
        if e.poster is not None:
            img = (f'<img class="poster" alt="poster frame of {label}" '
                   f'src="{parts.png_data_uri(e.poster)}">')
            if e.video is not None:
                href = html.escape(_relative(e.video, out_dir))
                img = f'<a href="{href}" title="play the video">{img}</a>'
            cards.append(f"<figure>{img}<figcaption>{label}: poster (click to play)</figcaption></figure>")
    if cards:
        parts_.append('<div class="gallery">' + "".join(cards) + "</div>")
    if not parts_:
        return ""
    return f'<section id="sc-{html.escape(scenario)}"><h2>{html.escape(scenario)}</h2>' + "\n".join(parts_) + "</section>"


def _relative(path: Path, start: Path) -> str:
    return Path(os.path.relpath(path.resolve(), start.resolve())).as_posix()


def metadata_html(entries: list[RunEntry]) -> str:
    th = "".join(f"<th>{k}</th>" for k in ("scenario", "controller", *META_KEYS))
    rows = []
    for e in entries:
        cells = [e.scenario, e.controller] + [str(e.metadata.get(k, "—")) for k in META_KEYS]
        rows.append("<tr>" + "".join(f'<td data-v="{html.escape(c)}">{html.escape(c)}</td>' for c in cells) + "</tr>")
    return f'<table class="meta sortable"><thead><tr>{th}</tr></thead><tbody>' + "".join(rows) + "</tbody></table>"


STYLE = """
body{font-family:system-ui,sans-serif;margin:1.5em;color:#222}
table{border-collapse:collapse;font-size:12px;margin:.5em 0}
th,td{border:1px solid #ccc;padding:2px 6px;text-align:right;white-space:nowrap}
td:nth-child(-n+3),th:nth-child(-n+3){text-align:left}
th{background:#eee;cursor:pointer;position:sticky;top:0;vertical-align:bottom}
th.asc::after{content:" ▲"} th.desc::after{content:" ▼"}
td.best{background:#c8f0c8;font-weight:bold}
td.st-ok{color:#060} td[class^="st-"]:not(.st-ok){color:#b00;font-weight:bold}
.warn{color:#b00} .note{color:#666}
.problems li{color:#b00;font-family:monospace}
img.plot{max-width:100%;border:1px solid #ddd}
.cards{display:flex;flex-wrap:wrap;gap:12px}
.card{text-align:center;font-size:13px}
img.poster{width:320px;border:1px solid #999}
.noposter{width:320px;height:240px;border:1px dashed #999;display:flex;flex-direction:column;justify-content:center;color:#666}
.scroll{overflow-x:auto}
"""

SCRIPT = """
document.querySelectorAll('table.sortable').forEach(function(table){
  table.querySelectorAll('th').forEach(function(th, col){
    th.addEventListener('click', function(){
      var asc = !th.classList.contains('asc');
      table.querySelectorAll('th').forEach(function(h){h.classList.remove('asc','desc');});
      th.classList.add(asc ? 'asc' : 'desc');
      var body = table.tBodies[0];
      var rows = Array.prototype.slice.call(body.rows);
      rows.sort(function(a, b){
        var x = a.cells[col].getAttribute('data-v'), y = b.cells[col].getAttribute('data-v');
        var nx = parseFloat(x), ny = parseFloat(y);
        if (x === '' || y === '') return (x === '') - (y === '');   // empty cells last, both ways
        var r = (!isNaN(nx) && !isNaN(ny)) ? nx - ny : x.localeCompare(y);
        return asc ? r : -r;
      });
      rows.forEach(function(r){body.appendChild(r);});
    });
  });
});
"""


def render_html(results_dir: Path, entries: list[RunEntry], problems: list[str], out_dir: Path,
                on_plot=None) -> str:
    from wbc.report.sweep_plots import report_section as sweep_sections
    from wbc.report.tune_plots import report_section as tune_sections

    rows, extra = all_rows(results_dir, entries, problems)
    board = scoreboard(rows)
    by_scenario: dict[str, list[RunEntry]] = {}
    for e in entries:
        by_scenario.setdefault(e.scenario, []).append(e)
    plots = plot_all(by_scenario, on_plot=on_plot)
    names = list(dict.fromkeys([*(r["scenario"] for r in rows), *sorted(
        p.name for p in results_dir.iterdir() if p.is_dir() and not p.name.startswith("."))]))
    sections = {s: scenario_html(s, by_scenario.get(s, []), out_dir, problems, plots.get(s), results_dir / s)
                for s in names}
    sections = {s: h for s, h in sections.items() if h}
    table_entries = sorted([*entries, *extra], key=lambda e: names.index(e.scenario) if e.scenario in names else 0)
    hands = sorted({f"{e.scenario}: {e.hand}" for e in entries})
    prob = ("<section><h2>Problems</h2><ul class=\"problems\">"
            + "".join(f"<li>{html.escape(p)}</li>" for p in problems) + "</ul></section>") if problems else ""
    now = _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    toc = " · ".join(f'<a href="#sc-{html.escape(s)}">{html.escape(s)}</a>' for s in sections)
    n_bench = len(extra)
    heading = discussion.title(rows)
    meta = (f'<section><h2>Run metadata</h2><div class="scroll">{metadata_html(entries)}</div></section>'
            if entries else "")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(heading)}</title>
<style>{STYLE}{parts.STYLE}</style></head><body>
<h1>{html.escape(heading)}</h1>
<p class="note">{len(entries)} run folders{f" and {n_bench} rows of benchmark.csv" if n_bench else ""} in
<code>{html.escape(str(results_dir))}</code>, built {now}. Figures: {toc or "none"}.</p>
{prob}
<section><h2>Scoreboard</h2>
<div class="scroll">{parts.scoreboard_html(board)}</div>
{discussion.who_wins_html(results_dir)}
<details><summary>Every metric of every run ({len(table_entries)} rows; click a header to sort)</summary>
<p class="note"><code>hand.*</code> is the scenario's wall hand{" (" + html.escape(", ".join(hands)) + ")" if hands else ""};
errors are RMS over the task phase or final values, SI units as given under each header.</p>
<div class="scroll">{table_html(table_entries)}</div></details></section>
{"".join(sections.values())}
{sweep_sections(results_dir)}
{tune_sections(results_dir)}
{meta}
<script>{SCRIPT}{parts.SCRIPT}</script>
</body></html>
"""


def build_report(results_dir: Path | str = "results", output: Path | str | None = None,
                 on_plot=None) -> tuple[Path, list[str]]:
    """Write the report page; return its path and the problems found (also listed in the page).
    ``on_plot(done, total)`` after each comparison figure (drawn or read from the cache)."""
    results_dir = Path(results_dir)
    out = results_dir / REPORT_NAME if output is None else Path(output)
    clean_leftovers(results_dir)            # what killed writers left (a half-written cache figure)
    entries, problems = scan(results_dir)
    page = render_html(results_dir, entries, problems, out.parent, on_plot)
    _write_atomic(out, page)
    return out, problems


def _write_atomic(path: Path, text: str) -> None:
    """Write through a temporary file and ``os.replace`` (:func:`wbc.results.outputs.write_text`: mode
    0666 & ~umask, a page to open and share)."""
    write_text(path, text)
