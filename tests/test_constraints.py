"""The constraints files pin every dependency exactly, agree with pyproject.toml, and are what the
README's test install and ``.ci/run`` use (the peers venv with its own file: placo pins pin 3.8.0)."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def pins(name: str) -> dict[str, str]:
    """Canonical package name -> exact version of a constraints file; any other line fails."""
    out = {}
    for line in (ROOT / name).read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        m = re.fullmatch(r"([A-Za-z0-9][A-Za-z0-9._-]*)==([0-9][0-9A-Za-z.+!-]*)", line.strip())
        assert m, f"{name}: not an exact pin: {line!r}"
        out[canonicalize_name(m.group(1))] = m.group(2)
    return out


def requirements(*extras: str) -> list[Requirement]:
    reqs = [Requirement(r) for r in PROJECT["dependencies"]]
    return reqs + [Requirement(r) for e in extras for r in PROJECT["optional-dependencies"][e]]


@pytest.mark.parametrize("name, extras", [("constraints.txt", ("dev",)), ("constraints-peers.txt", ("dev", "peers"))])
def test_every_dependency_is_pinned_within_pyproject(name, extras):
    pinned = pins(name)
    assert "wbc" not in pinned                                     # the project itself is installed -e
    for req in requirements(*extras):
        key = canonicalize_name(req.name)
        assert key in pinned, f"{name}: no pin for {req.name}"
        assert req.specifier.contains(pinned[key], prereleases=True), f"{name}: {key}=={pinned[key]} not in {req}"


def test_peers_constraints_keep_placo_s_pinocchio():
    assert pins("constraints-peers.txt")["pin"] == "3.8.0"
    assert pins("constraints.txt")["pin"] != "3.8.0"               # the main venv tests the newest 4.x


def test_readme_and_ci_install_with_the_constraints():
    readme, ci = (ROOT / "README.md").read_text(), (ROOT / ".ci" / "run").read_text()
    main = 'pip install -c constraints.txt -e ".[dev]"'
    peers = 'pip install -c constraints-peers.txt -e ".[dev,peers]"'
    assert f"{main} && python -m pytest" in readme and peers in readme
    installs = [line.strip() for line in ci.splitlines() if re.search(r"\bpip install\b(?! -q --upgrade pip)", line)]
    assert installs == [main, f".ci-venv-peers/bin/{peers}"], installs


def test_ci_runs_the_readme_s_test_command():
    """The README's test command (after the install) is the one CI runs in the main venv."""
    readme, ci = (ROOT / "README.md").read_text(), (ROOT / ".ci" / "run").read_text()
    args = re.search(r'-e "\.\[dev\]" && python -m pytest(.*)\n', readme).group(1).split()
    ci_args = re.search(r"^run_tests \.ci-pytest\.log python(.*?) \|\|", ci, re.MULTILINE).group(1).split()
    assert args == ci_args == ["-n", "auto"], (args, ci_args)
