"""``wbc report``: the one-file HTML page of a results folder (wbc.report.page)."""

from __future__ import annotations

import base64
import io
import shutil
from html.parser import HTMLParser

import pytest
from click.testing import CliRunner

from tests.conftest import short_variant
from wbc.errors import WbcError
from wbc.report.page import METRICS, build_report
from wbc.sim.runner import run, write_results

GOOD = {("stand", "pd-hold"), ("stand", "rns"), ("paper-wipe", "pd-hold"), ("paper-wipe", "rns")}




@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Four good runs (two scenarios × two controllers) plus one broken folder of each kind."""
    import imageio.v3 as iio
    import numpy as np

    root = tmp_path_factory.mktemp("results")
    for scenario in ("stand", "paper-wipe"):
        sc = short_variant(scenario, 0.3)
        for controller in ("pd-hold", "rns"):
            write_results(run(sc, controller), root)
    poster = np.zeros((24, 32, 3), dtype=np.uint8)
    poster[:, :16] = 200
    iio.imwrite(root / "stand" / "rns" / "poster.png", poster)
    (root / "stand" / "rns" / "video.mp4").write_bytes(b"\x00")      # the page links it, never reads it
    (root / "stand" / "empty").mkdir()                                  # no files at all
    (root / "stand" / "corrupt").mkdir()
    (root / "stand" / "corrupt" / "summary.json").write_text("{ not json")
    shutil.copytree(root / "paper-wipe" / "rns", root / "paper-wipe" / "badlog")
    (root / "paper-wipe" / "badlog" / "log.parquet").write_bytes(b"PAR1 garbage")
    (root / "paper-wipe" / "badlog" / "poster.png").write_bytes(b"not a png")
    return root


class Page(HTMLParser):
    """The parts of the report the tests read."""

    def __init__(self, text: str):
        super().__init__()
        self.rows, self.imgs, self.problems, self.links, self.external = [], [], [], [], []
        self.heads = []
        self._table = self._row = self._cell = self._li = None
        self._in_problems = False
        self.feed(text)
        self.close()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._table = a.get("class", "")
        elif tag == "tr" and self._table and "bench" in self._table:
            self._row = []
        elif tag == "th" and self._table and "bench" in self._table:
            self.heads.append(a["title"].split(" [")[0])
        elif tag == "td" and self._row is not None:
            self._cell = {"text": "", "class": a.get("class", ""), "v": a.get("data-v")}
        elif tag == "img":
            self.imgs.append(a["src"])
        elif tag == "a":
            self.links.append(a.get("href", ""))
        elif tag == "ul":
            self._in_problems = "problems" in a.get("class", "")
        elif tag == "li" and self._in_problems:            # the page's list of problems only
            self._li = ""
        if tag in ("script", "img", "link") and "src" in a and not a["src"].startswith("data:"):
            self.external.append(a["src"])
        if tag == "link":
            self.external.append(a.get("href", ""))

    def handle_endtag(self, tag):
        if tag == "table":
            self._table = None
        elif tag == "tr" and self._row is not None:
            if self._row:
                self.rows.append(self._row)
            self._row = None
        elif tag == "td" and self._cell is not None:
            self._row.append(self._cell)
            self._cell = None
        elif tag == "ul":
            self._in_problems = False
        elif tag == "li" and self._li is not None:
            self.problems.append(self._li)
            self._li = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell["text"] += data
        if self._li is not None:
            self._li += data


@pytest.fixture(scope="module")
def report(results):
    path, problems = build_report(results)
    return path, problems, Page(path.read_text())


def test_one_table_row_per_readable_run(report):
    _, _, page = report
    keys = [(r[0]["text"], r[1]["text"]) for r in page.rows]
    assert len(keys) == len(set(keys))
    assert set(keys) == GOOD | {("paper-wipe", "badlog")}       # a bad log still has its summary row


def test_every_embedded_image_decodes(report):
    from PIL import Image

    _, _, page = report
    assert page.imgs and not page.external                 # everything embedded, nothing fetched
    sizes = []
    for src in page.imgs:
        assert src.startswith("data:image/png;base64,")
        img = Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1])))
        img.load()
        sizes.append(img.size)
    # two compare figures (one per scenario) and the one poster
    assert sum(1 for s in sizes if s[0] > 500) == 2 and (32, 24) in sizes


def test_broken_folders_are_reported_not_fatal(report, results):
    _, problems, page = report
    for folder, what in (("stand/empty", "summary.json: missing"), ("stand/corrupt", "summary.json: not valid JSON"),
                         ("paper-wipe/badlog", "unreadable log.parquet"), ("paper-wipe/badlog", "not a PNG")):
        hits = [p for p in problems if str(results / folder) in p and what in p]
        assert hits, (folder, what, problems)
        assert any(str(results / folder) in li and what in li for li in page.problems)


def test_cli_prints_the_problems(results, tmp_path):
    from wbc.cli.main import cli

    out = tmp_path / "r.html"
    res = CliRunner().invoke(cli, ["report", "--out", str(results), "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert out.exists() and str(out) in res.stdout
    assert "summary.json: missing" in res.stderr and "unreadable log.parquet" in res.stderr


def test_scoreboard_on_top_highlights_rank_one(report, results):
    """The scoreboard comes first; its highlighted cells are exactly the rank-1 values of
    wbc.results.scoreboard over the same runs; the details table has every metric."""
    from wbc.results.scoreboard import read_runs, scoreboard

    path, _, page = report
    text = path.read_text()
    assert text.index('class="score') < text.index('class="bench')
    score = text[text.index('class="score'):text.index("</table>", text.index('class="score'))]
    board = scoreboard(read_runs(results))
    n_rank1 = sum(1 for r in board for m in r["metrics"].values() if m["rank"] == 1)
    assert n_rank1 >= 10 and score.count('class="best"') == n_rank1
    assert not any(r["reference"] and any(m["rank"] for m in r["metrics"].values()) for r in board)
    assert page.heads[:3] == ["scenario", "controller", "status"] and set(page.heads[3:]) <= set(METRICS)


def test_fresh_clone_report_shows_committed_figures_without_problems(tmp_path):
    """The curated results/ of a clean clone (no logs) give a page without problems that
    embeds every committed compare and run figure."""
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    if shutil.which("git") is None or not (root / ".git").exists():
        pytest.skip("needs a git checkout and the git binary")
    clone = tmp_path / "wbc"
    subprocess.run(["git", "clone", "--quiet", str(root), str(clone)], check=True)
    path, problems = build_report(clone / "results", tmp_path / "report.html")
    assert problems == []
    page = Page(path.read_text())
    assert not page.problems
    committed = sorted((clone / "results").glob("*/compare*.png")) + sorted((clone / "results").glob("*/*/fig3.png"))
    assert len(committed) >= 2
    embedded = {base64.b64decode(src.split(",", 1)[1]) for src in page.imgs}
    assert all(f.read_bytes() in embedded for f in committed)
    bench = {r["scenario"] for r in __import__("pandas").read_csv(clone / "results" / "benchmark.csv").to_dict("records")}
    assert bench <= {r[0]["text"] for r in page.rows}          # every benchmark scenario is in the table


def test_video_link_is_relative_and_page_is_rebuilt_from_cache(report, results):
    _, _, page = report
    assert "stand/rns/video.mp4" in page.links
    cached = list((results / "stand" / ".report-cache").glob("compare-*.png"))
    assert len(cached) == 1
    path2, _ = build_report(results, results / "again.html")
    page2 = Page(path2.read_text())
    assert page2.rows == page.rows and sorted(page2.imgs) == sorted(page.imgs)


def test_missing_results_folder_is_one_line_error(tmp_path):
    with pytest.raises(WbcError, match="not a results folder"):
        build_report(tmp_path / "nope")
