"""A typo cannot overwrite results: unknown controllers fail before anything is written, a
compare leaves no figure of an earlier comparison beside its new table, and ``wbc curate`` does
not replace a fuller curated table by a subset unless forced."""

from __future__ import annotations

import pytest

from tests.test_faults import _run_main, scenario_file
from wbc import controller as registry
from wbc.errors import WbcError


def _one_line_unknown(res, name: str) -> str:
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert f"unknown controller {name!r}" in lines[0] and "available: " in lines[0]
    for known in ("rns", "pd-hold", "qp"):
        assert known in lines[0].split("available: ")[1]
    return lines[0]


def test_compare_with_an_unknown_controller_exits_2_and_writes_nothing(tmp_path):
    out = tmp_path / "r"
    (out / "stand").mkdir(parents=True)
    table = out / "stand" / "compare.csv"
    table.write_text("controller,status\nrns,ok\nqp,ok\n")
    res = _run_main(["compare", str(scenario_file(tmp_path)), "-c", "pd-hold", "-c", "rnss",
                     "--out", str(out), "--no-progress"])
    _one_line_unknown(res, "rnss")
    assert table.read_text() == "controller,status\nrns,ok\nqp,ok\n"
    assert sorted(p.name for p in (out / "stand").iterdir()) == ["compare.csv"]   # nothing ran


def test_benchmark_with_an_unknown_controller_exits_2_before_running(tmp_path):
    out = tmp_path / "r"
    res = _run_main(["benchmark", "-s", "stand", "-c", "rnss", "--out", str(out), "--no-progress"])
    _one_line_unknown(res, "rnss")
    assert not out.exists()


class _FailsAtReset:
    name, version = "fails-at-reset", "1"

    def reset(self, context, tasks, config):
        raise RuntimeError("reset exploded")

    def compute(self, state, t):
        raise AssertionError("never stepped")


@pytest.fixture
def fails_at_reset():
    registry.register(_FailsAtReset.name, _FailsAtReset)
    yield _FailsAtReset.name
    registry.unregister(_FailsAtReset.name)


@pytest.mark.slow
def test_a_compare_leaves_no_stale_figure_beside_its_new_table(tmp_path, fails_at_reset):
    out = tmp_path / "r"
    folder = out / "stand"
    folder.mkdir(parents=True)
    stale = {"compare.png": b"stale png", "compare-log.svg": b"stale svg"}
    for name, data in stale.items():
        (folder / name).write_bytes(data)
    path = scenario_file(tmp_path)
    # no run finished: there is nothing to draw, so the old figures go
    res = _run_main(["compare", str(path), "-c", fails_at_reset, "--out", str(out), "--no-plot", "--no-progress"])
    assert res.exit_code == 0, res.output
    assert (folder / "compare.csv").is_file()
    assert not any((folder / name).exists() for name in stale)
    # a run finished: the figures the folder holds are redrawn from its log, even with --no-plot
    for name, data in stale.items():
        (folder / name).write_bytes(data)
    res = _run_main(["compare", str(path), "-c", "pd-hold", "--out", str(out), "--no-plot", "--no-progress"])
    assert res.exit_code == 0, res.output
    assert (folder / "compare.png").read_bytes().startswith(b"\x89PNG")
    assert (folder / "compare-log.svg").read_text().lstrip().startswith("<?xml")
    assert not (folder / "compare-log.png").exists()             # --no-plot draws no new figure


def _benchmark(path, controllers):
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = [f"{sc},{c},ok" for sc in ("paper-wipe", "stand") for c in controllers]
    path.write_text("scenario,controller,status\n" + "\n".join(rows) + "\n")
    path.with_suffix(".md").write_text(f"{len(rows)} rows\n")


def test_curate_refuses_to_replace_a_fuller_table_by_a_subset(tmp_path):
    from wbc.results.curate import curate

    src, dest = tmp_path / "runs", tmp_path / "results"
    _benchmark(src / "benchmark.csv", ["rns"])
    _benchmark(dest / "benchmark.csv", ["rns", "qp", "osc"])
    before = (dest / "benchmark.csv").read_text()
    with pytest.raises(WbcError) as info:
        curate(src, dest)
    msg = str(info.value)
    assert "\n" not in msg and str(dest / "benchmark.csv") in msg and "6 runs by 2" in msg
    assert "paper-wipe/qp" in msg and "--force" in msg
    assert (dest / "benchmark.csv").read_text() == before and (dest / "benchmark.md").read_text() == "6 rows\n"
    # the CLI: one line, exit status 2
    res = _run_main(["curate", "--out", str(src), "--to", str(dest)])
    assert res.exit_code == 2 and len(res.stderr.strip().splitlines()) == 1, res.output
    # a superset replaces without --force; --force replaces a subset
    _benchmark(src / "benchmark.csv", ["rns", "qp", "osc", "rns-ns"])
    assert (dest / "benchmark.csv") in curate(src, dest)
    _benchmark(src / "benchmark.csv", ["rns"])
    res = _run_main(["curate", "--out", str(src), "--to", str(dest), "--force"])
    assert res.exit_code == 0, res.output
    assert (dest / "benchmark.csv").read_text() == (src / "benchmark.csv").read_text()


def test_curate_refuses_a_one_controller_compare_over_a_full_one(tmp_path):
    from wbc.results.curate import curate

    src, dest = tmp_path / "runs", tmp_path / "results"
    for root, names in ((src, ["pd-hold"]), (dest, ["pd-hold", "rns"])):
        (root / "sc").mkdir(parents=True)
        (root / "sc" / "compare.csv").write_text("controller,scenario,status\n"
                                                 + "".join(f"{n},sc,ok\n" for n in names))
    with pytest.raises(WbcError, match=r"compare\.csv: would replace 2 runs by 1 .*missing: sc/rns"):
        curate(src, dest, ["sc"])
