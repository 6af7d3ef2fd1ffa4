"""Where a run came from, without machine paths: the project's git commit (+ dirty flag) and
paths relative to the project.

A run's metadata must identify the code and the scenario so that another machine can
reproduce it, and must not leak the directory layout of the machine that made it: the
scenario source is written relative to the project root (the folder holding the ``wbc``
package), else relative to the working directory, else as its bare file name (the scenario
hash still identifies its content).
"""

from __future__ import annotations

import functools
import os
import subprocess
from pathlib import Path

import wbc

DEFAULT_OUT = Path("runs")          # run folders (git-ignored); curated outputs live in results/
CURATED = Path("results")


def project_root() -> Path:
    """The folder holding the ``wbc`` package (a checkout: it has a ``pyproject.toml``)."""
    return Path(wbc.__file__).resolve().parent.parent


def relative_path(path: str | Path) -> str:
    """``path`` as POSIX text relative to the project root, else to the working directory, else
    its file name: never an absolute machine path."""
    p = Path(path)
    if not p.is_absolute():
        return p.as_posix()
    p = p.resolve()
    for base in (project_root(), Path.cwd().resolve()):
        try:
            return p.relative_to(base).as_posix()
        except ValueError:
            continue
    return p.name


@functools.cache
def git_info() -> dict:
    """``{"git_commit": 40 hex digits or None, "git_dirty": bool or None}`` of the project
    checkout; None when it is not a git checkout (e.g. an installed wheel) or git is missing.
    Dirty means a tracked file differs from the commit (untracked files do not count)."""
    root = project_root()
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                                text=True, timeout=10, env=env)
        if commit.returncode != 0:
            return {"git_commit": None, "git_dirty": None}
        status = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=30, env=env)
    except (OSError, subprocess.SubprocessError):
        return {"git_commit": None, "git_dirty": None}
    dirty = bool(status.stdout.strip()) if status.returncode == 0 else None
    return {"git_commit": commit.stdout.strip(), "git_dirty": dirty}
