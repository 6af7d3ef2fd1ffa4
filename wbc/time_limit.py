"""The wall-clock limit of a run: a controller that never returns ends its run as ``timeout``.

A scenario's ``time_limit`` [s] (``--time-limit`` on the commands; default
:func:`default_limit` = 60 s + 100 × the simulated duration) bounds the wall-clock time of the
controller's creation, ``reset`` and the stepping of the run, summed. :meth:`Deadline.armed`
sets an interval timer (``SIGALRM``): when it expires, :class:`RunTimeout` is raised in the main
thread wherever Python code runs (a ``time.sleep``, a Python loop), and again every
:data:`REPEAT` seconds, so a controller that swallows it is interrupted again. A controller hung
inside one C call that never returns to Python is out of its reach (a pool worker still dies
with its command, :mod:`wbc.sweep.executors`). Outside the main thread (Dask worker threads) no timer
is set.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

BASE_S = 60.0           # [s] default limit: BASE_S + PER_SIMULATED_S × duration
PER_SIMULATED_S = 100.0
REPEAT = 1.0            # [s] the timer fires again this often until the run has stopped


def default_limit(duration: float) -> float:
    """The default wall-clock limit [s] of a run simulating ``duration`` [s]."""
    return BASE_S + PER_SIMULATED_S * duration


class RunTimeout(BaseException):
    """The run's wall-clock limit was reached. A BaseException, so that a controller's
    ``except Exception`` does not swallow it."""

    def __init__(self, limit: float):
        super().__init__(f"wall-clock limit of {limit:g} s reached")
        self.limit = limit


class Deadline:
    """``seconds`` of wall-clock time shared by every :meth:`armed` block (None: no limit)."""

    def __init__(self, seconds: float | None):
        self.seconds = seconds
        self.used = 0.0             # [s] spent inside armed blocks so far
        self.expired = False
        self._active = False

    def _fire(self, signum, frame) -> None:
        if self._active:
            self.expired = True
            raise RunTimeout(self.seconds)

    @contextmanager
    def armed(self) -> Iterator[None]:
        """Run the block under what is left of the limit; :class:`RunTimeout` when it runs out.
        A timer set by someone else (e.g. a test harness) is restored afterwards, minus the time
        the block took."""
        if (not self.seconds or not hasattr(signal, "setitimer")
                or threading.current_thread() is not threading.main_thread()):
            yield
            return
        left = self.seconds - self.used
        if left <= 0.0:
            self.expired = True
            raise RunTimeout(self.seconds)
        previous = signal.signal(signal.SIGALRM, self._fire)
        t0 = time.monotonic()
        self._active = True
        outer = signal.setitimer(signal.ITIMER_REAL, left, REPEAT)
        try:
            yield
        finally:
            while True:             # the timer may fire once more before it is stopped
                try:
                    self._active = False
                    signal.setitimer(signal.ITIMER_REAL, 0.0)
                    break
                except RunTimeout:
                    continue
            signal.signal(signal.SIGALRM, signal.SIG_DFL if previous is None else previous)
            spent = time.monotonic() - t0
            self.used += spent
            if outer[0] > 0.0:
                signal.setitimer(signal.ITIMER_REAL, max(outer[0] - spent, 1e-3), outer[1])
