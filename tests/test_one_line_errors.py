"""Every bad input through the real entry point (``wbc.cli.main``) is one line on stderr naming
the file (and the key), exit status 2, no traceback: MJCF files MuJoCo rejects or that hold
non-finite values, oversized and too deeply nested files, bad URDF imports, an over-long
``--out``, an embedded robot with a path for a file name, and run folders with wrong values in
``scoreboard`` / ``plot`` / ``video``."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from wbc.model.description import models_dir
from wbc.scenario import resolve_scenario_path

STAND = resolve_scenario_path("stand").read_text().replace("duration = 5.0", "duration = 0.02")
HOAP2_XML = (models_dir() / "hoap2.xml").read_text()
HOAP2_TOML = (models_dir() / "hoap2.toml").read_text()


def run_main(args: list[str]):
    """``wbc.cli.main`` with ``args`` in-process: (exit status, stderr)."""
    import click

    from wbc.cli import main

    @click.command()
    def entry():
        import sys

        sys.argv = ["wbc", *args]
        main()
    res = CliRunner().invoke(entry, [])
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        raise res.exception                       # a traceback: the case fails with it
    return res.exit_code, res.stderr


def robot_scenario(tmp: Path, xml: str | None = HOAP2_XML, mjcf: str = "robot.xml") -> Path:
    """A scenario (stand, 0.02 s) on a copy of HOAP-2 whose MJCF is ``xml`` (written as ``mjcf``
    beside the description; ``xml = None``: the description names ``mjcf`` as it is)."""
    (tmp / "robot").mkdir(exist_ok=True)
    if xml is not None:
        (tmp / "robot" / mjcf).write_text(xml)
    (tmp / "robot" / "robot.toml").write_text(HOAP2_TOML.replace('mjcf = "hoap2.xml"', f'mjcf = "{mjcf}"'))
    path = tmp / "case.toml"
    path.write_text(STAND.replace('robot = "hoap2"', 'robot = "robot/robot.toml"'))
    return path


def xml_edit(old: str, new: str):
    assert old in HOAP2_XML, old
    return HOAP2_XML.replace(old, new, 1)


MESH_XML = xml_edit("<worldbody>", '<asset><mesh name="m" file="no-such-mesh.stl"/></asset><worldbody>')

# name -> (MJCF text or None with the mjcf name, what the line names besides the file)
MJCF_CASES = {
    "etc-passwd": (None, "/etc/passwd", "XML parse error"),
    "dev-null": (None, "/dev/null", "empty file"),
    "directory": (None, ".", "a directory"),
    "truncated": (HOAP2_XML[:3000], "robot.xml", "XML parse error"),
    "extension-plugin": (xml_edit("<worldbody>", '<extension><plugin plugin="mujoco.elasticity.cable"/>'
                                               "</extension><worldbody>"), "robot.xml", "plugin"),
    "missing-mesh": (MESH_XML, "robot.xml", "no-such-mesh.stl"),
    "mass-0": (xml_edit('mass="2.1793"', 'mass="0"'), "robot.xml", "mass"),
    "mass-negative": (xml_edit('mass="2.1793"', 'mass="-1"'), "robot.xml", "mass"),
    "mass-nan": (xml_edit('mass="2.1793"', 'mass="nan"'), "robot.xml", "mass"),
    "gravity-nan": (xml_edit('gravity="0 0 -9.81"', 'gravity="0 0 nan"'), "robot.xml", "option gravity"),
    "base-at-inf": (xml_edit('<body name="base" pos="0 0 0.2249">', '<body name="base" pos="0 0 inf">'),
                    "robot.xml", "body 'base' pos"),
    "gear-nan": (xml_edit('gear="1"', 'gear="nan"'), "robot.xml", "actuator 'r_hip_yaw' gear"),
    "ctrlrange-inf": (xml_edit('ctrlrange="-9 9"', 'ctrlrange="-inf inf"'), "robot.xml",
                      "actuator 'r_hip_yaw' ctrlrange"),
    "timestep-inf": (xml_edit('timestep="0.001"', 'timestep="inf"'), "robot.xml", "option timestep"),
    "geom-size-nan": (xml_edit('size="0.05 0.067 0.0675"', 'size="0.05 nan 0.0675"'), "robot.xml",
                      "chest_geom"),
    "mjcf-dev-zero": (None, "/dev/zero", "at most"),
}


def assert_one_line(status: int, err: str, *names: str, code: int = 2) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err, err
    assert status == code and len(lines) == 1, (status, err)
    for name in names:
        assert name in lines[0], (name, lines[0])


@pytest.mark.parametrize("case", sorted(MJCF_CASES))
def test_a_bad_mjcf_is_one_line(case, tmp_path, monkeypatch):
    """``wbc run`` on a robot whose MJCF MuJoCo rejects, or that compiles to non-finite values,
    stops before simulating: one line naming the MJCF file and the element/attribute, nothing
    written (MuJoCo's own warning and its MUJOCO_LOG.TXT included)."""
    xml, mjcf, what = MJCF_CASES[case]
    monkeypatch.chdir(tmp_path)
    sc = robot_scenario(tmp_path, xml, mjcf)
    out = tmp_path / "out"
    status, err = run_main(["run", str(sc), "-c", "pd-hold", "--out", str(out), "--no-progress"])
    named = str(tmp_path / "robot" / mjcf) if not mjcf.startswith("/") else mjcf
    assert_one_line(status, err, named.rstrip("/."), what)
    assert not out.exists() and not (tmp_path / "MUJOCO_LOG.TXT").exists()


def _deep_toml(tmp: Path) -> Path:
    path = tmp / "deep.toml"
    path.write_text(STAND + "\nx = " + "[" * 5000 + "]" * 5000 + "\n")
    return path


@pytest.mark.parametrize("case, make, named", [
    ("deep-toml", _deep_toml, "deep.toml"),
    ("dev-zero", lambda tmp: Path("/dev/zero"), "/dev/zero"),
])
def test_unreadable_scenario_files_are_one_line(case, make, named, tmp_path):
    status, err = run_main(["run", str(make(tmp_path)), "-c", "pd-hold", "--out", str(tmp_path / "o"),
                            "--no-progress"])
    assert_one_line(status, err, named)


# -- URDF import ------------------------------------------------------------------------------
URDF = """<robot name="r">
  <link name="base"><inertial><mass value="1"/><inertia ixx="IXX" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="foot"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry>GEOM</geometry></collision></link>
  <joint name="knee" type="JTYPE"><parent link="base"/><child link="foot"/><origin xyz="0 0 -0.1"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" velocity="1" effort="5"/></joint>
</robot>
"""
IMPORT_CFG = '[hands.h]\nbody = "base"\n[feet.f]\nbody = "foot"\n'


def _urdf(ixx="0.01", geom='<box size="0.1 0.1 0.02"/>', jtype="revolute") -> str:
    return URDF.replace("IXX", ixx).replace("GEOM", geom).replace("JTYPE", jtype)


# name -> (URDF text, import config text, the file the line names, what it names besides)
URDF_CASES = {
    "negative-inertia": (_urdf(ixx="-0.01"), IMPORT_CFG, "r.urdf", "inertia"),
    "floating-joint": (_urdf(jtype="floating"), IMPORT_CFG, "r.urdf", "joint knee"),
    "missing-mesh": (_urdf(geom='<mesh filename="nothere.stl"/>'), IMPORT_CFG, "r.urdf", "nothere.stl"),
    "limbs-a-number": (_urdf(), "limbs = 5\n" + IMPORT_CFG, "r.toml", "limbs"),
    "limb-of-no-joint": (_urdf(), IMPORT_CFG + "[limbs]\nleg = ['hip']\n", "r.toml", "limbs.leg"),
    "posture-a-string": (_urdf(), IMPORT_CFG + '[postures]\nhome = "bent"\n', "r.toml", "postures.home"),
    "angle-a-string": (_urdf(), IMPORT_CFG + '[postures.home]\nknee = "x"\n', "r.toml", "postures.home.knee"),
    "unknown-foot-key": (_urdf(), IMPORT_CFG + "limbs = 5\n", "r.toml", "feet.f.limbs"),
    "deep-config": (_urdf(), "x = " + "[" * 5000 + "]" * 5000 + "\n" + IMPORT_CFG, "r.toml", "<file>"),
}


@pytest.mark.parametrize("case", sorted(URDF_CASES))
def test_a_bad_urdf_import_is_one_line(case, tmp_path):
    """``wbc robot import`` of a URDF MuJoCo cannot compile, or with a config of wrong types, is
    one line naming the file and writes nothing (``limbs = 5`` was accepted and written)."""
    urdf, cfg, named, what = URDF_CASES[case]
    (tmp_path / "r.urdf").write_text(urdf)
    (tmp_path / "r.toml").write_text(cfg)
    out = tmp_path / "out"
    status, err = run_main(["robot", "import", str(tmp_path / "r.urdf"), "--config", str(tmp_path / "r.toml"),
                            "--out", str(out)])
    assert_one_line(status, err, str(tmp_path / named), what)
    assert not out.exists()


# -- output folders ---------------------------------------------------------------------------
@pytest.mark.parametrize("case", ["path-too-long", "name-too-long", "proc"])
def test_an_unwritable_out_is_one_line_before_simulating(case, tmp_path, monkeypatch):
    """``--out`` beyond PATH_MAX / NAME_MAX or on a file system that refuses folders is found by
    a probe before any run (no error row after a simulation), labelled as a write."""
    import wbc.sim.runner

    out = {"path-too-long": str(tmp_path / "/".join(["a" * 200] * 25)), "name-too-long": str(tmp_path / ("b" * 300)),
           "proc": "/proc/wbc-out"}[case]
    monkeypatch.setattr(wbc.sim.runner.Run, "execute", lambda *a, **k: pytest.fail("simulated before the check"))
    status, err = run_main(["run", str(_stand(tmp_path)), "-c", "pd-hold",
                            "--out", out, "--no-progress"])
    assert_one_line(status, err, "--out", "cannot be written")


def _stand(tmp: Path) -> Path:
    path = tmp / "stand-short.toml"
    path.write_text(STAND)
    return path


# -- run folders ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def good_run(tmp_path_factory) -> Path:
    from wbc.sim.runner import run, write_results
    from wbc.scenario import load_scenario

    root = tmp_path_factory.mktemp("good")
    return write_results(run(load_scenario(_stand(root)), "pd-hold"), root / "out")


def _json_edit(name: str, edit):
    def apply(run: Path) -> None:
        data = json.loads((run / name).read_text())
        edit(data)
        (run / name).write_text(json.dumps(data))
    return apply


def _log_edit(edit):
    def apply(run: Path) -> None:
        edit(pd.read_parquet(run / "log.parquet")).to_parquet(run / "log.parquet")
    return apply


def _all_nan(df: pd.DataFrame) -> pd.DataFrame:
    for c in df.columns:
        if c != "t":
            df[c] = np.nan
    return df


def _other_robot(data: dict) -> None:
    from wbc.model.description import load_description

    data["robot"] = load_description("g1").embedded()


# name -> (edit of the run folder, the file the line names, what it names, commands that refuse it)
FOLDER_CASES = {
    "status-5": (_json_edit("summary.json", lambda d: d.update(status=5)), "summary.json", "status",
                 ("scoreboard", "plot", "video")),
    "t_end-a-string": (_json_edit("summary.json", lambda d: d.update(t_end="soon")), "summary.json", "t_end",
                       ("scoreboard", "plot", "video")),
    "all-nan-log": (_log_edit(_all_nan), "log.parquet", "NaN", ("plot", "video")),
    "missing-columns": (_log_edit(lambda df: df[["t", "com_x"]]), "log.parquet", "lacks columns", ("plot",)),
    "mjcf_file-dotdot": (_json_edit("scenario.json", lambda d: d["robot"].update(mjcf_file="..")), "scenario.json",
                         "robot.mjcf_file", ("plot",)),
    "another-robots-scenario": (_json_edit("scenario.json", _other_robot), "scenario.json", "robot", ("plot",)),
}
FOLDER_PARAMS = [(case, cmd) for case, spec in sorted(FOLDER_CASES.items()) for cmd in spec[3]]


@pytest.mark.parametrize("case, command", FOLDER_PARAMS, ids=[f"{c}-{m}" for c, m in FOLDER_PARAMS])
def test_a_bad_run_folder_is_one_line(case, command, good_run, tmp_path):
    """A run folder with a mistyped summary, a log of NaN or without its columns, or an embedded
    robot that is not a file name / not the run's: ``plot`` and ``video`` stop with one line
    (exit 2); ``scoreboard`` names the folder it leaves out (exit 1)."""
    edit, named, what, _ = FOLDER_CASES[case]
    out = tmp_path / "out"
    shutil.copytree(good_run.parents[1], out)
    run = out / good_run.parent.name / good_run.name
    edit(run)
    if command == "video":
        if case == "all-nan-log":
            from tests.test_video import _gl_backend

            _gl_backend()
        args = ["video", str(run), "-o", str(tmp_path / "v.mp4"), "--size", "64x48"]
    else:
        args = {"scoreboard": ["scoreboard", "--out", str(out)], "plot": ["plot", str(run), "-o",
                                                                       str(tmp_path / "f.png")]}[command]
    status, err = run_main(args)
    assert_one_line(status, err, str(run / named), what, code=1 if command == "scoreboard" else 2)
    assert not (tmp_path / "f.png").exists() and not (tmp_path / "v.mp4").exists()


def test_an_embedded_robot_with_a_path_for_its_file_name_is_refused(good_run, tmp_path):
    """``mjcf_file = ".."`` would write the MJCF onto the cache folder's parent: refused by name."""
    from wbc.errors import RobotDescriptionError
    from wbc.model.description import load_description

    embedded = json.loads((good_run / "scenario.json").read_text())["robot"]
    for bad in ("..", ".", "", "sub/robot.xml", "/etc/robot.xml"):
        with pytest.raises(RobotDescriptionError, match="robot.mjcf_file"):
            load_description({**embedded, "mjcf_file": bad}, tmp_path / "scenario.json")
    assert load_description(embedded, tmp_path / "scenario.json").name == "hoap2"
