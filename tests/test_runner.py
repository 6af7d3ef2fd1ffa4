"""Runner, results folder, registry/plugins, failure recording, determinism, CLI errors."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pandas as pd
import pytest

from tests.conftest import scenario_variant, short_variant
from tests.summary_reference import pair_scenario
from wbc import controller as registry
from wbc.controller import Command
from wbc.errors import ConfigError, ControllerNotFoundError, PluginLoadError
from wbc.sim.recorder import TIMING_COLUMNS
from wbc.sim.runner import read_results, run, write_results


@pytest.fixture(scope="module")
def stand_pd():
    return run("stand", "pd-hold")


def test_stand_pd_hold_holds(stand_pd):
    r = stand_pd
    assert r.status == "ok" and r.t_end == pytest.approx(5.0)
    assert len(r.log) == 5001
    assert abs(r.log["base_z"].iloc[-1] - r.log["base_z"].iloc[0]) < 1e-3
    assert r.summary["foot_drift_max"] < 1e-4
    # the welds carry the weight: vertical foot forces sum to m g
    fz = r.log["right_foot.wrench_fz"] + r.log["left_foot.wrench_fz"]
    assert fz.iloc[-1] == pytest.approx(6.33997 * 9.81, rel=1e-3)


def test_paper_wipe_pd_hold_run_written(tmp_path):
    """paper-wipe compressed to 1 s (its force profile 0 -> 3 N -> 0 within 0.75 s), written."""
    r = run(pair_scenario("paper-wipe", "pd-hold", 1.0, {}), "pd-hold")
    assert r.status == "ok" and r.t_end == pytest.approx(1.0)
    dest = write_results(r, tmp_path)
    assert sorted(p.name for p in dest.iterdir()) == ["log.parquet", "metadata.json", "scenario.json",
                                                        "summary.json"]
    log, summary, meta = read_results(dest)
    assert len(log) == 1001 and log["t"].iloc[-1] == pytest.approx(1.0)
    assert summary["status"] == "ok" and meta["scenario_hash"] == r.metadata["scenario_hash"]
    assert meta["controller"] == "pd-hold" and "mujoco" in meta and "pinocchio" in meta
    # pd-hold does not push: the measured wall force stays far below the 3 N reference
    assert log["right_hand.force_x"].max() < 1.0 and log["right_hand.force_des_x"].max() == pytest.approx(3.0)
    assert not list(tmp_path.rglob(".wbc-tmp-*"))                 # atomic: no temporary name left


def test_rewrite_is_atomic_swap(tmp_path, stand_pd):
    first = write_results(stand_pd, tmp_path)
    second = write_results(stand_pd, tmp_path)
    assert first == second and (second / "log.parquet").exists()
    assert [p.name for p in second.parent.iterdir()] == ["pd-hold"]


def test_runs_are_deterministic():
    sc = short_variant("paper-wipe", 0.5)
    a, b = run(sc, "rns").log, run(sc, "rns").log
    cols = [c for c in a.columns if c not in TIMING_COLUMNS]
    pd.testing.assert_frame_equal(a[cols], b[cols], check_exact=True)


class _NaNController:
    name, version = "nan", "1"

    def reset(self, context, tasks, config):
        self.nj = context.robot.nj

    def compute(self, state, t):
        return Command(tau=np.full(self.nj, np.nan) if t >= 0.1 else np.zeros(self.nj))


class _RaisingController(_NaNController):
    name = "raises"

    def compute(self, state, t):
        if t >= 0.05:
            raise np.linalg.LinAlgError("singular matrix")
        return Command(tau=np.zeros(self.nj))


@pytest.mark.parametrize("factory, status, t_fail", [(_NaNController, "diverged", 0.1),
                                                     (_RaisingController, "controller_error", 0.05)])
def test_failures_are_recorded_not_raised(factory, status, t_fail):
    registry.register(factory.name, factory)
    try:
        r = run(short_variant("stand", 1.0), factory.name)
    finally:
        registry.unregister(factory.name)
    assert r.status == status and r.t_end == pytest.approx(t_fail)
    assert r.reason and r.summary["status"] == status
    if status == "controller_error":
        assert "singular matrix" in r.reason


def test_fall_is_detected():
    """Feet in contact and zero torque: the robot collapses and the run says so."""
    registry.register("limp", lambda: _LimpController())
    try:
        r = run(scenario_variant("stand", lambda raw: raw["feet"].update(mode="contact")), "limp")
    finally:
        registry.unregister("limp")
    assert r.status == "fell" and 0 < r.t_end < 5.0


class _LimpController(_NaNController):
    name = "limp"

    def compute(self, state, t):
        return Command(tau=np.zeros(self.nj))


# -- registry and plugins ----------------------------------------------------------------------
def _make_plugin(root, dist, module, body, entry):
    (root / f"{module}.py").write_text(textwrap.dedent(body))
    info = root / f"{dist}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[wbc.controllers]\n{entry}\n")


def test_entry_point_plugin_runs_and_broken_plugin_is_named(tmp_path, monkeypatch):
    _make_plugin(tmp_path, "wbc_test_plugin", "wbc_test_plugin", """
        from wbc.controllers.pd_hold import PDHoldController

        class Zero(PDHoldController):
            name, version = "test-zero", "7"
            def reset(self, context, tasks, config):
                super().reset(context, tasks, config)
                self.diagnostics_layout = {**self.diagnostics_layout, "marker": 0}   # one more diagnostic
            def compute(self, state, t):
                cmd = super().compute(state, t)
                cmd.diagnostics["marker"] = 42.0
                return cmd
        """, "test-zero = wbc_test_plugin:Zero")
    _make_plugin(tmp_path, "wbc_broken_plugin", "wbc_broken_plugin", "import no_such_module_xyz\n",
                 "test-broken = wbc_broken_plugin:Nope")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert {"test-zero", "test-broken", "pd-hold"} <= set(registry.available())
    r = run(short_variant("stand", 0.2), "test-zero")
    assert r.status == "ok" and r.metadata["controller_version"] == "7", r.reason
    assert (r.log["diag.marker"] == 42.0).all()
    with pytest.raises(PluginLoadError, match=r"test-broken.*ModuleNotFoundError.*no_such_module_xyz"):
        registry.create("test-broken")
    assert registry.create("pd-hold").name == "pd-hold"          # the others still load
    status = registry.plugin_status()
    assert status["pd-hold"] == "ok" and "no_such_module_xyz" in status["test-broken"]


def test_unknown_controller_lists_available():
    with pytest.raises(ControllerNotFoundError, match=r"unknown controller 'nope'.*pd-hold.*rns"):
        registry.create("nope")


def test_controller_config_unknown_key_is_an_error():
    """Checked when the scenario loads (not at reset), naming the file and controllers.<name>.<key>."""
    with pytest.raises(ConfigError, match=r"stand-variant: controllers\.rns\.k_dd: expected a known key"):
        scenario_variant("stand", lambda raw: raw.setdefault("controllers", {}).update({"rns": {"k_dd": 1.0}}))


# -- CLI -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("args, needle", [
    (["run", "no-such-scenario", "-c", "pd-hold"], "scenario: name: expected one of"),
    (["run", "stand", "-c", "no-such-controller"], "unknown controller 'no-such-controller'"),
    (["plot", "/no/such/dir"], "does not exist"),
])
def test_cli_errors_are_one_line(args, needle):
    p = subprocess.run([sys.executable, "-m", "wbc.cli", *args], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert needle in p.stderr and "Traceback" not in p.stderr
    assert len([ln for ln in p.stderr.strip().splitlines() if ln.strip()]) <= 3   # click adds usage lines


def test_cli_bad_scenario_file_is_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nduration = "long"\ndt = 0.001\n')
    p = subprocess.run([sys.executable, "-m", "wbc.cli", "run", str(bad), "-c", "pd-hold"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip() == f"wbc: error: {bad}: duration: expected a finite number, got 'long'"


@pytest.mark.slow
def test_cli_run_writes_summary(tmp_path):
    p = subprocess.run([sys.executable, "-m", "wbc.cli", "run", "stand", "-c", "pd-hold", "--no-progress",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    line = next(ln for ln in p.stdout.splitlines() if "pd-hold" in ln)   # the scoreboard row of the run
    assert " ok " in line and "stand" in p.stdout
    assert json.loads((tmp_path / "stand" / "pd-hold" / "summary.json").read_text())["status"] == "ok"


def test_contact_mode_foot_wrenches_carry_the_weight():
    """Feet in frictional floor contact: the measured sole wrenches (from MuJoCo's contact rows)
    carry m g once the robot has settled, and the weld-free feet do not fall over."""
    sc = scenario_variant("stand", lambda raw: (raw.update(duration=1.0), raw["feet"].update(mode="contact")))
    r = run(sc, "pd-hold")
    assert r.status == "ok"
    fz = (r.log["right_foot.wrench_fz"] + r.log["left_foot.wrench_fz"]).iloc[-100:]
    assert fz.mean() == pytest.approx(6.33997 * 9.81, rel=1e-3)
