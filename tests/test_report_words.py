"""The report says what it shows: a title naming its scenarios, controllers, robots and run count,
and the results README's "who wins what, and why" beside the scoreboard it explains."""

from __future__ import annotations

import json

from wbc.report.discussion import markdown_html, title
from wbc.report.page import build_report

README = """# Results

Intro that the report does not repeat.

## Who wins what, and why

**The paper's experiment (`paper-wipe`).** The QP tracks the force best: **2.6 mN**.

- **OSC draws the line best**: the hand is its top
  priority.
- `rns` needs the switch.

| | HOAP-2 |
|---|---|
| force | **qp** 0.09 % |

## How these files are made

Not shown in the report.
"""


def _folder(tmp_path, readme: bool):
    root = tmp_path / ("results" if readme else "runs")
    for controller, pos in (("rns", 3e-4), ("qp", 1e-4)):
        d = root / "paper-wipe" / controller
        d.mkdir(parents=True)
        (d / "summary.json").write_text(json.dumps({"status": "ok", "right_hand.pos_err_rms_task": pos}))
        (d / "metadata.json").write_text(json.dumps({"robot": "hoap2", "scenario": "paper-wipe"}))
    if readme:
        (root / "README.md").write_text(README)
    return root


def test_the_title_names_what_the_report_shows(tmp_path):
    page = build_report(_folder(tmp_path, readme=False), tmp_path / "r.html")[0].read_text()
    assert "<title>wbc report: paper-wipe × qp and rns on hoap2 (2 runs)</title>" in page
    assert "<h1>wbc report: paper-wipe × qp and rns on hoap2 (2 runs)</h1>" in page
    assert 'class="discussion"' not in page                      # no README: no discussion
    rows = [{"scenario": f"s{i}", "controller": c, "robot": r} for i in range(5) for c, r in
            (("rns", "hoap2"), ("qp", "talos"))]
    assert title(rows) == "wbc report: 5 scenarios × qp and rns on hoap2 and talos (10 runs)"


def test_the_who_wins_text_sits_beside_the_scoreboard(tmp_path):
    page = build_report(_folder(tmp_path, readme=True), tmp_path / "r.html")[0].read_text()
    board, words, details = (page.index('class="score'), page.index('class="discussion"'),
                             page.index("Every metric of every run"))
    assert board < words < details                                # after the scoreboard, before the details
    assert "<h3>Who wins what, and why</h3>" in page
    assert ("<strong>The paper's experiment (<code>paper-wipe</code>).</strong> The QP tracks the force best: "
            "<strong>2.6 mN</strong>.") in page
    assert "<li><strong>OSC draws the line best</strong>: the hand is its top priority.</li>" in page
    assert "<td><strong>qp</strong> 0.09 %</td>" in page
    assert "Not shown in the report" not in page and "Intro that" not in page


def test_markdown_is_escaped():
    assert markdown_html("a <b> & `x<y`") == "<p>a &lt;b&gt; &amp; <code>x&lt;y</code></p>"
