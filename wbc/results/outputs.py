"""Where results go: slug names, paths confined to the results folder, atomic writes with the
modes a user expects, and the clean-up of what a killed writer left behind.

Every writer of a results folder goes through this module:

- a name that becomes a folder (scenario, controller) is a *slug* (:func:`check_slug`);
- every output path is resolved and must lie inside the results folder (:func:`confine`);
- the results folder itself is checked before anything is simulated (:func:`check_output_dir`);
- files and folders are written beside their destination under a hidden temporary name that
  carries the writer's process id, then renamed (:func:`atomic_file`, :func:`atomic_dir`), with
  the modes ``0666 & ~umask`` / ``0777 & ~umask`` (``mkstemp``/``mkdtemp`` would give 0600/0700);
- the next command removes the temporary names of writers that are no longer alive
  (:func:`clean_leftovers`).
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from wbc.errors import ConfigError, WbcError

SLUG = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
SLUG_RULE = "a name of 1-64 letters, digits, '.', '_' or '-' starting with a letter or digit"
VARIANT = re.compile(SLUG.pattern + r"@[0-9a-f]{8}")   # a scenario with --set overrides (wbc.scenario.overrides.variant_name)
TMP_MARK = ".tmp"              # hidden temporary names: .<name>.<pid>.<random>.tmp
OLD_MARK = ".old."             # a folder being replaced: .<name>.old.<pid>
LEGACY_AGE = 600.0             # [s] temporary names without a pid are removed after this age


class OutputError(WbcError):
    """An output location is unusable (a file where a folder must be, unwritable, outside the results)."""


def check_slug(name: object, source: str, key: str) -> str:
    """``name`` if it is a slug (see ``SLUG_RULE``; never ``..``), else a one-line error."""
    if not isinstance(name, str) or not (SLUG.fullmatch(name) or VARIANT.fullmatch(name)) or ".." in name:
        raise ConfigError(source, key, SLUG_RULE, name)
    return name


def confine(root: Path | str, *parts: str) -> Path:
    """``root/parts…`` after checking that it resolves (symbolic links followed) inside ``root``."""
    root_r = Path(root).resolve()
    path = Path(root, *parts)
    resolved = path.resolve()
    if resolved != root_r and root_r not in resolved.parents:
        raise OutputError(f"{path}: refused, resolves to {resolved}, outside the results folder {root_r}")
    return path


def check_output_dir(path: Path | str, option: str = "--out") -> Path:
    """Refuse, before any run, a results folder that is a file, lies under a file or cannot be
    written; creates nothing."""
    path = Path(path)
    shown = str(path) if len(str(path)) <= 80 else str(path)[:77] + "..."
    try:
        probe = path
        while not probe.exists():
            if probe.parent == probe:
                break
            probe = probe.parent
    except OSError as exc:                          # e.g. ENAMETOOLONG
        raise OutputError(f"{option} {shown}: cannot be written ({exc.strerror})") from None
    if probe.exists() and not probe.is_dir():
        what = "is" if probe == path else f"lies under {probe}, which is"
        raise OutputError(f"{option} {path}: {what} a file; expected a folder (existing or to be created)")
    if probe.exists() and not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {path}: {probe} is not writable")
    _probe_write(path, probe, option, shown)
    return path


RUN_PATH_MARGIN = 255             # [bytes] room under --out for <scenario>/<controller>/<file>


def _probe_write(path: Path, existing: Path, option: str, shown: str) -> None:
    """Write failures found before simulating: the path must fit the file system's limits with
    room for the run folders under it, and a folder can really be made in ``existing`` (its
    nearest existing ancestor; ``os.access`` says yes on read-only mounts and /proc). Nothing
    is left behind."""
    try:
        name_max = os.pathconf(existing, "PC_NAME_MAX")
        path_max = os.pathconf(existing, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    full = os.fsencode(os.path.abspath(path))
    if any(len(part) > name_max for part in full.split(b"/")) or len(full) + RUN_PATH_MARGIN > path_max:
        raise OutputError(f"{option} {shown}: cannot be written (path of {len(full)} bytes, folder names of at "
                          f"most {name_max} and paths of at most {path_max - RUN_PATH_MARGIN} bytes)")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".wbc-probe-", dir=existing))
    except OSError as exc:
        raise OutputError(f"{option} {shown}: cannot be written ({existing}: {exc.strerror})") from None


def prepare_results(path: Path | str, option: str = "--out") -> Path:
    """What every command that writes run folders calls first: refuse an unusable results folder
    (:func:`check_output_dir`) and remove what killed writers left in it (:func:`clean_leftovers`)."""
    path = check_output_dir(path, option)
    clean_leftovers(path)
    return path


# -- modes -------------------------------------------------------------------------------------
def umask() -> int:
    """The process umask, read without changing it where Linux exposes it."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def file_mode() -> int:
    return 0o666 & ~umask()


def dir_mode() -> int:
    return 0o777 & ~umask()


# -- atomic writers ----------------------------------------------------------------------------
def _tmp_prefix(name: str) -> str:
    return f".{name}.{os.getpid()}."


@contextlib.contextmanager
def atomic_file(path: Path | str, mode: str = "w", encoding: str | None = "utf-8") -> Iterator:
    """Open a hidden temporary file beside ``path``; on success chmod it to the umask mode and
    ``os.replace`` it onto ``path`` (a reader never sees half a file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=_tmp_prefix(path.name), suffix=TMP_MARK)
    try:
        with os.fdopen(fd, mode, encoding=None if "b" in mode else encoding) as fh:
            yield fh
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text(path: Path | str, text: str) -> Path:
    """Write ``text`` atomically (see :func:`atomic_file`)."""
    with atomic_file(path) as fh:
        fh.write(text)
    return Path(path)


@contextlib.contextmanager
def atomic_dir(dest: Path | str) -> Iterator[Path]:
    """Yield an empty hidden folder beside ``dest``; on success swap it in with renames (a reader
    sees the old complete folder or the new one). Modes follow the umask."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=dest.parent, prefix=_tmp_prefix(dest.name), suffix=TMP_MARK))
    try:
        yield tmp
        os.chmod(tmp, dir_mode())
        for f in tmp.rglob("*"):
            os.chmod(f, dir_mode() if f.is_dir() else file_mode())
        old = None
        if dest.exists():
            old = dest.with_name(f".{dest.name}{OLD_MARK}{os.getpid()}")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(dest, old)
        os.replace(tmp, dest)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


# -- leftovers of killed writers -----------------------------------------------------------------
_TMP_NAME = re.compile(r"\.(.+)\.(\d+)\.(?:[^.]+\.)?tmp(?:\.[A-Za-z0-9]+)?")
_OLD_NAME = re.compile(r"\.(.+)\.old\.(\d+)")


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def leftover(path: Path) -> bool:
    """True for a temporary name whose writer is dead (or, without a pid, older than LEGACY_AGE)."""
    name = path.name
    for pattern in (_TMP_NAME, _OLD_NAME):
        m = pattern.fullmatch(name)
        if m:
            return not _alive(int(m.group(m.lastindex)))
    if name.startswith(".") and (name.endswith(TMP_MARK) or ".tmp." in name):
        try:
            return time.time() - path.lstat().st_mtime > LEGACY_AGE
        except OSError:
            return False
    return False


def clean_leftovers(root: Path | str, depth: int = 3) -> list[Path]:
    """Remove the leftovers (see :func:`leftover`) in ``root`` and ``depth`` levels below it;
    a folder ``.x.old.<pid>`` whose ``x`` vanished is restored instead. Returns what was removed."""
    root = Path(root)
    removed: list[Path] = []
    if not root.is_dir():
        return removed
    level = [root]
    for _ in range(depth + 1):
        nxt = []
        for folder in level:
            try:
                entries = list(os.scandir(folder))
            except OSError:
                continue
            for e in entries:
                p = Path(e.path)
                if leftover(p):
                    m = _OLD_NAME.fullmatch(p.name)
                    target = p.with_name(m.group(1)) if m else None
                    try:
                        if target is not None and not target.exists():
                            os.replace(p, target)       # killed between the two renames
                            continue
                        if e.is_dir(follow_symlinks=False):
                            shutil.rmtree(p)
                        else:
                            p.unlink()
                    except OSError:                     # a read-only folder: leave it, readers skip it
                        continue
                    removed.append(p)
                elif e.is_dir(follow_symlinks=False):     # incl. caches such as .report-cache
                    nxt.append(p)
        level = nxt
    return removed
