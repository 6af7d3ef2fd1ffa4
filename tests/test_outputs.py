"""Outputs: runs go to the git-ignored runs/, results/ changes only through `wbc curate`,
metadata names the git commit and no machine path."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from wbc.results.provenance import project_root, relative_path

ROOT = Path(__file__).resolve().parent.parent


def _git(*args, cwd=ROOT) -> str:
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True).stdout


def readme_first_command() -> list[str]:
    """The wbc command of the README's first set-up command (``pip install -e . && wbc ...``)."""
    block = re.search(r"```bash\n(.*?)\n```", (ROOT / "README.md").read_text(), re.S).group(1)
    first = block.strip().splitlines()[0]
    cmd = first.split("&&")[-1].split()
    assert first.split("&&")[0].split()[:3] == ["pip", "install", "-e"] and cmd[0] == "wbc", first
    return cmd[1:]


@pytest.fixture(scope="module")
def clone(tmp_path_factory):
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs a git checkout and the git binary")
    dest = tmp_path_factory.mktemp("clone") / "wbc"
    _git("clone", "--quiet", str(ROOT), str(dest))
    return dest


def run_in_clone(clone: Path, *args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "tests" / "clone_run.py"), str(clone), *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
def test_readme_first_command_leaves_a_clean_clone(clone):
    """The README's first command (its ``pip install -e .`` replaced by running the clone's own
    files with this interpreter) changes no tracked file and leaves no untracked one."""
    p = run_in_clone(clone, *readme_first_command())
    assert p.returncode == 0, p.stderr[-2000:]
    assert (clone / "runs" / "paper-wipe" / "rns" / "summary.json").is_file()      # it really ran, in runs/
    assert _git("status", "--porcelain", cwd=clone) == ""
    meta = json.loads((clone / "runs" / "paper-wipe" / "rns" / "metadata.json").read_text())
    assert meta["git_commit"] == _git("rev-parse", "HEAD", cwd=clone).strip() and meta["git_dirty"] is False
    assert meta["scenario_source"] == "scenarios/paper-wipe.toml"
    assert str(clone) not in json.dumps(meta)


def test_relative_paths_never_name_the_machine(tmp_path):
    assert relative_path(project_root() / "scenarios" / "stand.toml") == "scenarios/stand.toml"
    assert relative_path("my/rel.toml") == "my/rel.toml"
    outside = Path("/") / "nowhere-wbc" / "x.toml"
    assert relative_path(outside) == "x.toml"


def test_curate_copies_curated_files_and_deletes_nothing(tmp_path):
    from wbc.results.curate import curate

    src, dest = tmp_path / "runs", tmp_path / "results"
    run = src / "sc" / "rns"
    run.mkdir(parents=True)
    for name, text in (("summary.json", "{}"), ("metadata.json", "{}"), ("log.parquet", "x"), ("video.mp4", "x"),
                       ("fig3.svg", "<svg/>")):
        (run / name).write_text(text)
    (src / "sc" / "compare.csv").write_text("a\n")
    (src / "benchmark.csv").write_text("b\n")
    (dest / "sc" / "rns").mkdir(parents=True)
    (dest / "sc" / "rns" / "fig3.png").write_bytes(b"committed")          # not in the source: kept
    (dest / "other").mkdir()
    written = curate(src, dest)
    rel = sorted(p.relative_to(dest).as_posix() for p in written)
    assert rel == ["benchmark.csv", "sc/compare.csv", "sc/rns/fig3.svg", "sc/rns/metadata.json", "sc/rns/summary.json"]
    assert (dest / "sc" / "rns" / "fig3.png").read_bytes() == b"committed"
    assert not (dest / "sc" / "rns" / "log.parquet").exists() and not (dest / "sc" / "rns" / "video.mp4").exists()


def test_curated_tables_say_which_versions_made_them(tmp_path):
    """benchmark.md and compare.md in results/ end with the versions of the runs they list (read
    from their metadata.json); a version that differs between runs is listed with its run count."""
    import json

    from wbc.results.curate import curate

    src, dest = tmp_path / "runs", tmp_path / "results"
    versions = {"rns": ("4.1.0", "4.1.0", "2.4.6"), "qp": ("4.1.0", "4.1.0", "2.4.6"),
                "placo": ("4.1.0", "3.8.0", "2.4.6")}
    for ctrl, (mj, pin_, np_) in versions.items():
        (src / "sc" / ctrl).mkdir(parents=True)
        (src / "sc" / ctrl / "summary.json").write_text("{}")
        (src / "sc" / ctrl / "metadata.json").write_text(json.dumps({"mujoco": mj, "pinocchio": pin_, "numpy": np_}))
    (src / "sc" / "compare.csv").write_text("controller,scenario,status\nrns,sc,ok\nqp,sc,ok\n")
    (src / "sc" / "compare.md").write_text("| controller |\n|---|\n| rns |\n| qp |\n")
    rows = "".join(f"sc,{c},ok\n" for c in versions)
    (src / "benchmark.csv").write_text("scenario,controller,status\n" + rows)
    (src / "benchmark.md").write_text("| table |\n\nmade with mujoco 0.0 (an older line, replaced)\n")
    curate(src, dest, ["sc"])
    compare = (dest / "sc" / "compare.md").read_text()
    assert compare == "| controller |\n|---|\n| rns |\n| qp |\n\nmade with mujoco 4.1.0, pin 4.1.0, numpy 2.4.6\n"
    bench = (dest / "benchmark.md").read_text()
    assert bench == "| table |\n\nmade with mujoco 4.1.0, pin 4.1.0 (2 runs) / 3.8.0 (1 run), numpy 2.4.6\n"
    assert (dest / "benchmark.csv").read_text() == "scenario,controller,status\n" + rows       # CSV copied as is


def test_rerun_without_plot_redraws_instead_of_deleting_figures(tmp_path):
    from tests.conftest import short_variant
    from wbc.sim.runner import run, write_results

    result = run(short_variant("stand", 0.05), "pd-hold")
    dest = write_results(result, tmp_path)
    (dest / "fig3.svg").write_text("stale")
    write_results(result, tmp_path)
    assert (dest / "fig3.svg").read_text().lstrip().startswith("<?xml")        # redrawn from the new log
