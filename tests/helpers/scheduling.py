"""The ``alone`` marker's scheduling, a pytest plug-in (tests/conftest.py loads its hook).

Tests marked ``alone`` fly a Betaflight firmware on the wall clock: with another worker's
runs beside them on the same 2 cores at the same priority, a hover fell before its
interrupt came. A flight shuts the gate, then takes the room whole once the tests in it
have left. Meanwhile the other workers' tests go on outside the room under SCHED_IDLE,
with every process they start: they get a core only while the flight's processes leave
it free. Where a process cannot leave SCHED_IDLE again (neither root nor an RLIMIT_NICE
of 20), they wait at the gate instead. With one process (-n 0) every test is alone.
"""

import contextlib
import fcntl
import functools
import os
import subprocess
import sys
from pathlib import Path

import pytest

from quadsil.scenario import law_probe

SESSION = os.environ.get("PYTEST_XDIST_TESTRUNUID")  # the same in every worker of a session


@contextlib.contextmanager
def flocked(path: Path, kind: int = fcntl.LOCK_EX):
    """Hold flock(kind) on path (created if need be) for the block, across processes; yields
    whether it is held, which only a kind with LOCK_NB can make False (another holds it)."""
    with open(path, "a") as f:
        try:
            fcntl.flock(f, kind)
        except BlockingIOError:
            yield False
        else:
            yield True  # closing the file releases the lock


def session_lock(config, name: str, kind: int):
    # xdist gives each worker a basetemp ROOT/popen-gwN: ROOT is the session's, and pytest
    # removes it in time like any other.
    return flocked(Path(config.option.basetemp).parent / f"{name}.lock", kind)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """Around a test's setup (its module fixtures too), call and teardown."""
    if SESSION is None:  # one process: every test is alone already
        return (yield)
    alone = item.get_closest_marker("alone") is not None
    with contextlib.ExitStack() as held:
        if alone:
            held.enter_context(session_lock(item.config, "gate", fcntl.LOCK_EX))
            held.enter_context(session_lock(item.config, "room", fcntl.LOCK_EX))
        else:
            held.enter_context(_in_room_or_yielding(item.config))
        return (yield)


@contextlib.contextmanager
def _in_room_or_yielding(config):
    """In the room beside other such tests while the gate is open; while a flight holds it,
    under SCHED_IDLE outside the room (or through the gate once it opens, where this
    process could not come back from SCHED_IDLE)."""
    with contextlib.ExitStack() as held:
        if not can_leave_sched_idle():
            with session_lock(config, "gate", fcntl.LOCK_EX):
                pass  # through the gate, which a flight keeps shut
            held.enter_context(session_lock(config, "room", fcntl.LOCK_SH))
        else:
            with session_lock(config, "gate", fcntl.LOCK_SH | fcntl.LOCK_NB) as open_gate:
                if open_gate:   # in the room before a flight can shut the gate
                    held.enter_context(session_lock(config, "room", fcntl.LOCK_SH))
            if not open_gate:
                held.enter_context(scheduled_idle())
        yield


@contextlib.contextmanager
def scheduled_idle():
    """This process and every process it has started yield the CPU, as SCHED_IDLE, to
    those at the normal policy for the block; so do the processes they start meanwhile."""
    set_tree_policy(os.SCHED_IDLE)
    try:
        yield
    finally:
        set_tree_policy(os.SCHED_OTHER)


def set_tree_policy(policy: int) -> None:
    """Every thread of this process and of its live descendants to the scheduling policy."""
    for pid in [os.getpid(), *law_probe.descendants(os.getpid())]:
        try:
            tids = os.listdir(f"/proc/{pid}/task")
        except OSError:
            continue  # ended meanwhile
        for tid in tids:
            with contextlib.suppress(OSError):
                os.sched_setscheduler(int(tid), policy, os.sched_param(0))


@functools.cache
def can_leave_sched_idle() -> bool:
    """Whether a process of this user can go from SCHED_IDLE back to the normal policy
    (root, or an RLIMIT_NICE of 20), tried once in a child."""
    probe = ("import os; p = os.sched_param(0); os.sched_setscheduler(0, os.SCHED_IDLE, p); "
             "os.sched_setscheduler(0, os.SCHED_OTHER, p)")
    return subprocess.run([sys.executable, "-c", probe], capture_output=True).returncode == 0
