"""SIGINT/SIGTERM as a flag, and how a process of the run ends (pure Python, no rclpy).

Every process of a run uses these: the nodes (``quad_contract.ros.run``) and the
orchestrator alike. A handler only records the signal where an exception raised at an
arbitrary point could be lost or leave a lock held; the loops check the flag.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
from typing import Iterator, NoReturn

_PR_SET_PDEATHSIG = 1


# Plain flags, not threading.Event: a handler that takes a lock deadlocks when a second
# signal interrupts it while it holds that lock (seen: a node's SIGTERM handler nested
# 3-5 deep inside Event.set(), the node hung until SIGKILL). Handlers run in the main
# thread only, and a dict item assignment needs no lock.
_flags = {"interrupted": False, "deferring": False}


def on_interrupt_signal(signum, frame) -> None:
    """SIGINT/SIGTERM handler: raise at once, or only record it while a run is live.

    While a run's processes are watched, an exception raised at an arbitrary point can
    be lost inside rclpy's C++ wait, or can leave Popen's internal lock held (raised
    inside poll()) so that reaping the children blocks forever. There the waiting loops
    call check_interrupt() at every wake-up instead.
    """
    _flags["interrupted"] = True
    if not _flags["deferring"]:
        raise KeyboardInterrupt


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Inside, SIGINT/SIGTERM only set a flag that check_interrupt() turns into KeyboardInterrupt."""
    _flags["deferring"] = True
    try:
        check_interrupt()
        yield
    finally:
        _flags["deferring"] = False


def record_interrupts_from_start() -> None:
    """An entry script's first statement: SIGINT/SIGTERM are recorded from here on.

    The imports before main() take 0.5 s; a signal there was lost (SIGINT arrives ignored
    in a background job of a non-interactive shell) or raised at any line. main() turns
    the record into its own clean exit (interrupts_deferred checks it on entry).
    """
    handle_interrupts()
    _flags["deferring"] = True


def resume_raising() -> None:
    """End record_interrupts_from_start's deferral: raise now if a signal came, and at once
    from here on."""
    _flags["deferring"] = False
    check_interrupt()


def handle_interrupts() -> None:
    """Route SIGINT and SIGTERM alike to on_interrupt_signal."""
    signal.signal(signal.SIGINT, on_interrupt_signal)
    signal.signal(signal.SIGTERM, on_interrupt_signal)


def interrupt_requested() -> bool:
    """Whether SIGINT or SIGTERM arrived (what check_interrupt() raises on)."""
    return _flags["interrupted"]


def check_interrupt() -> None:
    """Raise KeyboardInterrupt if SIGINT or SIGTERM arrived."""
    if _flags["interrupted"]:
        raise KeyboardInterrupt


def exit_now(code: int | None) -> NoReturn:
    """End this process as soon as its work is done and closed, skipping Python's finalization.

    By then every file, the bag, the manifest and the DDS participant are closed; the
    module teardown that would follow (rclpy, NumPy, SciPy) takes 0.13 s in a node and
    0.2 s in the CLI here, and every run waits for five of them.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code or 0)


def die_with_parent() -> None:
    """Have the kernel send this process SIGTERM when its parent dies (Linux)."""
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def forget_interrupts() -> None:
    """A forked child starts with no interrupt recorded and none deferred."""
    _flags.update(interrupted=False, deferring=False)
