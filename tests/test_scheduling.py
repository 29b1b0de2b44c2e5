"""helpers.scheduling.scheduled_idle: how a worker's tests yield the CPU while a firmware flies (core)."""

import os
import subprocess
import sys

import pytest

from helpers.scheduling import can_leave_sched_idle, scheduled_idle

POLICY = "import os; print(os.sched_getscheduler(0))"


@pytest.mark.skipif(not can_leave_sched_idle(), reason="this user cannot leave SCHED_IDLE")
def test_a_yielding_process_and_what_it_started_are_idle_for_the_block_only():
    started = subprocess.Popen([sys.executable, "-c", "import sys; sys.stdin.read()"],
                               stdin=subprocess.PIPE)
    try:
        with scheduled_idle():
            assert os.sched_getscheduler(0) == os.SCHED_IDLE
            assert os.sched_getscheduler(started.pid) == os.SCHED_IDLE
            meanwhile = subprocess.run([sys.executable, "-c", POLICY], capture_output=True,
                                       text=True, check=True)
            assert int(meanwhile.stdout) == os.SCHED_IDLE
        assert os.sched_getscheduler(0) == os.sched_getscheduler(started.pid) == os.SCHED_OTHER
    finally:
        started.stdin.close()
        started.wait(timeout=30)
