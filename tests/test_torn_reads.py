"""A run folder rewritten in a loop by another process: every reader (``load_run``/``read_run``
of plot, video and benchmark, the report's scan, ``wbc curate``) sees the old or the new complete folder, its summary and metadata of the
same run, and never a missing file; with and without the atomic folder exchange."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from wbc.results import store as results_io
from wbc.results.curate import curate
from wbc.results.runs import load_entry

WRITER = """
import sys, time
import pandas as pd
from wbc.results import outputs
from wbc.sim.runner import RunResult, write_results
if sys.argv[2] == "renames":
    outputs.exchange = lambda a, b: False        # the two-rename swap of file systems without it
from pathlib import Path
out, i, stop, t_end = sys.argv[1], 0, Path(sys.argv[3]), time.monotonic() + 300
log = pd.DataFrame({"t": [0.0, 0.001]})
while not stop.exists() and time.monotonic() < t_end:
    i += 1
    write_results(RunResult("stand", "pd-hold", "ok", 0.0, "", log.assign(run=i), {"status": "ok", "run": i},
                            {"run": i}, {"run": i}), out)
print(i)
"""
SECONDS = 3.0


@pytest.mark.slow
@pytest.mark.parametrize("swap", ["exchange", "renames"])
def test_readers_never_see_a_torn_run_folder(tmp_path, swap):
    out = tmp_path / "runs"
    run = out / "stand" / "pd-hold"
    import pandas as pd

    from wbc.sim.runner import RunResult, write_results

    write_results(RunResult("stand", "pd-hold", "ok", 0.0, "", pd.DataFrame({"t": [0.0], "run": [0]}),
                            {"status": "ok", "run": 0}, {"run": 0}), out)
    stop = tmp_path / "stop"
    writer = subprocess.Popen([sys.executable, "-c", WRITER, str(out), swap, str(stop)],
                              stdout=subprocess.PIPE, text=True)
    reads = curated = 0
    seen = set()
    problems: list[str] = []
    try:
        started = time.monotonic() + 300
        while results_io.read_json(run / "summary.json")["run"] == 0 and time.monotonic() < started:
            time.sleep(0.01)                                        # the writer has imported wbc
        t_end = time.monotonic() + SECONDS
        while time.monotonic() < t_end:
            files = results_io.load_run(run)                         # what plot and video read
            summary, meta = files.summary, files.metadata
            assert summary["run"] == meta["run"] == int(files.log["run"].iloc[0]) == files.scenario()["run"]
            seen.add(summary["run"])
            entry = load_entry(run, problems)
            assert entry is not None and not problems, problems
            assert entry.summary["run"] == entry.metadata["run"]
            reads += 1
            if reads % 5 == 0:
                dest = tmp_path / "curated"
                curate(out, dest, ["stand"])
                got = [results_io.read_json(dest / "stand" / "pd-hold" / f)["run"]
                       for f in ("summary.json", "metadata.json")]
                assert got[0] == got[1], got
                curated += 1
    finally:
        stop.touch()
        rewrites = int(writer.communicate(timeout=120)[0])
    assert writer.returncode == 0
    assert rewrites > 20 and len(seen) > 5, (rewrites, seen)         # the reads did overlap rewrites
    print(f"\n{swap}: {reads} reads, {curated} curations during {rewrites} rewrites; none torn")


def test_snapshot_waits_out_the_swap_gap(tmp_path, monkeypatch):
    """Between the two renames (no atomic exchange) the folder is briefly missing: a reader
    waits while a writer's temporary name is beside it, and fails at once when none is."""
    sc = tmp_path / "stand"
    sc.mkdir()
    with pytest.raises(results_io.ResultsError, match="no such run folder"):
        results_io.read_run(sc / "pd-hold", log=False)
    polls = []
    swapping = results_io._swapping
    monkeypatch.setattr(results_io, "_swapping", lambda d: polls.append(d) or swapping(d))
    with pytest.raises(results_io.ResultsError, match="no such run folder"):
        results_io.read_run(sc / "pd-hold", log=False)
    assert len(polls) == 1                                      # no writer: no wait
    (sc / ".wbc-tmp-0123abcd-pd-hold").mkdir()
    monkeypatch.setattr(results_io, "SWAP_WAIT_S", 0.2)
    with pytest.raises(results_io.ResultsError, match="no such run folder"):
        results_io.read_run(sc / "pd-hold", log=False)
    assert len(polls) > 10                                      # polled until the wait ran out
