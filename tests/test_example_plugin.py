"""examples/gravity-pd runs as its README says (installed by its entry point, and through
``wbc --plugin`` / ``WBC_PLUGINS``) and stands; docs/controller-api.md is what the generator prints."""

from __future__ import annotations

import json
import os
import runpy
import shlex
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pandas as pd
import pytest

from wbc.model import Robot

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "gravity-pd"
README = (EXAMPLE / "README.md").read_text()
INSTALLED_RUN = "wbc run examples/gravity-pd/stand-on-floor.toml -c gravity-pd"
PLUGIN_RUN = "wbc --plugin register_gravity_pd run stand-on-floor.toml -c gravity-pd"


def _wbc(command: str, cwd: Path, env: dict) -> subprocess.CompletedProcess:
    """``command`` (a README line starting with ``wbc``) with this venv's wbc."""
    args = shlex.split(command)
    assert args[0] == "wbc"
    exe = Path(sys.executable).with_name("wbc")
    head = [str(exe)] if exe.exists() else [sys.executable, "-m", "wbc.cli"]
    return subprocess.run(head + args[1:], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


def _install(site: Path) -> None:
    """What ``pip install -e examples/gravity-pd`` leaves: a dist-info with the pyproject's entry
    points (read from the example's own pyproject.toml) and the example folder on the path."""
    project = tomllib.loads((EXAMPLE / "pyproject.toml").read_text())["project"]
    info = site / f"{project['name'].replace('-', '_')}-{project['version']}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n")
    eps = project["entry-points"]["wbc.controllers"]
    (info / "entry_points.txt").write_text("[wbc.controllers]\n" + "".join(f"{k} = {v}\n" for k, v in eps.items()))


def _assert_stands(run_dir: Path) -> None:
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["status"] == "ok", summary.get("reason")
    assert summary["t_end"] == pytest.approx(2.0)
    assert summary["com_err_max"] < 1e-3                    # the CoM stays within 1 mm
    assert summary["dq_absmax_final"] < 0.02                # and the joints are at rest at the end
    log = pd.read_parquet(run_dir / "log.parquet")
    weight = Robot("hoap2").mass * 9.81
    assert log["diag.support_force_z"].to_numpy() == pytest.approx(weight, rel=1e-9)   # the feet carry m g


@pytest.mark.slow
def test_the_installed_example_stands_as_documented(tmp_path):
    assert "pip install -e examples/gravity-pd\n" + INSTALLED_RUN + "\n" in README
    site = tmp_path / "site"
    _install(site)
    (tmp_path / "examples").symlink_to(ROOT / "examples")    # the README's paths, runs/ in tmp
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(EXAMPLE), os.environ.get("PYTHONPATH", "")])}
    env.pop("WBC_PLUGINS", None)
    listed = _wbc("wbc list", tmp_path, env)
    assert listed.returncode == 0 and any(ln.split()[:2] == ["gravity-pd", "ok"] for ln in listed.stdout.splitlines())
    proc = _wbc(INSTALLED_RUN, tmp_path, env)
    assert proc.returncode == 0, proc.stderr
    _assert_stands(tmp_path / "runs" / "stand-on-floor" / "gravity-pd")


@pytest.mark.slow
def test_the_example_runs_through_plugin_option_and_environment(tmp_path):
    assert "From this folder:\n\n```bash\n" + PLUGIN_RUN + "\n```" in README
    folder = tmp_path / "gravity-pd"
    shutil.copytree(EXAMPLE, folder, ignore=shutil.ignore_patterns("__pycache__", "runs"))
    env = {k: v for k, v in os.environ.items() if k != "WBC_PLUGINS"}
    proc = _wbc(PLUGIN_RUN, folder, env)
    assert proc.returncode == 0, proc.stderr
    _assert_stands(folder / "runs" / "stand-on-floor" / "gravity-pd")
    listed = _wbc("wbc list", folder, {**env, "WBC_PLUGINS": "register_gravity_pd"})
    assert any(ln.split()[:2] == ["gravity-pd", "ok"] for ln in listed.stdout.splitlines()), listed.stdout
    assert not any(ln.split()[:1] == ["gravity-pd"] for ln in _wbc("wbc list", folder, env).stdout.splitlines())
    bad = _wbc("wbc --plugin no_such_plugin_module list", folder, env)
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == [
        "wbc: error: WBC_PLUGINS module 'no_such_plugin_module' failed to import: "
        "ModuleNotFoundError: No module named 'no_such_plugin_module'"]


def test_a_module_named_in_wbc_plugins_registers_before_the_registry_is_read(tmp_path, monkeypatch):
    from wbc import controller as registry

    (tmp_path / "wbc_env_plugin_probe.py").write_text(
        "from wbc.controllers.pd_hold import PDHoldController\nfrom wbc.controller import register\n"
        "register('env-probe', PDHoldController)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("WBC_PLUGINS", "wbc_env_plugin_probe")
    try:
        assert "env-probe" in registry.available()
        assert registry.create("env-probe").name == "pd-hold"
    finally:
        registry.unregister("env-probe")


def test_the_controller_api_page_is_up_to_date():
    generator = runpy.run_path(str(ROOT / "docs" / "controller_api.py"))
    text = generator["page"]()
    assert (ROOT / "docs" / "controller-api.md").read_text() == text, \
        "docs/controller-api.md is stale: run python docs/controller_api.py"
    for needle in ("`theta`: Joint angles θ (nj) [rad].", "`dtheta`: Joint velocities", "`g` (computed on first use",
                   "wbc.model.statics.static_foot_split(state, J_F", "| `torque_limits` | `np.ndarray` |",
                   "### `wbc.tasks.PostureTask` (kind `posture`)", "`stacked(self, which) -> 'Stack'`"):
        assert needle in text, needle
