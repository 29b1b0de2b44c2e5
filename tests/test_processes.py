"""Forking (quadsil.graph.forking) and signals (quad_contract.signals).

A forked child starts as a fresh interpreter would, and is reaped."""

import os
import signal
import subprocess
import sys
import textwrap

from helpers.cli import REPO
import pytest

pytestmark = pytest.mark.graph  # starts ROS processes or the CLI

# Run in a fresh interpreter: this test process may have threads (Dask) that make a fork unsafe.
CHILD = textwrap.dedent("""
    import ctypes, os, signal, sys
    from pathlib import Path
    from quad_contract import signals
    from quadsil.graph import forking

    def target():
        cmdline = Path("/proc/self/cmdline").read_bytes().replace(b"\\0", b" ").decode().strip()
        name = ctypes.c_char_p.in_dll(ctypes.CDLL(None), "program_invocation_name").value
        print(cmdline)
        print(os.path.basename(name.decode()))
        print(Path("/proc/self/comm").read_text().strip())
        print(os.getsid(0) == os.getpid(), signal.getsignal(signal.SIGTERM) == signal.SIG_DFL)
        print(sorted(int(fd) for fd in os.listdir("/proc/self/fd")))  # 3: the listing's own
        print("to stderr", file=sys.stderr)
        return 3

    signal.signal(signal.SIGTERM, signals.on_interrupt_signal)
    assert forking.fork_is_safe()
    with open(sys.argv[1], "wb") as out, open(sys.argv[2], "wb") as err:
        child = forking.fork_call(target, ["python", "-m", "demo", "--x", "/a/b.yaml"], "demo",
                                    stdout_fd=out.fileno(), stderr_fd=err.fileno(),
                                    new_session=True)
    print(child.wait())
""")


def test_a_forked_child_has_its_title_stdio_session_signals_and_exit_code(tmp_path):
    out, err = tmp_path / "out", tmp_path / "err"
    done = subprocess.run([sys.executable, "-c", CHILD, str(out), str(err)], cwd=REPO,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "3"
    title, program, comm, flags, fds = out.read_text().splitlines()
    assert title == "python -m demo --x /a/b.yaml"
    # ROS names its log files after the C program name: it must not become the title.
    assert program == "python" or program.startswith("python3")
    assert comm == "demo"
    assert flags == "True True"
    assert fds == "[0, 1, 2, 3]"  # none of the parent's (its out and err files among them)
    assert err.read_text() == "to stderr\n"


def test_fork_is_unsafe_once_a_python_thread_runs():
    code = ("import threading; from quadsil.graph import forking; e = threading.Event();"
            "before = forking.fork_is_safe(); t = threading.Thread(target=e.wait); t.start();"
            "print(before, forking.fork_is_safe()); e.set(); t.join()")
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                          text=True, timeout=60)
    assert done.stdout.split() == ["True", "False"], done.stderr


# Blocked in a read, as a node is in its executor's wait, while signals keep coming.
DEFERRED = textwrap.dedent("""
    import sys
    from quad_contract import signals
    signals.handle_interrupts()
    with signals.interrupts_deferred():
        print("ready", flush=True)
        sys.stdin.readline()
        print("interrupted:", signals.interrupt_requested(), flush=True)
""")


def test_a_burst_of_signals_is_recorded_and_never_deadlocks_the_handler():
    child = subprocess.Popen([sys.executable, "-c", DEFERRED], cwd=REPO, stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline() == "ready\n"
        for _ in range(5000):  # a handler that took a lock hung in 4 of 5 such bursts
            os.kill(child.pid, signal.SIGTERM)
        out, err = child.communicate("\n", timeout=30)
    finally:
        child.kill()
        child.communicate()
    assert (child.returncode, out) == (0, "interrupted: True\n"), err
