"""``wbc tune``: search spaces checked against the settings' ranges, a controller's own task gains,
the objective, held-out variants disjoint, the same best parameters on the local pool and a Dask
LocalCluster, and a killed study resumed with exactly the missing trials and runs."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from wbc import controller as registry
from wbc.controller import Rule, check_space, choice, integer, linear, log, setting, setting_spaces
from wbc.errors import ConfigError, ScenarioError
from wbc.scenario import overrides
from wbc.sweep import objective as obj
from wbc.sweep import tunefile
from wbc.sweep.executors import DaskExecutor, LocalPool
from wbc.sweep.table import SweepTable

pytest.importorskip("optuna")

TINY = """name = "tiny"
scenario = "stand"
trials = 4
batch = 2
seed = 3
[set]
duration = 0.05
[[variants]]
name = "nominal"
[[variants]]
name = "heavy"
set = { "disturbances.model_mismatch.inertia_scale.*" = 1.1 }
[[held_out]]
name = "light"
set = { "disturbances.model_mismatch.inertia_scale.*" = 0.9 }
"""


def _tune_file(tmp_path: Path, body: str = TINY, name: str = "tiny.toml") -> Path:
    p = tmp_path / name
    p.write_text(body)
    return p


# -- spaces -------------------------------------------------------------------------------------
def test_every_shipped_controller_declares_spaces_inside_its_ranges():
    for name in ("rns", "rns-ns", "osc", "qp", "pd-hold"):
        cls = registry.config_class(name)
        spaces = setting_spaces(cls)                      # raises if one lay outside its range
        assert spaces, name
        for key, space in spaces.items():                 # the default is a value the space can reach
            default = next(f.default for f in __import__("dataclasses").fields(cls) if f.name == key)
            assert space.contains(default), (name, key, space, default)
    sc = overrides.load("paper-wipe")
    params = tunefile.parameters("rns", tunefile.default_spec("paper-wipe"), sc)
    hand_kp = next(p for p in params if p.name == "tasks.hands.*.kp")
    assert hand_kp.keys == ("controllers.rns.tasks.hands.right_hand.kp", "controllers.rns.tasks.hands.left_hand.kp")
    assert hand_kp.default == 400.0


def test_placo_declares_spaces_inside_its_ranges(monkeypatch):
    """placo's module read with a stand-in ``placo`` (the peer lives in its own venv)."""
    import importlib.util
    import types

    monkeypatch.setitem(sys.modules, "placo", types.ModuleType("placo"))
    path = Path(__file__).resolve().parents[1] / "controllers" / "placo_peer.py"
    spec = importlib.util.spec_from_file_location("_placo_spaces", path)
    mod = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "_placo_spaces", mod)       # dataclasses look their module up
    spec.loader.exec_module(mod)
    spaces = setting_spaces(mod.PlacoConfig)
    assert set(spaces) == {"w_hand", "w_force_axis", "w_com", "w_posture", "torque_cost", "admittance_mass"}
    assert mod.PlacoController.config_class is mod.PlacoConfig and mod.PlacoController.tune_tasks
    for k, space in mod.PlacoController.tune_tasks.items():
        check_space(space, float, tunefile.TASK_RULE, "placo", k)


@pytest.mark.parametrize("space, rule, kind", [
    (log(-1.0, 10.0), Rule(min=0.0), float),           # below min (and log of a negative)
    (linear(0.0, 2.0), Rule(min=0.0, max=1.0), float),  # above max
    (log(1e-9, 1.0), Rule(gt=1e-6), float),             # not above gt
    (linear(0.0, 1.0), Rule(gt=0.0), float),            # the exclusive bound itself
    (integer(2, 80), Rule(min=3, max=64), int),
    (linear(1.0, 5.0), Rule(min=1), int),               # a float space on an int setting
    (choice("euclidean", "other"), Rule(choices=("euclidean", "inertia")), str),
    (linear(3.0, 1.0), Rule(), float),                  # empty
])
def test_a_space_outside_the_settings_range_is_refused_in_one_line(space, rule, kind):
    with pytest.raises(ConfigError) as exc:
        check_space(space, kind, rule, "controllers/x.py", "gain")
    assert "\n" not in str(exc.value) and "gain" in str(exc.value) and space.describe() in str(exc.value)
    check_space(choice(4, 8), int, Rule(min=3, max=64), "x", "n")          # inside: accepted


def test_out_of_range_spaces_are_refused_from_a_declaration_and_from_a_tune_file(tmp_path):
    @dataclass(frozen=True)
    class Bad:
        k: float = setting(1.0, min=0.0, tune=log(0.0, 1.0))
    with pytest.raises(ConfigError, match=r"k: expected a search space inside the setting's range"):
        setting_spaces(Bad)
    spec = tunefile.load_tune(_tune_file(tmp_path, TINY + '[space.pd-hold]\nkp = { linear = [-5.0, 50.0] }\n'))
    with pytest.raises(ConfigError) as exc:
        tunefile.parameters("pd-hold", spec, overrides.load("stand"))
    assert str(exc.value).count("\n") == 0 and "space.pd-hold.kp" in str(exc.value) and ">= 0" in str(exc.value)
    # a task key that is not a gain (a reference, a contact) is never tunable
    spec = tunefile.load_tune(_tune_file(tmp_path, TINY + '[space.rns]\n"tasks.feet.kp" = { log = [1.0, 5.0] }\n'))
    with pytest.raises(ConfigError, match=r"space\.rns\.tasks\.feet\.kp: expected a task gain or weight"):
        tunefile.parameters("rns", spec, overrides.load("stand"))
    # the command line: one line, exit status 2
    r = subprocess.run([sys.executable, "-m", "wbc.cli", "tune", str(tmp_path / "tiny.toml"), "-c", "rns",
                        "--out", str(tmp_path / "o"), "--no-progress"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "tasks.feet.kp" in r.stderr, r.stderr


# -- a controller's own task gains ---------------------------------------------------------------
def test_controller_task_gains_apply_to_that_controller_only():
    sc = overrides.load("stand", {"controllers.rns.tasks.com.kp": 20.0,
                                  "controllers.rns.tasks.hands.right_hand.kd": 7.0})
    com = {c: next(s for s in sc.tasks_for(c) if s.kind == "com").kp for c in ("rns", "qp")}
    assert com == {"rns": 20.0, "qp": 100.0} and sc.com.kp == 100.0
    hand = next(s for s in sc.tasks_for("rns") if s.kind == "hand" and s.name == "right_hand")
    assert hand.kd == 7.0 and sc.controller_config("rns") == {}        # not a setting of rns
    assert sc.hash != overrides.load("stand").hash
    for key, word in (("controllers.rns.tasks.hands.right_hand.position", "known key"),
                      ("controllers.rns.tasks.feet.kp", "known key"),
                      ("controllers.rns.tasks.com.priority", "known key"),
                      ("controllers.rns.tasks.com.kp", "a number >= 0")):
        with pytest.raises(ScenarioError, match=word):
            overrides.load("stand", {key: -1.0 if key.endswith("com.kp") else 1.0})


# -- metrics and objective -----------------------------------------------------------------------
def test_the_untuned_run_scores_one_and_a_failure_the_penalty():
    d = {"status": "ok", "hand.pos_err_rms_task": 2e-3, "com_err_max": 1e-3, "p_peak_after_startup": 0.01,
         "effort_tau_sq": 4.0}
    norms = obj.normalisers([d])
    assert obj.score([d], norms) == (1.0,) and obj.score([d], norms, "pareto") == (1.0, 1.0)
    better = {**d, "hand.pos_err_rms_task": 1e-3, "effort_tau_sq": 2.0}
    assert obj.score([better], norms)[0] == pytest.approx((0.5 + 1 + 1) / 3)
    assert obj.score([better], norms, "pareto") == pytest.approx(((0.5 + 1) / 2, 0.5))
    assert obj.score([{**d, "status": "fell"}], norms) == (obj.PENALTY,)
    # untuned settings that fail on a variant score the penalty there: their J is above 1
    failed = {"status": "saturated", "com_err_max": 5e-3}
    both = obj.normalisers([d, failed])
    assert obj.score([d, failed], both) == ((1 + obj.PENALTY) / 2,)
    assert both[1]["com_err_max"] == d["com_err_max"]          # normalised by the variants that did not fail


# -- held-out variants ---------------------------------------------------------------------------
def test_held_out_variants_are_disjoint_from_the_tuning_variants(tmp_path):
    spec = tunefile.load_tune(Path(__file__).resolve().parents[1] / "scenarios" / "tune" / "paper-wipe.toml")
    hashes = tunefile.check_disjoint(spec)
    assert {hashes[v.name] for v in spec.held_out}.isdisjoint({hashes[v.name] for v in spec.variants})
    assert len(spec.variants) >= 2 and len(spec.held_out) >= 1
    # a held-out variant that resolves to a tuning variant (here: the same mismatch written as 1.1)
    same = TINY.replace('name = "light"\nset = { "disturbances.model_mismatch.inertia_scale.*" = 0.9 }',
                        'name = "light"\nset = { "disturbances.model_mismatch.inertia_scale.*" = 1.10 }')
    with pytest.raises(ConfigError) as exc:
        tunefile.check_disjoint(tunefile.load_tune(_tune_file(tmp_path, same)))
    assert "\n" not in str(exc.value) and "'light'" in str(exc.value) and "'heavy'" in str(exc.value)


# -- studies -------------------------------------------------------------------------------------
def _study(tmp_path: Path, out: Path, executor, trials: int | None = None):
    from wbc.sweep.tune import Tuner

    return Tuner(tunefile.load_tune(_tune_file(tmp_path)), "pd-hold", out, executor).run(trials)


def _trials(folder: Path) -> list[tuple]:
    import pandas as pd

    df = pd.read_csv(folder / "trials.csv")
    return [tuple(r) for r in df.itertuples(index=False)]


@pytest.fixture(scope="module")
def local_study(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tune-local")
    return tmp, _study(tmp, tmp / "out", LocalPool(2))


@pytest.mark.slow
def test_same_best_parameters_on_the_local_pool_and_a_dask_local_cluster(local_study, tmp_path):
    _, local = local_study
    assert len(_trials(local.folder)) == 4 and len(set(_trials(local.folder))) == 4
    with DaskExecutor(workers=2) as ex:
        dask = _study(tmp_path, tmp_path / "out", ex)
    assert dask.best == local.best
    assert _trials(dask.folder) == _trials(local.folder)            # every trial, bit for bit
    assert dask.held_out == local.held_out and local.held_out["untuned"] == [1.0]
    from wbc.sweep.tune import tuned_overrides

    assert tuned_overrides(local.folder.parent.parent, "tiny", ["pd-hold"]) == local.best["overrides"]


def test_tuned_overlays_are_read_per_controller_and_keep_to_its_table(tmp_path):
    from wbc.sweep.tune import tuned_overrides

    (tmp_path / "stand").mkdir()
    (tmp_path / "stand" / "rns.toml").write_text('"controllers.rns.k_d" = 0.1\n"controllers.rns.tasks.com.kp" = 50.0\n')
    ov = tuned_overrides(tmp_path, "stand", ["rns", "qp"])
    assert ov == {"controllers.rns.k_d": 0.1, "controllers.rns.tasks.com.kp": 50.0}
    sc = overrides.load("stand", ov)
    assert sc.controller_config("rns") == {"k_d": 0.1} and sc.com.kp == 100.0
    (tmp_path / "stand" / "qp.toml").write_text('"tasks.com.kp" = 50.0\n')     # every controller's CoM gain
    with pytest.raises(ConfigError, match=r"qp\.toml: tasks\.com\.kp: expected a dotted key of controllers\.qp\."):
        tuned_overrides(tmp_path, "stand", ["qp"])


@pytest.mark.slow
def test_a_killed_study_resumes_with_exactly_the_missing_trials(local_study, tmp_path):
    from wbc.sweep.tune import Tuner

    _, local = local_study
    path = _tune_file(tmp_path)
    journal = tmp_path / "out" / "tune" / "tiny" / "pd-hold" / "rows.jsonl"
    client = subprocess.Popen([sys.executable, "-m", "wbc.cli", "tune", str(path), "-c", "pd-hold", "--out",
                               str(tmp_path / "out"), "-j", "1", "--no-progress"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120            # killed once the untuned runs and a trial's first run are in
        while time.monotonic() < deadline and not (journal.exists() and journal.read_text().count("\n") >= 4):
            time.sleep(0.01)
        client.kill()
        client.wait(30)
    finally:
        if client.poll() is None:
            client.kill()
    before = SweepTable(journal.parent).finished()
    assert 4 <= len(before) < 3 + 4 * 2, "the study finished or never started"
    resumed = Tuner(tunefile.load_tune(path), "pd-hold", tmp_path / "out", LocalPool(2)).run()
    after = SweepTable(journal.parent).finished()
    assert resumed.ran == len(after) - len(before)                  # only the missing runs ...
    lines = [json.loads(x) for x in journal.read_text().splitlines()]
    assert len(lines) == len({x["run_id"] for x in lines}) == len(after)   # ... none twice
    assert _trials(resumed.folder) == _trials(local.folder)         # the same trials as uninterrupted
    assert resumed.best == local.best
    again = Tuner(tunefile.load_tune(path), "pd-hold", tmp_path / "out", LocalPool(2)).run()
    assert again.ran == 0 and again.told == 0                       # a finished study runs nothing


def test_run_with_tuned_applies_each_controllers_overlay_to_its_runs_only(tmp_path):
    from click.testing import CliRunner

    from wbc.cli.main import cli
    from wbc.results.store import read_run

    (tmp_path / "tuned" / "stand").mkdir(parents=True)
    (tmp_path / "tuned" / "stand" / "rns.toml").write_text('"controllers.rns.tasks.com.kp" = 5.0\n')
    args = ["run", "stand", "-c", "rns", "-c", "pd-hold", "--set", "duration=0.02", "--no-progress"]
    assert CliRunner().invoke(cli, [*args, "--out", str(tmp_path / "a")]).exit_code == 0
    assert CliRunner().invoke(cli, [*args, "--out", str(tmp_path / "b"), "--tuned", str(tmp_path / "tuned")]).exit_code == 0
    (plain,), (tuned,) = (list((tmp_path / d).iterdir()) for d in "ab")
    assert tuned.name.startswith(plain.name + "@tuned-")                        # the untuned variant's name
    s = {d: {c: read_run(p / c)[1] for c in ("rns", "pd-hold")} for d, p in (("a", plain), ("b", tuned))}
    assert s["a"]["pd-hold"]["com_err_max"] == s["b"]["pd-hold"]["com_err_max"]   # pd-hold untouched
    assert s["a"]["rns"]["com_err_max"] != s["b"]["rns"]["com_err_max"]           # rns with its CoM gain


def test_scoreboard_shows_untuned_and_tuned_values_and_ranks_side_by_side():
    from wbc.results.scoreboard import render, scoreboard

    def row(scenario, controller, com):
        return {"scenario": scenario, "controller": controller, "status": "ok", "com_err_max": com,
                "tau_peak_after_startup": 1.0}
    rows = [row("stand", "rns", 2e-3), row("stand", "qp", 1e-3),
            row("stand@tuned-0123abcd", "rns", 0.5e-3), row("stand@tuned-0123abcd", "qp", 1e-3)]
    text = render(scoreboard(rows, {}), "txt")
    side = text.split("untuned → tuned")[1].splitlines()
    rns = next(line for line in side if " rns " in line)
    assert "2 (2) → 0.5 (1)" in rns                       # rns ranks 2nd untuned, 1st tuned
    assert "1 (1) → 1 (2)" in next(line for line in side if " qp " in line)
    assert "untuned → tuned" not in render(scoreboard(rows[:2], {}), "txt")   # nothing tuned: no section
    assert "untuned → tuned" in render(scoreboard(rows, {}), "md")


def test_curate_copies_overlays_and_study_figures_into_results_tuned(tmp_path):
    from wbc.results.curate import curate

    study = tmp_path / "runs" / "tune" / "paper-wipe" / "rns"
    study.mkdir(parents=True)
    (study / "tuned.toml").write_text('"controllers.rns.k_d" = 0.1\n')
    (study / "tune.json").write_text("{}")
    (study / "rows.jsonl").write_text("")                # runs are not curated
    written = curate(tmp_path / "runs", tmp_path / "results", ["paper-wipe"])
    got = sorted(p.relative_to(tmp_path / "results").as_posix() for p in written)
    assert got == ["tuned/paper-wipe/rns.toml", "tuned/paper-wipe/rns/tune.json"]
    from wbc.sweep.tune import tuned_overrides

    assert tuned_overrides(tmp_path / "results" / "tuned", "paper-wipe", ["rns"]) == {"controllers.rns.k_d": 0.1}
    (study / "tuned.toml").write_text('"controllers.rns.k_d" = 0.2\n')
    curate(tmp_path / "runs", tmp_path / "results")        # a bare curate refreshes what results/tuned holds
    assert "0.2" in (tmp_path / "results" / "tuned" / "paper-wipe" / "rns.toml").read_text()


@pytest.mark.slow
def test_pareto_mode_gives_a_front_and_the_report_shows_the_study(tmp_path):
    from wbc.report.tune_plots import plot_tune, report_section
    from wbc.sweep.tune import Tuner

    body = TINY.replace("trials = 4", "trials = 4\nobjective = \"pareto\"")
    o = Tuner(tunefile.load_tune(_tune_file(tmp_path, body)), "pd-hold", tmp_path / "out", LocalPool(1)).run()
    meta = json.loads((o.folder / "tune.json").read_text())
    assert meta["labels"] == ["tracking", "effort"] and meta["best"]["front"]
    values = {t.number: t.values for t in o.study.trials}
    front = [values[n] for n in meta["best"]["front"]]
    for a in front:                                        # no front trial dominates another
        assert not any(b[0] <= a[0] and b[1] <= a[1] and b != a for b in front)
    assert [p.name for p in plot_tune(o.folder)][-1] == "pareto.png"
    html = report_section(tmp_path / "out")
    assert "Tuning stand × pd-hold" in html and html.count("data:image/png") >= 2
