"""Pieces of the report page (wbc.report.page): the scoreboard table, figures that enlarge on a
click, the committed figures of a folder, and the rows of ``benchmark.csv``."""

from __future__ import annotations

import base64
import html
from wbc.results.scoreboard import HEADLINE, legend, notes

# metric (with the wall hand written as "hand.") -> (unit, better: "low" | "high" | None)
METRICS = {
    "t_end": ("s", "high"),
    "hand.pos_err_rms_task": ("m", "low"), "hand.pos_err_final": ("m", "low"),
    "hand.force_err_rms_task": ("N", "low"), "hand.force_err_final": ("N", "low"),
    "com_err_max": ("m", "low"), "com_err_final": ("m", "low"),
    "p_peak": ("kg m/s", "low"), "p_peak_after_startup": ("kg m/s", "low"), "p_final_rel": ("-", "low"),
    "l_peak_after_startup": ("kg m²/s", "low"), "tau_peak_after_startup": ("N m", "low"),
    "l_peak": ("kg m²/s", "low"), "l_final_rel": ("-", "low"),
    "dq_absmax_final": ("rad/s", "low"), "tau_peak": ("N m", "low"),
    "foot_drift_max": ("m", "low"), "cop_margin_min": ("m", "high"), "friction_ratio_max": ("-", "low"),
    "time_control_median_us": ("µs", "low"), "time_control_p99_us": ("µs", "low"),
}
COMPARE_FIGURES = (("compare.png", "Fig. 3 layout, controllers overlaid"),
                   ("compare-log.png", "magnitudes on log axes"))


def png_data_uri(data: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def figure_html(png: bytes, alt: str, caption: str, cls: str = "plot") -> str:
    """An embedded PNG shown at the page width; a click shows it at full resolution."""
    return (f'<figure><img class="{cls} zoomable" alt="{html.escape(alt)}" title="click to enlarge" '
            f'src="{png_data_uri(png)}"><figcaption>{caption}</figcaption></figure>')


def scoreboard_html(board: list[dict]) -> str:
    """The scoreboard (wbc.results.scoreboard) as a table: rank 1 highlighted, ranks in small type,
    threshold violations in the cell's tooltip."""
    metrics = [m for m in HEADLINE if any(r["metrics"][m.key]["value"] is not None for r in board)]
    robot = len({r["robot"] for r in board if r["robot"]}) > 1
    cols = ["scenario", *(["robot"] if robot else []), "controller", "status", "checks"]
    th = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    th += "".join(f'<th title="{html.escape(m.key)}">{html.escape(m.label)}<br><small>[{html.escape(m.unit)}]'
                  f"</small></th>" for m in metrics)
    rows = []
    index, failed_bounds = notes(board)
    for r in board:
        passed = r["passed"]
        check = "—" if passed is None else ("pass" if passed else f"FAIL [{index[id(r)]}]")
        ccls = "" if passed is None else (' class="pass"' if passed else ' class="fail"')
        ids = [r["scenario"], *([r["robot"]] if robot else []),
               r["controller"] + (" (ref)" if r["reference"] else ""), r["status"]]
        cells = [f'<td data-v="{html.escape(str(v))}">{html.escape(str(v))}</td>' for v in ids]
        cells[-1] = cells[-1].replace("<td ", f'<td class="st-{html.escape(str(r["status"]))}" ', 1)
        cells.append(f'<td data-v="{check}"{ccls} title="{html.escape(chr(10).join(r["violations"]))}">{check}</td>')
        for m in metrics:
            cell = r["metrics"][m.key]
            v, rank = cell["value"], cell["rank"]
            cls = ' class="best"' if rank == 1 else ""
            rk = f' <small>({rank})</small>' if rank is not None else ""
            cells.append(f'<td data-v="{"" if v is None else repr(v)}"{cls}>{html.escape(cell["display"])}{rk}</td>')
        rows.append("<tr>" + "".join(cells) + "</tr>")
    failed = "".join(f"<li>{html.escape(n)}</li>" for n in failed_bounds)
    return (f'<table class="score sortable"><thead><tr>{th}</tr></thead><tbody>{"".join(rows)}</tbody></table>'
            + (f'<ul class="note">{failed}</ul>' if failed else "")
            + f'<p class="note">{html.escape(legend(board))}</p>')


STYLE = """
img.zoomable{cursor:zoom-in}
.zoomed{position:fixed;inset:0;z-index:10;background:rgba(0,0,0,.85);overflow:auto;cursor:zoom-out;text-align:center}
.zoomed img{max-width:none;width:auto;margin:1em auto;background:#fff}
table.score td.pass{color:#060} table.score td.fail{color:#b00;font-weight:bold}
details summary{cursor:pointer;color:#036;margin:.5em 0}
.gallery{display:flex;flex-wrap:wrap;gap:12px} .gallery figure{margin:0;width:380px}
.gallery img{width:100%;border:1px solid #ccc}
"""

SCRIPT = """
document.addEventListener('click', function(ev){
  var open = document.querySelector('.zoomed');
  if (open) { open.remove(); return; }
  var img = ev.target.closest('img.zoomable');
  if (!img) return;
  var box = document.createElement('div');
  box.className = 'zoomed';
  var big = document.createElement('img');
  big.src = img.src; big.alt = img.alt;
  box.appendChild(big);
  document.body.appendChild(box);
});
"""
