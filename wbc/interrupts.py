"""Who stopped a run: the user, by a signal to the command, or a controller, by raising.

A controller that raises ``KeyboardInterrupt``, ``SystemExit``, ``GeneratorExit`` or any other
``BaseException`` from ``reset`` or ``compute`` has failed, like one that raises an ``Exception``:
its run is a result (``controller_error``), the command goes on. A SIGINT (Ctrl-C) or SIGTERM
sent to the command stops it: the command's own handler (:func:`handling`) records the signal
before raising :class:`Interrupted`, and whoever catches a ``BaseException`` around controller
code re-raises it when :func:`requested` says a signal came (the two are told apart by that
record, never by the exception's type). The command then writes what finished and exits with
128 + the signal number (130 for SIGINT, 143 for SIGTERM).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_received: int | None = None      # the signal the command's handler received, if any
_depth = 0                        # nesting of handling()


class Interrupted(KeyboardInterrupt):
    """Raised by the command's handler when the user (or the system) sent it ``signum``."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def requested() -> int | None:
    """The signal number a handler installed by :func:`handling` received, else None."""
    return _received


def exit_status() -> int:
    """128 + the received signal (130 when none was recorded: a plain KeyboardInterrupt)."""
    return 128 + (_received or signal.SIGINT)


def _record(signum, frame) -> None:
    global _received
    _received = signum
    raise Interrupted(signum)


def _ours(signum: int) -> bool:
    """Whether ``signum`` still has its default disposition (a pool worker ignores SIGINT on
    purpose, a host program may have its own handler: both are left alone)."""
    current = signal.getsignal(signum)
    default = signal.default_int_handler if signum == signal.SIGINT else signal.SIG_DFL
    return current is default or current is _record


@contextmanager
def handling(*signums: int) -> Iterator[None]:
    """While the block runs, ``signums`` (default SIGINT) are recorded (:func:`requested`) and
    raise :class:`Interrupted`; the previous handlers come back afterwards. Only in the main
    thread, and only for signals with their default disposition; nests (the outer block owns
    the record)."""
    global _received, _depth
    signums = signums or (signal.SIGINT,)
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in signums if _ours(s)}
    if _depth == 0:
        _received = None
    _depth += 1
    for s in previous:
        signal.signal(s, _record)
    try:
        yield
    finally:
        _depth -= 1
        for s, handler in previous.items():
            signal.signal(s, handler)
