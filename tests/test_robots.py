"""Robots by description file: URDF import, robots given by path, one-line errors, saturation."""

from __future__ import annotations

import json
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from wbc.cli.main import cli
from wbc.errors import RobotDescriptionError, ScenarioError
from wbc.model import Robot
from wbc.model.description import load_description, models_dir
from wbc.cli.robot import import_urdf
from wbc.model.urdf_import import example_robot_data_dir, load_import_config, provenance
from wbc.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]
ERD = example_robot_data_dir()
SHIPPED_URDF = {"talos": "talos_data/robots/talos_reduced_box.urdf", "g1": "g1_description/urdf/g1_29dof_rev_1_0.urdf"}


@pytest.mark.skipif(ERD is None, reason="example-robot-data is not installed (pip install -e '.[dev]')")
@pytest.mark.parametrize("name", sorted(SHIPPED_URDF))
def test_import_reproduces_committed_files(name, tmp_path):
    """`wbc robot import` of the installed package's URDF writes exactly the committed files."""
    urdf = ERD / SHIPPED_URDF[name]
    cfg = load_import_config(REPO / "models" / "import" / f"{name}.toml")
    xml, toml = import_urdf(urdf, cfg, tmp_path, header=provenance(urdf))
    assert xml.read_text() == (models_dir() / f"{name}.xml").read_text()
    assert toml.read_text() == (models_dir() / f"{name}.toml").read_text()
    assert "<mesh" not in xml.read_text() and 'type="mesh"' not in xml.read_text()   # primitives only


@pytest.mark.parametrize("name, nj, mass", [("talos", 32, 90.272182), ("g1", 29, 33.341143)])
def test_shipped_robot_models(name, nj, mass):
    """Free joint + one motor per joint with the URDF effort limit; soles flat on the floor."""
    from wbc.model.actuators import torque_limits

    robot = Robot(name)
    assert robot.nj == nj and robot.nv == nj + 6
    assert robot.mass == pytest.approx(mass, rel=1e-6)
    limits = torque_limits(robot)
    assert np.all(np.isfinite(limits)) and np.all(limits > 0)
    q = robot.configuration(robot.description.postures["wall-reach"])
    s = robot.update(q, np.zeros(robot.nv))
    np.testing.assert_allclose(s.foot_pos[:, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(s.foot_rot, np.broadcast_to(np.eye(3), s.foot_rot.shape), atol=1e-9)
    # wall-reach: the right hand is ahead of the CoM, at least a sixth of the CoM height
    assert s.hand_pos[0, 0] - s.com[0] > s.com[2] / 6


URDF_NO_EFFORT = """<robot name="r">
  <link name="base"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="foot"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.1 0.1 0.02"/></geometry></collision></link>
  <joint name="knee" type="revolute"><parent link="base"/><child link="foot"/><origin xyz="0 0 -0.1"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" velocity="1"/></joint>
</robot>
"""


def test_urdf_without_effort_limit_is_one_line(tmp_path):
    urdf = tmp_path / "r.urdf"
    urdf.write_text(URDF_NO_EFFORT)
    cfg = tmp_path / "r.toml"
    cfg.write_text('[hands.h]\nbody = "base"\n[feet.f]\nbody = "foot"\n')
    res = CliRunner().invoke(cli, ["robot", "import", str(urdf), "--config", str(cfg), "--out", str(tmp_path / "m")],
                             standalone_mode=False)          # not --out tmp_path: r.toml is the config itself
    assert isinstance(res.exception, RobotDescriptionError)
    msg = str(res.exception)
    assert "\n" not in msg and "knee" in msg and "effort" in msg and str(urdf) in msg
    with_effort = URDF_NO_EFFORT.replace('velocity="1"', 'velocity="1" effort="5"')
    urdf.write_text(with_effort)
    xml, _ = import_urdf(urdf, load_import_config(cfg), tmp_path / "out")
    r = Robot(tmp_path / "out" / "r.toml")
    assert r.joint_names == ("knee",)
    from wbc.model.actuators import torque_limits

    assert torque_limits(r)[0] == 5.0


# -- descriptions with other names and places ------------------------------------------------
def _copy_robot(dest: Path, name: str = "giant", xml_edit=None, toml_edit=None) -> Path:
    """A renamed copy of HOAP-2's description in ``dest`` (optionally edited)."""
    dest.mkdir(parents=True, exist_ok=True)
    xml = (models_dir() / "hoap2.xml").read_text()
    toml = (models_dir() / "hoap2.toml").read_text().replace('name = "hoap2"', f'name = "{name}"')
    toml = toml.replace('mjcf = "hoap2.xml"', f'mjcf = "{name}.xml"')
    (dest / f"{name}.xml").write_text(xml_edit(xml) if xml_edit else xml)
    (dest / f"{name}.toml").write_text(toml_edit(toml) if toml_edit else toml)
    return dest / f"{name}.toml"


def test_site_named_like_its_body(tmp_path):
    path = _copy_robot(tmp_path, xml_edit=lambda x: x.replace('site name="r_hand"', 'site name="r_hand_link"'),
                       toml_edit=lambda t: t.replace('site = "r_hand"', 'site = "r_hand_link"'))
    robot = Robot(path)
    import pinocchio as pin

    fid = robot.hand_fids[0]
    assert robot.model.frames[fid].type == pin.FrameType.OP_FRAME
    hoap = Robot("hoap2")
    q = hoap.configuration(hoap.description.postures["home"])
    np.testing.assert_allclose(robot.update(q, np.zeros(robot.nv)).hand_pos, hoap.update(q, np.zeros(hoap.nv)).hand_pos)


def test_missing_site_and_body_as_site_are_one_line(tmp_path):
    path = _copy_robot(tmp_path, toml_edit=lambda t: t.replace('site = "r_hand"', 'site = "nope"'))
    with pytest.raises(RobotDescriptionError, match=r"hands\.right_hand\.site: expected a site of the MJCF, got 'nope'"):
        Robot(path)
    path = _copy_robot(tmp_path, toml_edit=lambda t: t.replace('site = "r_hand"', 'site = "r_hand_link"'))
    with pytest.raises(RobotDescriptionError, match="is a body frame, not a site") as exc:
        Robot(path)
    assert "\n" not in str(exc.value)


def test_multi_joint_body_is_refused_by_name(tmp_path):
    """A second joint in r_shank (a Pinocchio composite joint) is refused, naming the body."""
    def edit(x):
        i = x.index('<joint name="r_knee"')
        return x[:i] + '<joint name="extra_hinge" axis="1 0 0" range="-1 1"/>' + x[i:]
    path = _copy_robot(tmp_path, xml_edit=edit)
    with pytest.raises(RobotDescriptionError, match="body 'r_shank' has several joints") as exc:
        Robot(path)
    assert "\n" not in str(exc.value)


def test_relative_robot_path_from_another_working_directory(tmp_path, monkeypatch):
    """robot = "../robots/giant.toml" resolves from the scenario's folder, not the cwd."""
    _copy_robot(tmp_path / "robots")
    raw = (Path(load_scenario("stand").source)).read_text().replace('robot = "hoap2"', 'robot = "../robots/giant.toml"')
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "s.toml").write_text(raw)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    sc = load_scenario(tmp_path / "scenarios" / "s.toml")
    assert sc.robot.name == "giant"
    assert sc.robot.mjcf.resolve() == (tmp_path / "robots" / "giant.xml").resolve()
    (tmp_path / "scenarios" / "s.toml").write_text(raw.replace("../robots/giant.toml", "giant.toml"))
    with pytest.raises(ScenarioError, match="robot"):
        load_scenario(tmp_path / "scenarios" / "s.toml")


def _short(path: Path, robot: str, duration: float = 0.05) -> Path:
    """The stand scenario, ``duration`` long, named wipe-giant, on ``robot``."""
    text = Path(load_scenario("stand").source).read_text().replace('robot = "hoap2"', f'robot = "{robot}"')
    path.write_text(text.replace("duration = 5.0", f"duration = {duration}").replace('name = "stand"',
                                                                                    'name = "wipe-giant"'))
    return path


@pytest.mark.slow
def test_commands_on_a_robot_given_by_path(tmp_path, monkeypatch):
    """run --plot, compare, plot, report on a renamed copy of a robot; the run folders stand
    alone afterwards (the robot's files deleted, plots still work)."""
    robot_dir = tmp_path / "robot"
    _copy_robot(robot_dir)
    sc = _short(tmp_path / "wipe.toml", "robot/giant.toml")
    monkeypatch.chdir(tmp_path / "robot")                  # not the scenario's folder
    out = tmp_path / "results"
    r = CliRunner()
    res = r.invoke(cli, ["run", str(sc), "-c", "rns", "--plot", "--out", str(out), "--no-progress"])
    assert res.exit_code == 0, res.output
    run_dir = out / "wipe-giant" / "rns"
    assert (run_dir / "fig3.png").stat().st_size > 0
    meta = json.loads((run_dir / "metadata.json").read_text())
    embedded = json.loads((run_dir / "scenario.json").read_text())["robot"]
    assert meta["robot"] == "giant" and meta["robot_hash"] == embedded["hash"] == load_description(
        robot_dir / "giant.toml").hash
    res = r.invoke(cli, ["compare", str(sc), "-c", "rns", "-c", "pd-hold", "--out", str(out), "--no-progress"])
    assert res.exit_code == 0, res.output
    assert "error" not in res.output and (out / "wipe-giant" / "compare.png").exists()
    shutil.rmtree(robot_dir)                                 # nothing below may look the robot up
    (run_dir / "fig3.png").unlink()
    res = r.invoke(cli, ["plot", str(run_dir)])
    assert res.exit_code == 0, res.output
    assert (run_dir / "fig3.png").exists()
    res = r.invoke(cli, ["report", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "compare plot failed" not in res.output


@pytest.mark.slow
def test_commanded_torque_beyond_the_plant_is_flagged(tmp_path):
    """A run that reaches its end while the controller asks for more than the motors give is
    'saturated', not 'ok' (metrics from the per-joint plant limits)."""
    from wbc.sim.runner import run
    from wbc.scenario import parse_scenario

    raw = tomllib.loads(Path(load_scenario("stand").source).read_text())
    raw["duration"], raw["torque_limit"] = 0.02, 0.05
    res = run(parse_scenario(raw, "stand-weak"), "pd-hold")
    assert res.status == "saturated" and "limits" in res.reason
    assert res.summary["tau_sat_frac"] > 0.5 and res.summary["tau_over_limit_max"] > 1.0
    raw["torque_limit"] = 9.0
    res = run(parse_scenario(raw, "stand-ok"), "pd-hold")
    assert res.status == "ok" and res.summary["tau_sat_frac"] == 0.0
    assert res.summary["tau_over_limit_max"] == pytest.approx(res.summary["tau_peak"] / 9.0)


def test_joint_damping_in_the_mjcf_is_refused(tmp_path):
    """Damping acts in MuJoCo only: the controller's model would be wrong, so it is refused."""
    path = _copy_robot(tmp_path, xml_edit=lambda x: x.replace('<joint name="r_knee"', '<joint damping="0.1" name="r_knee"'))
    with pytest.raises(RobotDescriptionError, match=r"joint r_knee: expected stiffness, damping.*'damping': 0\.1") as exc:
        Robot(path)
    assert "\n" not in str(exc.value)


@pytest.mark.slow
def test_a_plot_failure_is_reported_as_one(tmp_path, monkeypatch):
    """compare: a failing overlay plot is a plot failure (exit 1, one line), not a controller error."""
    import wbc.report.plots

    def broken(*args, **kwargs):
        raise ValueError("no canvas")
    monkeypatch.setattr(wbc.report.plots, "plot_compare", broken)
    sc = _short(tmp_path / "wipe.toml", "hoap2", duration=0.01)
    res = CliRunner().invoke(cli, ["compare", str(sc), "-c", "pd-hold", "--out", str(tmp_path / "r"),
                                   "--no-progress"])
    assert res.exit_code == 1
    assert "wbc: plot failed:" in res.output and "no canvas" in res.output
    assert "pd-hold: ok ->" in res.output                     # the run itself stands


def test_import_check_refuses_a_disagreement(tmp_path):
    """A site in nested jointless bodies is misplaced by Pinocchio's MJCF reader (measured): the
    import's agreement check names it (and the importer puts sites on the moving body instead)."""
    from wbc.model.urdf_import import check_agreement

    inertial = '<inertial pos="0 0 0" mass="0.01" diaginertia="1e-5 1e-5 1e-5"/>'
    nest = (f'<body name="fix1" pos="0 0 -0.051" quat="0.707107 0 0 -0.707107">{inertial}'
            f'<body name="fix2" pos="0 0 -0.0127" quat="0.707107 0 0 0.707107">{inertial}'
            f'<body name="fix3" pos="0 0 -0.0287">{inertial}<site name="tip" pos="0 0 -0.08"/></body></body></body>')

    def edit(x):
        j = x.index("/>", x.index('<site name="r_hand"')) + 2
        return x[:j] + nest + x[j:]
    _copy_robot(tmp_path, xml_edit=edit)
    with pytest.raises(RobotDescriptionError, match=r"site tip: expected the same frame in Pinocchio and MuJoCo, "
                                                    r"got '[0-9.e-]+ m apart'") as exc:
        check_agreement(tmp_path / "giant.xml")
    assert "\n" not in str(exc.value)
    check_agreement(models_dir() / "hoap2.xml")              # the shipped model agrees


def test_list_shows_robots_and_timing_picks_the_robot():
    res = CliRunner().invoke(cli, ["list"])
    assert res.exit_code == 0
    robots = res.output.split("robots:")[1]
    for name in ("hoap2", "talos", "g1"):
        assert f"  {name} " in robots
    from wbc.cli.bench import default_scenario, with_robot

    assert default_scenario("talos") == "paper-wipe-talos" and default_scenario(None) == "paper-wipe"
    sc = with_robot(load_scenario("stand"), "g1")
    assert sc.robot.name == "g1" and sc.name == "stand"
    assert with_robot(sc, str(models_dir() / "talos.toml")).robot.name == "talos"


def test_an_edited_mjcf_is_read_again(tmp_path):
    """The scenario checks body names against the robot's MJCF: after the MJCF is edited (a body
    renamed), a scenario naming the new body loads and one naming the old body is refused."""
    toml = _copy_robot(tmp_path / "robots")
    raw = Path(load_scenario("push-recovery").source).read_text()
    raw = raw.replace('robot = "hoap2"', f'robot = "{toml.as_posix()}"')
    assert 'body = "base"' in raw
    (tmp_path / "s.toml").write_text(raw)
    assert load_scenario(tmp_path / "s.toml").disturbances.pushes[0].body == "base"
    xml = toml.with_suffix(".xml")
    xml.write_text(xml.read_text().replace('<body name="r_shank"', '<body name="r_shin"'))
    (tmp_path / "s.toml").write_text(raw.replace('body = "base"', 'body = "r_shin"'))
    assert load_scenario(tmp_path / "s.toml").disturbances.pushes[0].body == "r_shin"
    (tmp_path / "s.toml").write_text(raw.replace('body = "base"', 'body = "r_shank"'))
    with pytest.raises(ScenarioError, match="r_shank"):
        load_scenario(tmp_path / "s.toml")
