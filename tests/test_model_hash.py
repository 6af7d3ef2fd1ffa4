"""The robot hash covers every file the compiled MJCF is built from (includes, meshes,
textures), so an edit of any of them makes a cached result stale; an embedded robot carries
those files and its cache is checked before every use."""

from __future__ import annotations

import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from wbc.sweep.benchmark import run_key
from wbc.model import Robot
from wbc.model.description import load_description, models_dir
from wbc.model.model_files import model_files
from wbc.scenario import load_scenario, resolve_scenario_path

OPTION = '<option timestep="0.001" gravity="0 0 -9.81" integrator="Euler"/>'


def robot_with_include(tmp_path: Path, gravity: str = "-9.81") -> Path:
    """hoap2 whose <option> comes from an included file ``physics/option.xml``; returns the TOML."""
    xml = (models_dir() / "hoap2.xml").read_text()
    assert OPTION in xml
    (tmp_path / "physics").mkdir(exist_ok=True)
    (tmp_path / "physics" / "option.xml").write_text(
        f'<mujoco><option timestep="0.001" gravity="0 0 {gravity}" integrator="Euler"/></mujoco>\n')
    (tmp_path / "hoap2.xml").write_text(xml.replace(OPTION, '<include file="physics/option.xml"/>'))
    shutil.copy(models_dir() / "hoap2.toml", tmp_path / "hoap2.toml")
    return tmp_path / "hoap2.toml"


def scenario_on(tmp_path: Path, robot_toml: Path) -> Path:
    text = resolve_scenario_path("stand").read_text().replace('robot = "hoap2"', f'robot = "{robot_toml}"')
    path = tmp_path / "stand.toml"
    path.write_text(text)
    return path


def test_an_edited_include_changes_the_robot_hash_and_the_run_key(tmp_path):
    toml = robot_with_include(tmp_path)
    assert model_files(tmp_path / "hoap2.xml") == [(tmp_path / "physics" / "option.xml").resolve()]
    before = load_description(toml)
    key_before = run_key(load_scenario(scenario_on(tmp_path, toml)), "pd-hold")
    robot_with_include(tmp_path, gravity="-1.62")                     # the Moon: another plant
    after = load_description(toml)
    key_after = run_key(load_scenario(scenario_on(tmp_path, toml)), "pd-hold")
    assert before.hash != after.hash
    assert key_before["scenario_hash"] != key_after["scenario_hash"]
    assert Robot(after).mj_model.opt.gravity[2] == pytest.approx(-1.62)


def test_every_asset_the_compile_needs_is_found(tmp_path):
    """Meshes, height fields and textures, in the main file and in an included one, under the
    compiler's meshdir/texturedir: a file is in ``model_files`` exactly when MuJoCo's compile
    of the model needs it (removing it breaks the compile)."""
    import matplotlib.pyplot as plt

    (tmp_path / "parts").mkdir()
    xml = tmp_path / "m.xml"
    xml.write_text(
        '<mujoco><compiler meshdir="meshes" texturedir="tex"/><include file="parts/assets.xml"/>'
        '<asset><texture name="t" type="2d" file="skin.png"/>'
        '<hfield name="h" file="ground.png" size="1 1 1 0.1"/><mesh name="k" file="key.obj"/></asset>'
        '<worldbody><geom type="mesh" mesh="m"/><geom type="mesh" mesh="k"/></worldbody></mujoco>')
    (tmp_path / "parts" / "assets.xml").write_text('<mujoco><asset><mesh name="m" file="box.obj"/></asset></mujoco>')
    obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
    candidates = [tmp_path / f for f in ("meshes/box.obj", "meshes/key.obj", "tex/skin.png", "meshes/ground.png",
                                         "skin.png", "parts/key.obj")]      # the last two: decoys
    for p in candidates:
        p.parent.mkdir(parents=True, exist_ok=True)
        if p.suffix == ".obj":
            p.write_text(obj)
        else:
            plt.imsave(p, np.zeros((4, 4, 3)))
    mujoco.MjModel.from_xml_path(str(xml))
    found = set(model_files(xml))
    for p in candidates:
        p.rename(p.with_suffix(".away"))
        try:
            mujoco.MjModel.from_xml_path(str(xml))
            needed = False
        except ValueError:
            needed = True
        p.with_suffix(".away").rename(p)
        assert needed == (p.resolve() in found), p
    assert (tmp_path / "parts" / "assets.xml").resolve() in found
    assert len(found) == 5                       # 4 assets + the include


def test_shipped_robots_hash_as_before():
    """A robot that pulls in no file hashes as its TOML and MJCF alone (results stay current)."""
    from wbc.model.description import content_hash

    for name in ("hoap2", "talos", "g1"):
        d = load_description(name)
        assert model_files(d.mjcf) == []
        assert d.hash == content_hash(Path(d.source).read_bytes(), d.mjcf.read_bytes())


def test_embedded_robot_carries_its_files_and_its_cache_is_rechecked(tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)                 # gettempdir() re-reads TMPDIR
    (tmp_path / "robot").mkdir()
    d = load_description(robot_with_include(tmp_path / "robot", gravity="-1.62"))
    embedded = d.embedded()
    assert list(embedded["files"]) == ["physics/option.xml"]
    replay = load_description(embedded)
    assert replay.hash == d.hash and str(replay.mjcf).startswith(str(tmp_path / "tmp" / "wbc-robots"))
    assert Robot(replay).mj_model.opt.gravity[2] == pytest.approx(-1.62)
    cached = replay.mjcf.read_bytes()
    replay.mjcf.write_bytes(cached[: len(cached) // 2])            # a truncated cache (full disk, kill)
    (replay.mjcf.parent / "physics" / "option.xml").unlink()
    again = load_description(embedded)
    assert again.mjcf.read_bytes() == cached and again.hash == d.hash
    assert np.isclose(Robot(again).mj_model.opt.gravity[2], -1.62)


def test_a_truncated_cached_robot_is_rewritten_before_use(tmp_path, monkeypatch):
    """``<TMPDIR>/wbc-robots/<hash>/``: a cached file that no longer matches the embedded bytes
    (a truncated write, an edit) is rewritten before the robot is used."""
    import tempfile

    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(tempfile, "tempdir", None)
    embedded = load_description("hoap2").embedded()
    first = load_description(embedded)
    whole = first.mjcf.read_bytes()
    first.mjcf.write_bytes(whole[:1000])
    Path(first.source).write_text("name = 'x'\n")
    again = load_description(embedded)
    assert again.mjcf.read_bytes() == whole and again.name == "hoap2"
    assert Robot(again).nv == Robot(load_description("hoap2")).nv
