"""Helpers for tests and benchmarks: the process table, and ending what outlived a run."""

from __future__ import annotations

import os
import select
import signal
import time
from pathlib import Path
from typing import Iterable


def command_lines(text: str) -> dict[int, str]:
    """Live processes whose command line contains text (e.g. a run folder): pid -> line."""
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if text in cmdline:
            found[int(entry.name)] = cmdline
    return found


def kill_survivors(pids: Iterable[int], timeout: float) -> list[int]:
    """Wait up to timeout s for processes that are not our children to end.

    SIGKILLs and returns those still alive then: a caller that checks "nothing outlives
    the run" fails, but leaves nothing running.
    """
    fds = {}
    for pid in pids:
        try:
            fds[os.pidfd_open(pid)] = pid
        except ProcessLookupError:
            continue
    deadline = time.monotonic() + timeout
    while fds and time.monotonic() < deadline:
        ready, _, _ = select.select(list(fds), [], [], deadline - time.monotonic())
        for fd in ready:
            del fds[fd]
            os.close(fd)
    for fd, pid in fds.items():
        os.kill(pid, signal.SIGKILL)
        os.close(fd)
    return sorted(fds.values())
