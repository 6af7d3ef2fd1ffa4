"""Progress bars of long commands: tqdm on stderr, off with ``--no-progress`` and when stderr is
not a terminal (tqdm's ``disable=None``), so logs and pipes get no bar lines."""

from __future__ import annotations

import sys


def progress_bar(total: int | None, desc: str, unit: str, enabled: bool = True, leave: bool = False):
    """A tqdm bar of ``total`` ``unit`` s, or None when ``enabled`` is false."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, mininterval=0.5, leave=leave, disable=None)


def frame_counter(bar):
    """``on_frame(done, total)`` for the renderer that advances ``bar`` (None: no-op)."""
    if bar is None:
        return None

    def on_frame(done: int, total: int) -> None:
        if bar.total != total:
            bar.reset(total=total)
        bar.update(done - bar.n)
    return on_frame
