"""Bad input and faults: one line naming the file and the key (exit status 2), nothing accepted
that is wrong, nothing written outside the results folder, a failing controller is a row.

Scenario cases start from the shipped ``stand`` text cut to 0.05 s and change one line.
"""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from wbc import controller as registry
from wbc.results import outputs
from wbc.results import store as results_io
from wbc.controller import Command
from wbc.errors import ConfigError, WbcError
from wbc.scenario import load_scenario, resolve_scenario_path

STAND = resolve_scenario_path("stand").read_text().replace("duration = 5.0", "duration = 0.05")


def scenario_file(tmp_path: Path, text: str = STAND, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def load_error(tmp_path: Path, old: str, new: str, text: str = STAND) -> str:
    assert old in text, old
    path = scenario_file(tmp_path, text.replace(old, new, 1))
    with pytest.raises(WbcError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg, msg
    return msg


def _run_main(args: list[str]):
    """Invoke ``wbc.cli.main`` (the real entry point: errors → one line, exit 2) in-process."""
    import click

    from wbc.cli import main

    runner = CliRunner()

    @click.command(context_settings={"ignore_unknown_options": True, "allow_extra_args": True})
    def entry():
        import sys

        sys.argv = ["wbc", *args]
        main()
    return runner.invoke(entry, [])


def one_line_exit_2(res, *needles: str) -> str:
    assert res.exit_code == 2, (res.exit_code, res.output)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("wbc: error: "), res.stderr
    assert "Traceback" not in res.output
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


# -- 1. names become folders: slugs, and every output stays inside the results folder ----------
@pytest.mark.parametrize("name", ["../../escaped", "/tmp/abs-name", "", "a/b", "..", ".hidden"])
def test_scenario_name_is_a_slug(tmp_path, name):
    msg = load_error(tmp_path, 'name = "stand"', f"name = {json.dumps(name)}")
    assert ": name: expected a name of 1-64 letters" in msg


def test_cli_refuses_an_escaping_name_and_writes_nothing(tmp_path):
    path = scenario_file(tmp_path / "in", STAND.replace('name = "stand"', 'name = "../../escaped"'))
    before = set(tmp_path.rglob("*"))
    res = _run_main(["run", str(path), "-c", "pd-hold", "--out", str(tmp_path / "out" / "r"), "--no-progress"])
    one_line_exit_2(res, str(path), "name")
    assert set(tmp_path.rglob("*")) == before


def test_every_writer_is_confined(tmp_path):
    from wbc.sim.runner import write_results, run

    with pytest.raises(outputs.OutputError, match="outside the results folder"):
        outputs.confine(tmp_path / "r", "..", "x")
    (tmp_path / "r").mkdir()
    os.symlink(tmp_path, tmp_path / "r" / "link")           # a link that leaves the folder
    with pytest.raises(outputs.OutputError):
        outputs.confine(tmp_path / "r", "link", "pd-hold")
    result = run(load_scenario(scenario_file(tmp_path)), "pd-hold")
    with pytest.raises(ConfigError, match="controller: name"):
        registry.register("../pd-hold", object)
    result.controller = "../pd-hold"                           # e.g. a hostile entry-point name
    with pytest.raises(ConfigError, match="controller: name"):
        write_results(result, tmp_path / "r")


# -- 2 and 14. duration bounded, a whole number of dt ---------------------------------------------
@pytest.mark.parametrize("value, needle", [("1e7", "<= 600"), ("1e300", "<= 600"),
                                           ("0.0155", "whole number of dt"),
                                           ("599.0", "logged control steps")])
def test_duration_is_bounded_and_whole(tmp_path, value, needle):
    text = STAND.replace("dt = 0.001", "dt = 0.01") if value == "0.0155" else STAND
    msg = load_error(tmp_path, "duration = 0.05", f"duration = {value}", text)
    assert ": duration: " in msg and needle in msg, msg


@pytest.mark.parametrize("dt", ["5e-324", "1e-300"])
def test_tiny_dt_is_refused_not_an_overflow(tmp_path, dt):
    msg = load_error(tmp_path, "dt = 0.001", f"dt = {dt}")
    assert ": duration: expected at most 200000 logged control steps" in msg and len(msg) < 300


def test_duration_refused_names_the_neighbours(tmp_path):
    text = STAND.replace("dt = 0.001", "dt = 0.01")
    msg = load_error(tmp_path, "duration = 0.05", "duration = 0.0155", text)
    assert "0.01 or 0.02" in msg


# -- 3. a failing controller is a row; the others run; the table is written ---------------------
class _Broken:
    version = "1"

    def __init__(self, name, where):
        self.name, self.where = name, where

    def reset(self, context, tasks, config):
        if self.where == "reset":
            raise RuntimeError("reset exploded")
        self.nj = context.robot.nj

    def compute(self, state, t):
        if self.where == "shape":
            return Command(tau=np.zeros(self.nj - 1))
        if self.where == "diag":
            return Command(tau=np.zeros(self.nj), diagnostics={"mode": "text"})
        if self.where == "none":
            return None
        raise RuntimeError("compute exploded")


@pytest.fixture
def broken_plugins():
    names = {f"broken-{w}": w for w in ("reset", "shape", "diag", "none", "compute")}
    for n, w in names.items():
        registry.register(n, lambda n=n, w=w: _Broken(n, w))
    yield list(names)
    for n in names:
        registry.unregister(n)


def test_compare_goes_on_past_failing_controllers(tmp_path, broken_plugins):
    path = scenario_file(tmp_path)
    out = tmp_path / "r"
    args = ["compare", str(path), "--out", str(out), "--no-plot", "--no-progress"]
    for n in [*broken_plugins, "pd-hold"]:
        args += ["-c", n]
    res = _run_main(args)
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out / "stand" / "compare.csv")
    status = dict(zip(table["controller"], table["status"]))
    assert status["pd-hold"] == "ok"
    assert status["broken-reset"] == "error"
    for n in ("broken-shape", "broken-diag", "broken-none", "broken-compute"):
        assert status[n] == "controller_error", (n, status)
    reasons = {ln.split(":", 1)[0]: ln for ln in res.stderr.splitlines()}
    assert "torque of shape (19,), expected (20,)" in reasons["broken-shape"]
    assert "diagnostic 'mode' is not numeric" in reasons["broken-diag"]
    assert "error: start: RuntimeError: reset exploded" in reasons["broken-reset"]
    assert "expected a wbc.controller.Command" in reasons["broken-none"]
    assert (out / "stand" / "pd-hold" / "summary.json").exists()


def test_run_goes_on_past_a_failing_reset(tmp_path, broken_plugins):
    res = _run_main(["run", str(scenario_file(tmp_path)), "-c", "broken-reset", "-c", "pd-hold",
                     "--out", str(tmp_path / "r"), "--no-progress"])
    assert res.exit_code == 1, res.output                    # not every run ok, none crashed
    # the scoreboard (a row per run, in whichever layout fits the width): controller, then status
    words = [ln.replace(" (ref)", "").split() for ln in res.stdout.splitlines()]
    status = {w[i]: w[i + 1] for w in words for i in range(len(w) - 1) if w[i] in ("pd-hold", "broken-reset")}
    assert status.get("pd-hold") == "ok" and status.get("broken-reset") == "error", res.stdout


# -- 4. one reader of run folders -------------------------------------------------------------------
@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    from wbc.sim.runner import run, write_results

    root = tmp_path_factory.mktemp("good")
    sc = load_scenario(scenario_file(root))
    return write_results(run(sc, "pd-hold"), root / "results")


CORRUPTIONS = {
    "empty folder": lambda d: [p.unlink() for p in d.iterdir()],
    "zero-length log": lambda d: (d / "log.parquet").write_bytes(b""),
    "truncated log": lambda d: (d / "log.parquet").write_bytes((d / "log.parquet").read_bytes()[:300]),
    "garbage summary": lambda d: (d / "summary.json").write_text("{not json"),
    "list summary": lambda d: (d / "summary.json").write_text("[1, 2]"),
    "binary summary": lambda d: (d / "summary.json").write_bytes(b"\xff\xfe\x00\x81"),
    "garbage metadata": lambda d: (d / "metadata.json").write_text("nan nan"),
    "list metadata": lambda d: (d / "metadata.json").write_text("[]"),
    "empty metadata": lambda d: (d / "metadata.json").write_text(""),
}
FILE_OF = {"empty folder": "summary.json", "zero-length log": "log.parquet", "truncated log": "log.parquet",
           "garbage summary": "summary.json", "list summary": "summary.json", "binary summary": "summary.json",
           "garbage metadata": "metadata.json", "list metadata": "metadata.json", "empty metadata": "metadata.json"}


@pytest.mark.parametrize("case", list(CORRUPTIONS))
def test_corrupt_run_folder_is_one_line_naming_the_file(tmp_path, good_run, case):
    import shutil

    d = tmp_path / "stand" / "pd-hold"
    shutil.copytree(good_run, d)
    CORRUPTIONS[case](d)
    with pytest.raises(results_io.ResultsError) as info:
        results_io.read_run(d)
    assert str(d / FILE_OF[case]) in str(info.value) and "\n" not in str(info.value)
    for args in (["plot", str(d)], ["video", str(d)]):
        one_line_exit_2(_run_main(args), str(d / FILE_OF[case]))


def test_report_lists_corrupt_folders(tmp_path, good_run):
    import shutil

    from wbc.results.runs import scan

    for case, corrupt in CORRUPTIONS.items():
        d = tmp_path / "stand" / case.replace(" ", "-")
        shutil.copytree(good_run, d)
        corrupt(d)
    entries, problems = scan(tmp_path)
    text = "\n".join(problems)
    for case in CORRUPTIONS:
        if "summary" in case or case == "empty folder" or "metadata" in case:
            assert str(tmp_path / "stand" / case.replace(" ", "-") / FILE_OF[case]) in text, case


# -- 5. robot description postures ------------------------------------------------------------------
def robot_variant(tmp_path: Path, old: str, new: str) -> Path:
    from wbc.model.description import models_dir

    text = (models_dir() / "hoap2.toml").read_text()
    assert old in text
    text = text.replace(old, new, 1).replace('mjcf = "hoap2.xml"', f'mjcf = "{models_dir() / "hoap2.xml"}"')
    path = tmp_path / "robot.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("old, new, key", [
    ("r_knee = 0.6981", 'r_knee = "bent"', "postures.home.r_knee"),
    ("r_knee = 0.6981", "r_kneee = 0.6981", "postures.home.r_kneee"),
    ("r_knee = 0.6981", "r_knee = nan", "postures.home.r_knee"),
])
def test_posture_values_are_typed(tmp_path, old, new, key):
    robot = robot_variant(tmp_path, old, new)
    path = scenario_file(tmp_path, STAND.replace('robot = "hoap2"', f'robot = "{robot}"'))
    with pytest.raises(WbcError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert f": {key}: " in msg and "\n" not in msg and (str(robot) in msg or str(path) in msg), msg


# -- 6. controller settings: typed, ranged, checked at load -----------------------------------------
@pytest.mark.parametrize("table, key, allowed", [
    ("[controllers.pd-hold]\nkp = nan", "controllers.pd-hold.kp", "a finite number >= 0"),
    ("[controllers.pd-hold]\nkp = -100.0", "controllers.pd-hold.kp", "a finite number >= 0"),
    ("[controllers.rns]\nk_d = nan", "controllers.rns.k_d", "a finite number >= 0"),
    ("[controllers.rns]\nk_d = inf", "controllers.rns.k_d", "a finite number >= 0"),
    ("[controllers.qp]\nlevels = 3", "controllers.qp.levels", "one of 1, 2"),
    ("[controllers.qp]\nmax_iter = 100.0", "controllers.qp.max_iter", "an integer >= 1"),
    ("[controllers.qp]\neps_abs = 0.0", "controllers.qp.eps_abs", "a finite number > 0"),
    ("[controllers.rns-ns]\nfriction_faces = 2", "controllers.rns-ns.friction_faces", "an integer >= 3"),
    ("[controllers.osc]\nmomentum = 1", "controllers.osc.momentum", "true or false"),
    ("[controllers.osc]\nrcond = 1e-8\nnoise = 1", "controllers.osc.noise", "a known key"),
])
def test_controller_settings_checked_at_load(tmp_path, table, key, allowed):
    path = scenario_file(tmp_path, STAND + "\n" + table + "\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: {key}: expected {allowed}"), msg
    one_line_exit_2(_run_main(["run", str(path), "-c", "pd-hold", "--out", str(tmp_path / "r")]), key)
    assert not (tmp_path / "r").exists()


def test_every_shipped_setting_has_a_rule():
    from dataclasses import fields

    from wbc.controller import SETTING

    for name in ("pd-hold", "rns", "rns-ns", "osc", "qp"):
        cls = registry.config_class(name)
        assert cls is not None, name
        for f in fields(cls):
            assert SETTING in f.metadata, (name, f.name)


# -- 7 and 8. posture inside the limits, MuJoCo solver values, pushes inside the run -----------------
def test_initial_posture_inside_the_joint_limits(tmp_path):
    msg = load_error(tmp_path, 'posture = "home"', 'posture = "home"\njoints = { r_knee = 3.0 }')
    assert "initial.joints.r_knee: expected an angle inside the joint limits" in msg and "3.0" in msg


@pytest.mark.parametrize("line, key", [
    ("weld_solimp = [5.0, -3.0, -1.0, 7.0, -2.0]", "feet.weld_solimp"),
    ("weld_solimp = [0.9, 0.95, 0.001, 1.0, 2.0]", "feet.weld_solimp"),
    ("weld_solref = [0.0, 0.0]", "feet.weld_solref"),
    ("weld_solref = [0.02, -1.0]", "feet.weld_solref"),
    ("weld_solref = [0.0005, 1.0]", "feet.weld_solref"),
])
def test_mujoco_solver_values_are_range_checked(tmp_path, line, key):
    msg = load_error(tmp_path, 'mode = "weld"', f'mode = "weld"\n{line}')
    assert f": {key}: expected " in msg


def test_direct_solref_is_accepted(tmp_path):
    path = scenario_file(tmp_path, STAND.replace('mode = "weld"', 'mode = "weld"\nweld_solref = [-1e5, -500.0]'))
    assert load_scenario(path).feet.weld_solref == (-1e5, -500.0)


def test_push_inside_the_run(tmp_path):
    push = '\n[[disturbances.pushes]]\nbody = "base"\nstart = 0.2\nduration = 0.1\nforce = [10.0, 0.0, 0.0]\n'
    path = scenario_file(tmp_path, STAND + push)
    with pytest.raises(WbcError, match=r"disturbances\.pushes\[0\]\.start: expected a push ending by"):
        load_scenario(path)


# -- 9. outputs checked before a run starts --------------------------------------------------------
def test_results_naming_a_file_is_refused_before_simulating(tmp_path, monkeypatch):
    from wbc.sim import runner
    def never(*a, **k):
        raise AssertionError("simulated although the output is unusable")
    monkeypatch.setattr(runner.Run, "execute", never)
    target = tmp_path / "file"
    target.write_text("keep me")
    path = scenario_file(tmp_path)
    for cmd in (["run", str(path), "-c", "pd-hold"], ["compare", str(path), "-c", "pd-hold"],
                ["benchmark", "-s", str(path), "-c", "pd-hold"]):
        one_line_exit_2(_run_main([*cmd, "--out", str(target)]), str(target), "is a file")
        one_line_exit_2(_run_main([*cmd, "--out", str(target / "sub")]), "lies under")
    assert target.read_text() == "keep me"


# -- 11. strict JSON, no sentinels ------------------------------------------------------------------
def _strict_load(text: str):
    def refuse(c):
        raise ValueError(f"bare {c}")
    return json.loads(text, parse_constant=refuse)


def test_results_are_strict_json(good_run):
    summary = _strict_load((good_run / "summary.json").read_text())
    _strict_load((good_run / "metadata.json").read_text())
    _strict_load((good_run / "scenario.json").read_text())
    assert summary["undefined"], "a 0.05 s run has undefined (post-task) metrics"
    for key in summary["undefined"]:
        assert summary[key] is None
    assert summary["sole_unloaded_frac"] == 0.0 and summary["cop_margin_min"] > 0


def test_unloaded_sole_has_no_cop_and_no_friction_ratio():
    from wbc.tasks.contact_wrench import foot_support

    half = np.array([0.05, 0.03])
    margin, ratio = foot_support(np.zeros(6), np.eye(3), half)
    assert math.isnan(margin) and math.isnan(ratio)
    margin, ratio = foot_support(np.array([1.0, 0.0, -5.0, 0, 0, 0]), np.eye(3), half)   # pulled
    assert math.isnan(margin) and math.isnan(ratio)
    margin, ratio = foot_support(np.array([1.0, 0.0, 10.0, 0.0, 0.1, 0.0]), np.eye(3), half)
    assert margin == pytest.approx(0.03) and ratio == pytest.approx(0.1)


def test_summary_json_nulls_and_flags():
    text = results_io.summary_json({"a": float("nan"), "b": 1.0, "c": np.float64(np.inf), "d": [np.nan]})
    data = _strict_load(text)
    assert data == {"a": None, "b": 1.0, "c": None, "d": [None], "undefined": ["a", "c", "d[0]"]}


# -- 12 and 13. leftovers of killed writers are cleaned; modes follow the umask -----------------------
def test_leftovers_of_dead_writers_are_cleaned(tmp_path):
    root = tmp_path / "r"
    sc = root / "stand"
    sc.mkdir(parents=True)
    dead = 2**22 + 12345                                     # above pid_max: no such process
    stale = [sc / f".pd-hold.{dead}.abcd1234.tmp", root / f".benchmark.csv.{dead}.x1y2z3.tmp",
             sc / f".pd-hold.old.{dead}"]
    stale[0].mkdir()
    (stale[0] / "log.parquet").write_bytes(b"PAR1 truncated")
    stale[1].write_text("half")
    stale[2].mkdir()
    (sc / "pd-hold").mkdir()
    live = sc / f".rns.{os.getpid()}.abcd1234.tmp"            # a writer still at work: kept
    live.mkdir()
    removed = outputs.clean_leftovers(root)
    assert sorted(removed) == sorted(stale)
    assert live.exists() and (sc / "pd-hold").exists()
    restore = sc / f".osc.old.{dead}"                          # killed between the two renames
    restore.mkdir()
    outputs.clean_leftovers(root)
    assert (sc / "osc").is_dir() and not restore.exists()


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_modes_follow_the_umask(tmp_path, mask):
    from wbc.sim.runner import RunResult, write_results

    old = os.umask(mask)
    try:
        result = RunResult("stand", "pd-hold", "ok", 0.0, "", pd.DataFrame({"t": [0.0]}), {"status": "ok"}, {})
        dest = write_results(result, tmp_path)
        outputs.write_text(tmp_path / "benchmark.csv", "a\n")
    finally:
        os.umask(old)
    assert stat.S_IMODE(dest.stat().st_mode) == 0o777 & ~mask
    for f in (dest / "log.parquet", dest / "summary.json", tmp_path / "benchmark.csv"):
        assert stat.S_IMODE(f.stat().st_mode) == 0o666 & ~mask, f
