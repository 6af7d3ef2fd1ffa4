"""Command-line messages a newcomer meets: one line and exit status 2 for a missing path, a
did-you-mean for an unknown key, shipped files named relative to the project, a scenario folder
that is not a run folder, broken plugins kept out of the "available" list, where ``plot -o``
writes, unvalidated plugin settings, compare -j."""

from __future__ import annotations

import subprocess
import tomllib
from pathlib import Path

import pytest

from tests.test_faults import _run_main, one_line_exit_2
from wbc import controller as registry
from wbc.errors import ConfigError, WbcError
from wbc.results.provenance import project_root
from wbc.scenario import load_scenario, parse_scenario

ROOT = project_root()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A real 0.2 s stand run of pd-hold in OUT/stand-short/pd-hold."""
    from wbc.sim.runner import run, write_results

    raw = tomllib.loads(Path(load_scenario("stand").source).read_text())
    raw.update(duration=0.2, name="stand-short")
    out = tmp_path_factory.mktemp("runs")
    return write_results(run(parse_scenario(raw, "stand-short"), "pd-hold"), out)


# -- a path that does not exist: one line, exit 2, on every command that takes one --------------
@pytest.mark.parametrize("args, needle", [
    (["sweep", "no-such-sweep.toml"], "no-such-sweep.toml"),
    (["plot", "no/such/run"], "no/such/run"),
    (["robot", "import", "no-such.urdf", "--config", "no-such.toml"], "no-such"),
    (["video", "no/such/run"], "no/such/run"),
    (["timing", "--render", "--run-dir", "no/such/run"], "no/such/run"),
])
def test_a_missing_path_is_one_line(args, needle, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    line = one_line_exit_2(_run_main(args), needle, "does not exist")
    assert "Usage:" not in line


# -- unknown keys: the allowed ones and the closest one ------------------------------------------
def test_unknown_scenario_key_says_did_you_mean(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(Path(load_scenario("stand").source).read_text().replace("duration =", "duratoin ="))
    with pytest.raises(WbcError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: duratoin: expected a known key (") and msg.endswith("did you mean 'duration'?")


def test_unknown_nested_and_controller_keys_say_did_you_mean():
    from wbc.scenario import overrides

    with pytest.raises(ConfigError, match=r"wall\.stifness: .*; did you mean 'stiffness'\?$"):
        overrides.load("stand", {"wall.stifness": 1.0})
    with pytest.raises(ConfigError, match=r"controllers\.rns\.k_dd: .*; did you mean 'k_d'\?$"):
        overrides.load("stand", {"controllers.rns.k_dd": 1.0})
    with pytest.raises(ConfigError) as info:              # nothing close: no guess
        overrides.load("stand", {"controllers.rns.zzzzzz": 1.0})
    assert "did you mean" not in str(info.value)


def test_unknown_sweep_and_import_config_keys_say_did_you_mean(tmp_path):
    from wbc.model.urdf_import import load_import_config
    from wbc.sweep.run import load_sweep

    sweep = tmp_path / "s.toml"
    sweep.write_text('name = "s"\nscenarios = ["stand"]\ncontrolers = ["rns"]\n')
    with pytest.raises(ConfigError, match=r"s\.toml: controlers: .*; did you mean 'controllers'\?$"):
        load_sweep(sweep)
    cfg = tmp_path / "import.toml"
    cfg.write_text('hnads = {}\n')
    with pytest.raises(ConfigError, match=r"import\.toml: hnads: .*; did you mean 'hands'\?$"):
        load_import_config(cfg)


def test_unknown_robot_description_key_says_did_you_mean(tmp_path):
    from wbc.model.description import load_description

    text = (ROOT / "models" / "hoap2.toml").read_text()
    assert "[postures." in text
    path = tmp_path / "robot.toml"
    path.write_text(text.replace("[postures.", "[posture."))
    with pytest.raises(ConfigError, match=r"robot\.toml: posture: expected a known key \(name, mjcf, .*\), "
                                          r"got 'unknown key'; did you mean 'postures'\?$"):
        load_description(path)


def test_shipped_scenarios_are_named_relative_to_the_project(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    line = one_line_exit_2(_run_main(["run", "stand", "-c", "pd-hold", "--set", "duratoin=1",
                                      "--out", str(tmp_path / "r")]))
    assert line.startswith("wbc: error: scenarios/stand.toml: duratoin: ")
    assert str(ROOT) not in line
    assert not (tmp_path / "r").exists()


# -- run folders ---------------------------------------------------------------------------------
def test_plot_of_a_scenario_folder_lists_its_run_folders(run_dir):
    scenario_dir = run_dir.parent
    line = one_line_exit_2(_run_main(["plot", str(scenario_dir)]), "a scenario folder, not a run folder")
    assert str(run_dir) in line and "summary.json" not in line


@pytest.mark.slow
def test_plot_with_a_bare_file_name_writes_into_the_run_folder(run_dir, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = _run_main(["plot", str(run_dir), "-o", "fig3.pdf"])
    assert res.exit_code == 0, res.output
    assert (run_dir / "fig3.pdf").read_bytes().startswith(b"%PDF-")
    assert not (tmp_path / "fig3.pdf").exists()
    res = _run_main(["plot", str(run_dir), "-o", "./here.svg"])    # a path with a folder: as given
    assert res.exit_code == 0, res.output
    assert (tmp_path / "here.svg").is_file() and not (run_dir / "here.svg").exists()


# -- controllers ---------------------------------------------------------------------------------
def test_a_broken_plugin_is_not_offered_as_available(tmp_path, monkeypatch):
    info = tmp_path / "wbc_broken_listing-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: wbc-broken-listing\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[wbc.controllers]\nbroken-listing = wbc_broken_listing:Nope\n")
    (tmp_path / "wbc_broken_listing.py").write_text("import no_such_module_for_listing\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(WbcError) as err:
        registry.create("rnss")
    msg = str(err.value)
    available, failed = msg.split("; failed to load: ")
    assert "broken-listing" not in available and "pd-hold" in available
    assert "broken-listing (ModuleNotFoundError: No module named 'no_such_module_for_listing')" in failed
    assert msg.endswith("did you mean 'rns'?")


class _NoConfigClass:
    name, version = "no-config-class", "1"

    def reset(self, context, tasks, config):
        self.nj = context.robot.nj

    def compute(self, state, t):
        import numpy as np

        return registry.Command(tau=np.zeros(self.nj))


def test_settings_of_a_plugin_without_config_class_are_flagged(capfd):
    from wbc.scenario import overrides

    registry.register("no-config-class", _NoConfigClass)
    try:
        overrides.load("stand", {"controllers.no-config-class.gain": 3.0})
        overrides.load("stand", {"controllers.no-config-class.gain": 3.0})     # said once per file
    finally:
        registry.unregister("no-config-class")
    lines = [ln for ln in capfd.readouterr().err.splitlines() if ln.strip()]
    assert lines == ["wbc: warning: scenarios/stand.toml: controllers.no-config-class.gain: not validated "
                     "('no-config-class' declares no config_class; its reset receives them as given)"]


# -- files of the project ------------------------------------------------------------------------
def test_peer_venv_is_ignored_and_tiny_sweep_comment_is_true():
    p = subprocess.run(["git", "-C", str(ROOT), "check-ignore", "-q", "venv-peers/bin/python"])
    assert p.returncode == 0
    text = (ROOT / "scenarios" / "sweeps" / "tiny.toml").read_text()
    raw = tomllib.loads(text)
    (key, values), = raw["grid"].items()
    comment = text.splitlines()[0]
    assert f"{len(values)} CoM gains ({key})" in comment and key == "tasks.com.kp"
    assert f"x {len(raw['controllers'])} controllers" in comment
    assert f"{raw['set']['duration']} s {raw['scenarios'][0]}" in comment


# -- compare -j N: the benchmark's pool, the numbers of -j 1 --------------------------------------
@pytest.mark.slow
def test_compare_in_a_pool_gives_the_numbers_of_one_process(tmp_path):
    import pandas as pd

    scenario = tmp_path / "stand-short.toml"
    scenario.write_text(Path(load_scenario("stand").source).read_text()
                        .replace("duration = 5.0", "duration = 0.2").replace('name = "stand"', 'name = "stand-short"'))
    tables, written = {}, {}
    for jobs in (1, 2):
        out = tmp_path / f"j{jobs}"
        res = _run_main(["compare", str(scenario), "-c", "pd-hold", "-c", "rns",
                         "--out", str(out), "--no-progress", "-j", str(jobs)])
        assert res.exit_code == 0, res.output
        tables[jobs] = pd.read_csv(out / "stand-short" / "compare.csv")
        written[jobs] = [ln for ln in res.stderr.splitlines() if ln.startswith("written: ")]
        assert written[jobs] == ["written: " + " ".join(str(out / "stand-short" / f) for f in (
            "compare.csv", "compare.md", "compare.png", "compare-log.png"))]
    a, b = tables[1], tables[2]
    assert list(a.columns) == list(b.columns) and list(a["controller"]) == ["pd-hold", "rns"]
    same = [c for c in a.columns if not c.startswith("time_")]        # wall-clock timings differ run to run
    pd.testing.assert_frame_equal(a[same], b[same], check_exact=True)
    assert list(b["status"]) == ["ok", "ok"]
