"""A deadline on a law's compute in the in-process engines (simulate, batch).

The graph fails a law that gives no command within the plant's ``lockstep_timeout``; in
one process, a compute that sleeps or loops would hang the run for ever. ``Deadline``
arms SIGALRM (ITIMER_REAL) around each call and raises ``LawTimeout`` in it. It works in
the main thread of a process whose real-time timer is free; elsewhere (a Dask worker's
thread, a caller's own alarm) it does nothing and says so (``armed``).
"""

from __future__ import annotations

import math
import signal
import threading
from types import FrameType
from typing import Any


class LawTimeout(TimeoutError):
    """A law's compute that gave no command within its deadline."""


class Deadline:
    """with Deadline(seconds) as deadline: ... deadline.call(t, f, *args) ... (an infinite
    deadline arms nothing)."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds
        self.armed = False
        self._previous: Any = None

    def __enter__(self) -> "Deadline":
        if (math.isfinite(self.seconds) and threading.current_thread() is threading.main_thread()
                and signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)):
            self._previous = signal.signal(signal.SIGALRM, self._expired)
            self.armed = True
        return self

    def __exit__(self, *exc: object) -> None:
        if self.armed:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, self._previous)
            self.armed = False

    def call(self, t: float, function: Any, *args: Any) -> Any:
        """function(*args) for simulated time t (s), raising LawTimeout if it takes more
        than the deadline."""
        if not self.armed:
            return function(*args)
        signal.setitimer(signal.ITIMER_REAL, self.seconds)
        try:
            return function(*args)
        except LawTimeout as err:
            raise LawTimeout(f"{err} for t = {t:.3f} s") from None
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)

    def _expired(self, signum: int, frame: FrameType | None) -> None:
        raise LawTimeout(f"compute gave no command within {self.seconds:g} s (the plant's "
                         f"lockstep_timeout, as the graph waits)")
