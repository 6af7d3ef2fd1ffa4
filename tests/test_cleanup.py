"""Clean-up of what killed writers left: only names the project made (``.wbc-tmp-…`` with an
owner record), only in the results folder and its two levels of run folders, and liveness that
does not rest on a pid alone (another host or PID namespace: the heartbeat age decides)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wbc.results import outputs, owner

OLD = time.time() - 2 * owner.STALE_AGE


def dead_pid() -> int:
    """The pid of a process that has exited (reaped)."""
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def leave(folder: Path, name: str, record: dict | None, *, is_dir: bool = True, mtime: float | None = None) -> Path:
    """What a writer killed mid-write leaves: its temporary name and (unless None) its record."""
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / outputs.temp_name(name)
    if is_dir:
        tmp.mkdir()
        (tmp / "log.parquet").write_bytes(b"PAR1 truncated")
    else:
        tmp.write_text("half")
    if record is not None:
        rec = tmp.with_name(tmp.name + outputs.RECORD_SUFFIX)
        rec.write_text(json.dumps(record))
        if mtime is not None:
            os.utime(rec, (mtime, mtime))
    return tmp


def me(**change) -> dict:
    return {**owner.identity(), **change}


def ours(run: Path) -> Path:
    run.mkdir(parents=True)
    (run / "summary.json").write_text('{"status": "ok"}')
    (run / "metadata.json").write_text('{"code_hash": "x", "wbc": "0.1.0", "scenario_hash": "y"}')
    return run


def test_dead_writers_are_removed_live_ones_kept(tmp_path):
    root = tmp_path / "r"
    dead = dead_pid()
    stale = [leave(root / "stand", "pd-hold", me(pid=dead)),
             leave(root, "benchmark.csv", me(pid=dead), is_dir=False),
             leave(root / "stand" / "rns", "fig3.png", me(pid=dead), is_dir=False)]
    reused = leave(root / "stand", "osc", me(start="1"))             # our pid, another start time
    live = leave(root / "stand", "qp", me())                          # this process: at work
    (root / "stand" / "pd-hold").mkdir()
    removed = outputs.clean_leftovers(root)
    assert sorted(removed) == sorted([*stale, reused])
    assert not list(root.rglob("*" + outputs.RECORD_SUFFIX))[1:]     # only the live writer's record is left
    assert live.exists() and (root / "stand" / "pd-hold").is_dir()


def test_another_namespace_is_judged_by_its_heartbeat(tmp_path):
    """A writer in another PID namespace (a container on a shared folder) whose pid means
    nothing here: kept while its heartbeat is fresh, removed once it is older than STALE_AGE."""
    root = tmp_path / "r"
    other = me(pid=dead_pid(), pid_ns="pid:[1]")
    fresh = leave(root / "stand", "rns", other)
    host = leave(root / "stand", "osc", me(pid=dead_pid(), boot_id="another-host"))
    torn = leave(root / "stand", "qp", None)
    torn.with_name(torn.name + outputs.RECORD_SUFFIX).write_text('{"host": "vm", "pi')   # torn record
    assert outputs.clean_leftovers(root) == []
    assert fresh.exists() and host.exists() and torn.exists()
    for p in (fresh, host, torn):
        rec = p.with_name(p.name + outputs.RECORD_SUFFIX)
        os.utime(rec, (OLD, OLD))
    assert sorted(outputs.clean_leftovers(root)) == sorted([fresh, host, torn])


def test_a_name_without_record_is_never_touched(tmp_path):
    root = tmp_path / "r"
    bare = leave(root / "stand", "pd-hold", None)
    os.utime(bare, (OLD, OLD))
    assert outputs.clean_leftovers(root) == [] and bare.exists()


def test_folder_moved_aside_is_restored(tmp_path):
    """Killed between the two renames of a folder swap (no atomic exchange): the old folder goes back."""
    sc = tmp_path / "r" / "stand"
    tmp = leave(sc, "osc", me(pid=dead_pid()))
    old = tmp.with_name(tmp.name + outputs.OLD_SUFFIX)
    ours(old)
    outputs.clean_leftovers(tmp_path / "r")
    assert (sc / "osc" / "summary.json").is_file() and not tmp.exists() and not old.exists()


def test_deeper_than_run_folders_is_not_scanned(tmp_path):
    deep = leave(tmp_path / "r" / "a" / "b" / "c", "x", me(pid=dead_pid()))
    assert outputs.clean_leftovers(tmp_path / "r") == [] and deep.exists()


def test_old_scheme_names_only_beside_our_run_folders(tmp_path):
    """Names of the previous scheme (``.<name>.<pid>.<random>.tmp``, ``.<name>.old.<pid>``) are
    removed only in a scenario folder holding a run folder of ours, and only when older than
    LEGACY_AGE; elsewhere they are a user's files and stay."""
    root = tmp_path / "r"
    ours(root / "stand" / "pd-hold")
    gone = root / "stand" / ".rns.4242.ab12cd.tmp"
    gone.mkdir()
    moved = ours(root / "stand" / ".osc.old.4242")
    young = root / "stand" / ".qp.4242.ab12cd.tmp"
    young.mkdir()
    theirs = root / "notes" / ".state.4242.tmp"
    theirs.mkdir(parents=True)
    for p in (gone, moved, theirs):
        os.utime(p, (OLD, OLD))
    removed = outputs.clean_leftovers(root)
    assert removed == [gone]
    assert (root / "stand" / "osc" / "summary.json").is_file()        # restored, it was ours
    assert young.exists() and theirs.exists()


def test_long_writes_refresh_their_heartbeat(tmp_path):
    """The writer's record mtime is refreshed while it writes (what other hosts judge it by)."""
    code = f"""
import os, time
from pathlib import Path
from wbc.results import outputs, owner
owner.HEARTBEAT_S = 0.05
with outputs.atomic_dir(Path({str(tmp_path)!r}) / "stand" / "pd-hold") as tmp:
    rec = tmp.with_name(tmp.name + outputs.RECORD_SUFFIX)
    os.utime(rec, (1.0, 1.0))
    time.sleep(1.0)
    print(time.time() - rec.stat().st_mtime)
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert float(res.stdout) < 0.5                        # refreshed, not 1970


# -- the property: arbitrary trees of other people's files are left exactly as they were -------
USER_NAMES = [".bashrc.old.2019", ".zshrc.old.77", ".draft.2023.tmp", ".thumbnails.tmp", ".state.4242.tmp",
              ".x.1.tmp", ".benchmark.csv.99.a1.tmp", ".pd-hold.old.1", "summary.json", "metadata.json",
              ".wbc-tmp-", ".wbc-tmp-zzzz-x", ".wbc-tmp-12345678", ".wbc-tmp-1234abcd-x.own", ".owner",
              "notes.txt", ".config", "app"]
names = st.one_of(st.sampled_from(USER_NAMES),
                  st.text(st.sampled_from("abc.-_0123456789wbctmpold"), min_size=1, max_size=12)
                  .filter(lambda n: n not in (".", "..")))
tree = st.recursive(st.sampled_from(["file", "link", "record"]),
                    lambda kids: st.dictionaries(names, kids, max_size=5), max_leaves=25)


def build(folder: Path, node, outside: Path) -> None:
    """``node``: a dict (a folder of named children) or a leaf: a file, a symlink (to a file
    outside the tree), or a file of the record's name with the content of a dead writer's record
    (the temporary it names does not follow the marker, so nothing may go)."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, kid in node.items():
        p = folder / name
        if isinstance(kid, dict):
            build(p, kid, outside)
        elif kid == "file":
            p.write_text(name)
        elif kid == "link":
            p.symlink_to(outside)
        else:
            p.write_text(json.dumps({**owner.identity(), "pid": 2**22 + 7}))
        if not isinstance(kid, dict):
            os.utime(p, (OLD, OLD), follow_symlinks=False)


def listing(root: Path) -> dict[str, tuple]:
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for n in dirnames + filenames:
            p = Path(dirpath, n)
            out[str(p.relative_to(root))] = (p.is_symlink(), p.is_dir(), None if p.is_dir() else
                                             (os.readlink(p) if p.is_symlink() else p.read_bytes()))
    return out


def folders(root: Path, depth: int) -> list[Path]:
    """Real folders (no symlink on the way, none of our temporary names, which clean-up never
    enters) at most ``depth`` levels below ``root``."""
    out, level = [root], [root]
    for _ in range(depth):
        level = [p for f in level for p in sorted(f.iterdir())
                 if p.is_dir() and not p.is_symlink() and not p.name.startswith(outputs.TMP_PREFIX)]
        out += level
    return out


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(node=st.dictionaries(names, tree, max_size=6), data=st.data())
def test_cleanup_removes_exactly_what_dead_writers_of_ours_left(tmp_path_factory, node, data):
    """Any tree of other people's files (old-scheme look-alikes, records without our marker,
    symlinks) with leftovers of dead writers of ours dropped in: clean-up removes those
    leftovers at the run-folder levels and nothing else, byte for byte."""
    base = tmp_path_factory.mktemp("tree")
    outside = base / "outside.txt"
    outside.write_text("not yours")
    root = base / "out"
    build(root, node, outside)
    (root / "Config" / "app").mkdir(parents=True)        # "Config": a name the strategy never draws
    for n in (".zshrc.old.77", ".state.4242.tmp"):
        (root / "Config" / "app" / n).write_text(n)
    before = listing(root)
    candidates = folders(root, 3)
    picks = data.draw(st.lists(st.sampled_from(candidates), max_size=4))
    dead = {**owner.identity(), "pid": 2**22 + 7}
    placed = [(leave(f, data.draw(st.sampled_from(["pd-hold", "rns", "table.csv"])), dead,
                     is_dir=data.draw(st.booleans())), f) for f in picks]
    reachable = set(folders(root, 2))
    expected = sorted(p for p, f in placed if f in reachable)
    assert sorted(outputs.clean_leftovers(root)) == expected
    after = listing(root)
    for p, f in placed:
        if f not in reachable:                              # deeper than run folders: left alone
            assert p.exists()
            for q in (p, p.with_name(p.name + outputs.RECORD_SUFFIX)):
                after = {k: v for k, v in after.items() if not k.startswith(str(q.relative_to(root)))}
    assert after == before and outside.read_text() == "not yours"


@pytest.mark.parametrize("layout", ["flat", "nested"])
def test_the_audited_folder_of_ordinary_files_is_untouched(tmp_path, layout):
    """The folder the audit used: nothing renamed, nothing deleted."""
    root = tmp_path / "home"
    files = [".bashrc.old.2019", ".config/app/.zshrc.old.77", ".draft.2023.tmp", ".thumbnails.tmp"]
    if layout == "nested":
        files = [f"run/{f}" for f in files]
    for f in files:
        (root / f).parent.mkdir(parents=True, exist_ok=True)
        (root / f).write_text("mine")
        os.utime(root / f, (OLD, OLD))
    state = root / ".state.4242.tmp"
    state.mkdir()
    os.utime(state, (OLD, OLD))
    assert outputs.clean_leftovers(root) == []
    assert all((root / f).read_text() == "mine" for f in files) and state.is_dir()


def test_an_owner_record_appears_whole_or_not_at_all(tmp_path, monkeypatch):
    """A writer killed while it creates its record leaves no empty record behind (an empty one
    could not name its dead owner, and would stay until STALE_AGE): the record is written into an
    unnamed file and linked to its name only once complete."""
    from wbc.results import owner

    record = tmp_path / ".wbc-tmp-0123abcd-pd-hold.owner"

    def killed(*args, **kwargs):
        raise KeyboardInterrupt                       # the writer dies before writing a byte

    with monkeypatch.context() as m:
        m.setattr(owner.os, "fdopen", killed)
        with pytest.raises(KeyboardInterrupt):
            owner.create_record(record)
    assert list(tmp_path.iterdir()) == []
    owner.create_record(record)
    assert owner.read_record(record)["pid"] == os.getpid() and not owner.is_stale(record)
    with pytest.raises(FileExistsError):
        owner.create_record(record)
