"""Nothing is written outside the folder a command was given: robot names are slugs and existing
robot files are not overwritten without --force; curate stays inside --to and follows no
symbolic link; a curated folder is refused as --out by every command that writes run folders."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.test_robots import URDF_NO_EFFORT
from wbc.results.curate import curate
from wbc.results.outputs import CURATED_MARKER

REPO = Path(__file__).resolve().parents[1]
URDF = URDF_NO_EFFORT.replace('velocity="1"', 'velocity="1" effort="5"')


def wbc(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "wbc.cli", *args], capture_output=True, text=True, timeout=600,
                          cwd=cwd)


def one_error_line(res: subprocess.CompletedProcess) -> str:
    assert res.returncode == 2, (res.returncode, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("wbc: error: "), res.stderr
    return lines[0]


def urdf_and_config(tmp_path: Path, name: str | None = None) -> tuple[Path, Path]:
    urdf = tmp_path / "r.urdf"
    urdf.write_text(URDF)
    cfg = tmp_path / "cfg.toml"
    cfg.write_text((f'name = "{name}"\n' if name else "") + '[hands.h]\nbody = "base"\n[feet.f]\nbody = "foot"\n')
    return urdf, cfg


@pytest.mark.parametrize("where", ["--name", "config"])
def test_robot_import_name_cannot_leave_out(tmp_path, where):
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    urdf, cfg = urdf_and_config(tmp_path, "../../x" if where == "config" else None)
    extra = ["--name", "../../x"] if where == "--name" else []
    line = one_error_line(wbc("robot", "import", str(urdf), "--config", str(cfg), "--out", str(work), *extra))
    assert "../../x" in line and "name" in line.lower()
    assert not list(tmp_path.rglob("x.xml")) and not list(tmp_path.rglob("x.toml"))


def test_robot_import_refuses_to_overwrite_without_force(tmp_path):
    """A config named ``hoap2`` run where ``models/`` holds the shipped files (the default --out):
    refused, naming the file, the files unchanged; with --force they are replaced."""
    import shutil

    urdf, cfg = urdf_and_config(tmp_path, "hoap2")
    models = tmp_path / "models"
    models.mkdir()
    for f in ("hoap2.xml", "hoap2.toml"):
        shutil.copy(REPO / "models" / f, models / f)
    shipped = {p: p.read_bytes() for p in models.iterdir()}
    line = one_error_line(wbc("robot", "import", str(urdf), "--config", str(cfg), cwd=tmp_path))
    assert "models/hoap2.xml: exists; refused" in line and "--force" in line
    assert {p: p.read_bytes() for p in models.iterdir()} == shipped
    res = wbc("robot", "import", str(urdf), "--config", str(cfg), "--force", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert (models / "hoap2.xml").read_bytes() != shipped[models / "hoap2.xml"]
    assert 'name = "hoap2"' in (models / "hoap2.toml").read_text() and "<mujoco" in (models / "hoap2.xml").read_text()


def test_robot_import_follows_no_link_out_of_out(tmp_path):
    urdf, cfg = urdf_and_config(tmp_path, "r")
    out = tmp_path / "out"
    out.mkdir()
    (tmp_path / "elsewhere").mkdir()
    (out / "r.xml").symlink_to(tmp_path / "elsewhere" / "r.xml")
    line = one_error_line(wbc("robot", "import", str(urdf), "--config", str(cfg), "--out", str(out), "--force"))
    assert "outside" in line and not (tmp_path / "elsewhere" / "r.xml").exists()


def runs_folder(root: Path) -> Path:
    run = root / "stand" / "pd-hold"
    run.mkdir(parents=True)
    (run / "summary.json").write_text('{"status": "ok"}\n')
    (run / "metadata.json").write_text('{"wbc": "0"}\n')
    return root


def test_curate_names_are_slugs_and_links_are_not_followed(tmp_path):
    src = runs_folder(tmp_path / "runs")
    dest = tmp_path / "results"
    (tmp_path / "x" / "pd-hold").mkdir(parents=True)
    (tmp_path / "x" / "pd-hold" / "summary.json").write_text("{}")
    from wbc.errors import ConfigError

    with pytest.raises(ConfigError, match=r"SCENARIOS: expected a name"):
        curate(src, dest, ["../x"])
    secret = tmp_path / "secret.txt"
    secret.write_text("private")
    (src / "stand" / "pd-hold" / "fig3.png").symlink_to(secret)           # a link in the source
    (src / "stand" / "rns").symlink_to(tmp_path / "x" / "pd-hold")       # a linked run folder
    written = curate(src, dest, ["stand"])
    assert sorted(p.relative_to(dest).as_posix() for p in written) == [
        "stand/pd-hold/metadata.json", "stand/pd-hold/summary.json"]
    assert (dest / CURATED_MARKER).is_file() and not (dest / "stand" / "rns").exists()
    (dest / "stand" / "pd-hold" / "summary.json").unlink()
    (dest / "stand" / "pd-hold" / "summary.json").symlink_to(tmp_path / "victim.json")   # a link in --to
    from wbc.results.outputs import OutputError

    with pytest.raises(OutputError, match="outside"):
        curate(src, dest, ["stand"])
    assert not (tmp_path / "victim.json").exists()


@pytest.mark.slow
@pytest.mark.parametrize("command", ["run", "compare", "benchmark", "sweep"])
def test_a_curated_folder_is_refused_as_out(tmp_path, command):
    curated = tmp_path / "results"
    curated.mkdir()
    (curated / CURATED_MARKER).write_text("curated\n")
    (curated / "benchmark.csv").write_text("keep\n")
    args = {"run": ["run", "stand", "-c", "pd-hold"], "compare": ["compare", "stand", "-c", "pd-hold"],
            "benchmark": ["benchmark", "-s", "stand", "-c", "pd-hold"],
            "sweep": ["sweep", str(REPO / "scenarios" / "sweeps" / "tiny.toml")]}[command]
    for out in (curated, curated / "sub"):
        line = one_error_line(wbc(*args, "--out", str(out), "--no-progress"))
        assert f"{curated.resolve()} holds curated results" in line and "wbc curate" in line
    assert sorted(os.listdir(curated)) == [CURATED_MARKER, "benchmark.csv"]
    assert (curated / "benchmark.csv").read_text() == "keep\n"


def test_the_shipped_results_folder_is_marked_curated():
    assert (REPO / "results" / CURATED_MARKER).is_file()
