"""Helpers for tests and benchmarks: the process table, and ending what outlived a run."""

from __future__ import annotations

import os
import select
import signal
import time
from typing import Iterable

from quadsil.graph import children


def command_lines(text: str) -> dict[int, str]:
    """Other live processes whose command line contains text (e.g. a run folder): pid -> line."""
    found = {}
    for pid in children.other_pids():
        cmdline = (children.proc_file(pid, "cmdline") or b"").replace(b"\0", b" ").decode(
            errors="replace")
        if text in cmdline:
            found[pid] = cmdline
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
