"""Where results go: slug names, paths confined to the results folder, atomic writes with the
modes a user expects, and the clean-up of what a killed writer left behind.

Every writer of a results folder goes through this module:

- a name that becomes a folder (scenario, controller) is a *slug* (:func:`check_slug`);
- every output path is resolved and must lie inside the results folder (:func:`confine`);
- the results folder itself is checked before anything is simulated (:func:`check_output_dir`),
  and it is never a curated folder (:func:`refuse_curated`);
- files and folders are written beside their destination under a temporary name
  ``.wbc-tmp-<token>-<name>`` with an *owner record* ``.wbc-tmp-<token>-<name>.owner`` beside
  it (:mod:`wbc.results.owner`), then renamed (:func:`atomic_file`, :func:`atomic_dir`); a folder is
  swapped in with one atomic exchange where the file system has it (``renameat2``), so a reader
  never finds the folder missing; modes ``0666 & ~umask`` / ``0777 & ~umask``;
- the next command removes the temporary names whose owner is gone (:func:`clean_leftovers`):
  only names with the marker *and* a record, only in the results folder and the two folder
  levels below it (``OUT/``, ``OUT/<scenario>/``, ``OUT/<scenario>/<controller>/``).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import functools
import json
import os
import re
import secrets
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from wbc.results import owner
from wbc.errors import ConfigError, WbcError

SLUG = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
SLUG_RULE = "a name of 1-64 letters, digits, '.', '_' or '-' starting with a letter or digit"
VARIANT = re.compile(SLUG.pattern + r"(@[0-9a-f]{8})?(@tuned-[0-9a-f]{8})?")   # a scenario with --set overrides or tuned overlays (wbc.scenario.overrides.variant_name)
TMP_PREFIX = ".wbc-tmp-"            # .wbc-tmp-<8 hex>-<name>: the only names clean-up may touch
RECORD_SUFFIX = ".owner"            # ... beside them, the owner record (wbc.results.owner)
OLD_SUFFIX = ".old"                 # ... a folder being replaced where no atomic exchange exists
CURATED_MARKER = ".wbc-curated"     # in a folder written by `wbc curate` only
LEGACY_AGE = 600.0                  # [s] age after which old-scheme names in our run folders go
_TMP_NAME = re.compile(re.escape(TMP_PREFIX) + r"([0-9a-f]{8})-(.+)")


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
def curated_root(path: Path | str) -> Path | None:
    """The curated folder (one holding ``CURATED_MARKER``) that ``path`` is or lies in, else None."""
    p = Path(path).resolve()
    for folder in (p, *p.parents):
        if (folder / CURATED_MARKER).is_file():
            return folder
    return None


def refuse_curated(path: Path | str, option: str = "--out") -> None:
    """Only ``wbc curate`` writes to a curated folder: refuse it (or any folder inside it) as ``--out``."""
    root = curated_root(path)
    if root is not None:
        raise OutputError(f"{option} {path}: {root} holds curated results ({CURATED_MARKER}); only "
                          f"`wbc curate` writes there (use --out runs)")


def prepare_results(path: Path | str, option: str = "--out") -> Path:
    """What every command that writes run folders calls first: refuse an unusable or curated
    results folder and remove what killed writers left in it (:func:`clean_leftovers`)."""
    path = check_output_dir(path, option)
    refuse_curated(path, option)
    clean_leftovers(path)
    return path


def format_by_extension(path: Path | str, formats: dict[str, str], what: str) -> str:
    """The format ``formats`` maps ``path``'s extension to (``-o fig3.pdf``, ``-o sb.json``); else
    one line naming the file, what it is for (``what``) and the extensions allowed."""
    fmt = formats.get(Path(path).suffix.lower())
    if fmt is None:
        raise WbcError(f"{path}: {what} file name must end in {', '.join(formats)} "
                       f"(the format follows the extension), got {Path(path).suffix or 'no extension'!r}")
    return fmt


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


# -- temporary names with an owner record ------------------------------------------------------
def temp_name(name: str) -> str:
    """``.wbc-tmp-<8 random hex>-<name>``: the marker clean-up recognises."""
    return f"{TMP_PREFIX}{secrets.token_hex(4)}-{name}"


@contextlib.contextmanager
def owned_temp(dest: Path) -> Iterator[Path]:
    """A fresh temporary path beside ``dest`` whose owner record exists (and is heartbeated)
    while the block runs; the record is removed last, after the block has cleaned up."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    while True:
        tmp = dest.with_name(temp_name(dest.name))
        record = tmp.with_name(tmp.name + RECORD_SUFFIX)
        try:
            owner.create_record(record)
            break
        except FileExistsError:
            continue
    try:
        with owner.heartbeat(record):
            yield tmp
    finally:
        left = [p for p in (tmp, tmp.with_name(tmp.name + OLD_SUFFIX)) if p.exists() or p.is_symlink()]
        if not left:                        # else the record stays, for the next clean-up
            record.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_file(path: Path | str, mode: str = "w", encoding: str | None = "utf-8") -> Iterator:
    """Open a temporary file beside ``path`` (with its owner record); on success chmod it to the
    umask mode and ``os.replace`` it onto ``path`` (a reader never sees half a file)."""
    path = Path(path)
    with owned_temp(path) as tmp:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        try:
            with os.fdopen(fd, mode, encoding=None if "b" in mode else encoding) as fh:
                yield fh
            os.chmod(tmp, file_mode())
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise


def write_text(path: Path | str, text: str) -> Path:
    """Write ``text`` atomically (see :func:`atomic_file`)."""
    with atomic_file(path) as fh:
        fh.write(text)
    return Path(path)


def write_bytes(path: Path | str, data: bytes) -> Path:
    """Write ``data`` atomically (see :func:`atomic_file`)."""
    with atomic_file(path, "wb") as fh:
        fh.write(data)
    return Path(path)


_AT_FDCWD, _RENAME_EXCHANGE = -100, 2


@functools.cache
def _renameat2():
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    return fn


def exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` in one atomic step (Linux ``renameat2(RENAME_EXCHANGE)``); False
    where the system or the file system does not offer it."""
    fn = _renameat2()
    if fn is None:
        return False
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


@contextlib.contextmanager
def atomic_dir(dest: Path | str) -> Iterator[Path]:
    """Yield an empty temporary folder beside ``dest``; on success swap it in. With an atomic
    exchange ``dest`` is never missing (a reader sees the old complete folder or the new one);
    without it, two renames leave a moment without ``dest`` that readers wait out
    (:func:`wbc.results.store.snapshot`). Modes follow the umask."""
    dest = Path(dest)
    with owned_temp(dest) as tmp:
        old = tmp.with_name(tmp.name + OLD_SUFFIX)
        os.mkdir(tmp, 0o700)
        try:
            yield tmp
            os.chmod(tmp, dir_mode())
            for f in tmp.rglob("*"):
                os.chmod(f, dir_mode() if f.is_dir() else file_mode())
            if dest.is_dir() and not dest.is_symlink() and exchange(tmp, dest):
                pass                                    # tmp now holds the old folder
            else:
                if dest.exists() or dest.is_symlink():
                    os.replace(dest, old)
                os.replace(tmp, dest)
        finally:
            for p in (tmp, old):            # a failure leaves the owner record for the next clean-up
                with contextlib.suppress(OSError):
                    _remove(p)


def _remove(p: Path) -> None:
    """Remove a file, a symbolic link (never what it points to) or a folder tree."""
    try:
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()
    except FileNotFoundError:
        pass


# -- leftovers of killed writers -----------------------------------------------------------------
def _restore_or_remove(folder: Path, stem: str) -> list[Path]:
    """Settle the temporary ``stem`` of a dead writer in ``folder``: a folder it had moved aside
    (``stem.old``) goes back if the destination vanished, else everything of ``stem`` goes."""
    m = _TMP_NAME.fullmatch(stem)
    dest, tmp, old = folder / m.group(2), folder / stem, folder / (stem + OLD_SUFFIX)
    removed = []
    if old.exists() and not (dest.exists() or dest.is_symlink()):
        os.replace(old, dest)                       # killed between the two renames
    for p in (tmp, old):
        if p.exists() or p.is_symlink():
            _remove(p)
            removed.append(p)
    return removed


def _ours(folder: Path) -> bool:
    """A run folder of ours: ``metadata.json`` an object with the keys our runner writes."""
    try:
        meta = json.loads((folder / "metadata.json").read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return False
    return isinstance(meta, dict) and {"code_hash", "wbc", "scenario_hash"} <= meta.keys()


_OLD_TMP = re.compile(r"\.(.+)\.(\d+)\.(?:[^.]+\.)?tmp")
_OLD_OLD = re.compile(r"\.(.+)\.old\.(\d+)")


def _legacy(folder: Path, entries: list[os.DirEntry]) -> list[Path]:
    """Names of the previous scheme (``.<name>.<pid>.<random>.tmp``, ``.<name>.old.<pid>``), older
    than LEGACY_AGE, removed only in a scenario folder that holds a run folder of ours, and an
    ``.old`` one only when it is itself a run folder of ours."""
    if not any(e.is_dir(follow_symlinks=False) and not e.name.startswith(".") and _ours(Path(e.path))
               for e in entries):
        return []
    removed = []
    now = time.time()
    for e in entries:
        p = Path(e.path)
        tmp, old = _OLD_TMP.fullmatch(e.name), _OLD_OLD.fullmatch(e.name)
        if not (tmp or old) or not e.is_dir(follow_symlinks=False):
            continue
        try:
            if now - p.lstat().st_mtime <= LEGACY_AGE or (old and not _ours(p)):
                continue
            if old and not (folder / old.group(1)).exists():
                os.replace(p, folder / old.group(1))
                continue
            shutil.rmtree(p)
        except OSError:
            continue
        removed.append(p)
    return removed


def clean_leftovers(root: Path | str, depth: int = 2) -> list[Path]:
    """Remove what dead writers left in ``root`` and the ``depth`` folder levels below it
    (symbolic links never followed): a temporary name ``.wbc-tmp-…`` goes only with its owner
    record, and only when :func:`wbc.results.owner.is_stale` says its owner is gone. Returns what was
    removed (records not listed)."""
    root = Path(root)
    removed: list[Path] = []
    if not root.is_dir() or root.is_symlink():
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
                name = e.name
                if name.startswith(TMP_PREFIX) and name.endswith(RECORD_SUFFIX) and e.is_file(follow_symlinks=False):
                    stem = name[: -len(RECORD_SUFFIX)]
                    if not _TMP_NAME.fullmatch(stem) or not owner.is_stale(Path(e.path)):
                        continue
                    try:
                        removed += _restore_or_remove(folder, stem)
                        Path(e.path).unlink(missing_ok=True)
                    except OSError:                 # a read-only folder: leave it, readers skip it
                        continue
                elif e.is_dir(follow_symlinks=False) and not name.startswith(TMP_PREFIX):
                    nxt.append(Path(e.path))
            removed += _legacy(folder, entries)
        level = nxt
    return removed
