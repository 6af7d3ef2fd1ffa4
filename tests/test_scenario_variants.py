"""A scenario changed by ``--set`` is a variant ``<name>@<hash>``: its runs get their own folders,
beside the nominal scenario's, and are never ranked with them."""

from __future__ import annotations

import json

import pytest

from tests.test_faults import _run_main, scenario_file
from wbc.scenario import overrides
from wbc.errors import ScenarioError
from wbc.scenario import load_scenario
from wbc.results.scoreboard import read_runs, scoreboard


def test_overrides_that_change_the_scenario_name_a_variant(tmp_path):
    path = scenario_file(tmp_path)
    nominal = load_scenario(path)
    variant = overrides.load(path, {"duration": 0.04})
    assert variant.name == f"stand@{variant.hash[:8]}" and variant.hash != nominal.hash
    assert overrides.load(path, {"duration": 0.04}).name == variant.name          # the same --set, the same name
    assert overrides.load(path, {"duration": 0.05}).name == "stand"               # changes nothing: the scenario
    assert overrides.load(path, {}).hash == nominal.hash


def test_a_scenario_file_cannot_take_a_variant_name(tmp_path):
    text = scenario_file(tmp_path).read_text()
    assert 'name = "stand"' in text
    path = scenario_file(tmp_path, text.replace('name = "stand"', 'name = "stand@0123abcd"'), "at.toml")
    with pytest.raises(ScenarioError, match="name"):
        load_scenario(path)


def test_set_runs_land_in_their_own_folder_and_are_ranked_apart(tmp_path):
    path, out = scenario_file(tmp_path), tmp_path / "r"
    for sets in ([], ["--set", "duration=0.04"]):
        for ctrl in ("rns", "qp"):
            res = _run_main(["run", str(path), "-c", ctrl, "--out", str(out), "--no-progress", *sets])
            assert res.exit_code in (0, 1), res.output
    folders = sorted(p.name for p in out.iterdir())
    assert len(folders) == 2 and folders[0] == "stand" and folders[1].startswith("stand@"), folders
    nominal = json.loads((out / "stand" / "rns" / "summary.json").read_text())
    variant = json.loads((out / folders[1] / "rns" / "summary.json").read_text())
    assert nominal["t_end"] == 0.05 and variant["t_end"] == 0.04                 # the nominal run is untouched
    meta = json.loads((out / folders[1] / "rns" / "metadata.json").read_text())
    assert folders[1] == f"stand@{meta['scenario_hash'][:8]}"
    board = scoreboard(read_runs(out), thresholds={})
    by = {(rec["scenario"], rec["controller"]): rec for rec in board}
    for scenario in folders:                   # each version ranks its own two runs
        ranks = {by[(scenario, c)]["metrics"]["com_err_max"]["rank"] for c in ("rns", "qp")}
        assert ranks and None not in ranks and 1 in ranks, (scenario, ranks)


def test_benchmark_with_set_reads_and_writes_the_variant_folder(tmp_path):
    from wbc.sweep import benchmark

    path, out = scenario_file(tmp_path), tmp_path / "r"
    (pair,) = benchmark.suite([str(path)], ["pd-hold"], {"duration": 0.04})
    assert benchmark.run_dir(pair, out).parent.name == pair.load().name != "stand"
    df = benchmark.run_suite([pair], out, jobs=1)
    assert df["scenario"].tolist() == [pair.load().name] and not (out / "stand").exists()
    assert benchmark.plan([pair], out) == ([], [pair])                           # up to date in its folder
