"""Pieces of the report page (wbc.report.page): the scoreboard table, figures that enlarge on a
click, the committed figures of a folder, and the rows of ``benchmark.csv``."""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
COMPARE_FIGURES = (("compare.png", "Fig. 3 layout, controllers overlaid"),
                   ("compare-log.png", "magnitudes on log axes"))


def png_data_uri(data: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def figure_html(png: bytes, alt: str, caption: str, cls: str = "plot") -> str:
    """An embedded PNG shown at the page width; a click shows it at full resolution."""
    return (f'<figure><img class="{cls} zoomable" alt="{html.escape(alt)}" title="click to enlarge" '
            f'src="{png_data_uri(png)}"><figcaption>{caption}</figcaption></figure>')


def read_png(path: Path, problems: list[str]) -> bytes | None:
    """The bytes of a PNG file, or None (and a problem) when it is not one."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        problems.append(f"{path}: unreadable ({exc.strerror})")
        return None
    if not data.startswith(PNG_MAGIC):
        problems.append(f"{path}: not a PNG file; not shown")
        return None
    return data


def scoreboard_html(board: list[dict]) -> str:
    """The scoreboard (wbc.results.scoreboard) as a table: rank 1 highlighted, ranks in small type,
    threshold violations in the cell's tooltip."""
    from wbc.results.scoreboard import HEADLINE, header, legend

    metrics = [m for m in HEADLINE if any(r["metrics"][m.key]["value"] is not None for r in board)]
    robot = len({r["robot"] for r in board if r["robot"]}) > 1
    cols = ["scenario", *(["robot"] if robot else []), "controller", "status", "checks"]
    th = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    th += "".join(f'<th title="{html.escape(m.key)}">{html.escape(m.label)}<br><small>[{html.escape(m.unit)}]'
                  f"</small></th>" for m in metrics)
    rows = []
    for r in board:
        passed = r["passed"]
        check = "—" if passed is None else ("pass" if passed else f"FAIL ({len(r['violations'])})")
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
    return (f'<table class="score sortable"><thead><tr>{th}</tr></thead><tbody>{"".join(rows)}</tbody></table>'
            f'<p class="note">{html.escape(legend())}</p>')


def benchmark_rows(results_dir: Path, problems: list[str]) -> list[dict]:
    """The rows of ``results_dir/benchmark.csv`` (wall hand as ``hand.*``), [] if there is none."""
    path = results_dir / "benchmark.csv"
    if not path.is_file():
        return []
    import pandas as pd

    try:
        df = pd.read_csv(path)
    except Exception as exc:  # noqa: BLE001 - an unreadable table is a reported problem
        problems.append(f"{path}: unreadable ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})")
        return []
    if not {"scenario", "controller"} <= set(df.columns):
        problems.append(f"{path}: no scenario/controller columns; not shown")
        return []
    return [{k: v for k, v in row.items() if not (isinstance(v, float) and math.isnan(v))}
            for row in df.to_dict("records")]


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
