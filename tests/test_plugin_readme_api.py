"""A controller plugin written only against the README's API, installed by an entry point of its own
(a tmp package: module + ``.dist-info/entry_points.txt`` on PYTHONPATH), runs in ``wbc compare``."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from wbc.model import Robot
from wbc.scenario import load_scenario

# Only what README.md documents: name, version, reset(context, tasks, config) with
# context.robot / context.torque_limits (ControllerContext), compute(state, t) ->
# wbc.controller.Command(tau, diagnostics); state.M / state.g (RobotState),
# tasks.stacked("contact").J and tasks["posture"].acc_ref (TaskSet). A real controller:
# contact-consistent gravity compensation (base rows of g = Uᵀτ + J_Fᵀλ give λ) plus the posture
# task's joint PD, clipped to the plant's torque limits.
PLUGIN = '''
import numpy as np
from wbc.controller import Command


class ReadmeController:
    name = "readme-gravity"
    version = "1"

    def reset(self, context, tasks, config):
        if config:
            raise ValueError(f"unknown keys {sorted(config)}")
        self.tasks, self.tau_max = tasks, context.torque_limits
        assert len(self.tau_max) == context.robot.nj

    def compute(self, state, t):
        J = self.tasks.stacked("contact").J
        lam = np.linalg.lstsq(J[:, :6].T, state.g[:6], rcond=None)[0]
        tau = state.g[6:] - J[:, 6:].T @ lam + state.M[6:, 6:] @ self.tasks["posture"].acc_ref
        tau = np.clip(tau, -self.tau_max, self.tau_max)
        return Command(tau=tau, diagnostics={"foot_normal_sum": float(lam[2] + lam[8])})
'''


@pytest.mark.slow
def test_readme_api_plugin_runs_in_compare(tmp_path):
    pkg = tmp_path / "site"
    pkg.mkdir()
    (pkg / "readme_plugin.py").write_text(textwrap.dedent(PLUGIN))
    info = pkg / "readme_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: readme-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[wbc.controllers]\nreadme-gravity = readme_plugin:ReadmeController\n")
    scenario = tmp_path / "stand-short.toml"
    text = Path(load_scenario("stand").source).read_text().replace("duration = 5.0", "duration = 0.5")
    assert "duration = 0.5" in text
    scenario.write_text(text.replace('name = "stand"', 'name = "stand-short"'))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(pkg), os.environ.get("PYTHONPATH", "")]))
    out = tmp_path / "results"
    proc = subprocess.run([sys.executable, "-m", "wbc.cli", "compare", str(scenario), "-c", "readme-gravity",
                           "-c", "pd-hold", "--out", str(out), "--no-progress", "--no-plot"],
                          env=env, capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    rows = {r["controller"]: r for r in csv.DictReader((out / "stand-short" / "compare.csv").open())}
    assert set(rows) == {"readme-gravity", "pd-hold"}
    assert rows["readme-gravity"]["status"] == "ok"
    assert float(rows["readme-gravity"]["com_err_max"]) < 1e-3     # it stands: CoM within 1 mm
    log = pd.read_parquet(out / "stand-short" / "readme-gravity" / "log.parquet")
    weight = Robot("hoap2").mass * 9.81                              # the feet carry the robot
    assert log["diag.foot_normal_sum"].to_numpy() == pytest.approx(weight, rel=1e-2)
