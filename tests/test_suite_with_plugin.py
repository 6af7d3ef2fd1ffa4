"""A controller plugin installed beside the shipped ones (another distribution's entry point) does
not break this project's suite: collection succeeds, the gate asks rows only for the controllers of
this project's ``pyproject.toml``, and the per-controller tests run the shipped controllers only."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.conftest import shipped_controllers
from wbc.sweep import benchmark
from wbc import controller as registry

ROOT = Path(__file__).resolve().parents[1]
NAME = "sway-plugin"


def _install(site: Path) -> None:
    """A pd-hold subclass, its module and ``.dist-info/entry_points.txt`` in ``site`` (a folder for
    PYTHONPATH), as a separate distribution would install it."""
    parent = registry.load_factory("pd-hold")
    (site / "sway_plugin.py").write_text(textwrap.dedent(f'''
        from {parent.__module__} import {parent.__name__}


        class SwayPlugin({parent.__name__}):
            name, version = "{NAME}", "1"
        '''))
    info = site / "sway_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: sway-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[wbc.controllers]\n{NAME} = sway_plugin:SwayPlugin\n")


def _pytest(site: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-q", *args], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=600, check=False)


@pytest.mark.slow
def test_an_installed_plugin_needs_no_rows_and_is_not_tested(tmp_path, monkeypatch):
    """One pytest of the whole suite with the plugin installed: collection succeeds, the gate's
    row check passes, and no test is parametrized over the plugin (``-k`` would select it)."""
    _install(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert registry.plugin_status()[NAME] == "ok"                      # the plugin is installed
    assert NAME not in shipped_controllers()
    assert any(p.controller == NAME for p in benchmark.suite(["com-sway"]))    # and benchmarked
    proc = _pytest(tmp_path, "-rA", "tests", "-k", f"test_every_benchmark_pair_has_bounds or {NAME}")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    ran = [line for line in proc.stdout.splitlines() if line.startswith(("PASSED", "FAILED", "ERROR", "SKIPPED"))]
    assert ran == ["PASSED tests/test_thresholds.py::test_every_benchmark_pair_has_bounds"], ran
