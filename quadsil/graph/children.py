"""The node processes of a run: started in their own session, never outliving the run.

Each node runs what ``python -m PACKAGE --ros-args --params-file params.yaml`` runs,
forked from the orchestrator where it can be (``forking``), a fresh interpreter where
not. On Linux the kernel sends SIGTERM to a child if the orchestrator dies
(PR_SET_PDEATHSIG), so no exit path of the orchestrator, even SIGKILL, leaves nodes
behind; ``stop()`` ends the rest: SIGINT (nodes close cleanly), then SIGKILL after a
grace period.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

from quad_contract import signals
from quadsil.graph import forking


class Child:
    """One node process with its log file."""

    def __init__(self, name: str, module: str, params_file: Path, log_dir: Path,
                 env: dict[str, str], ros_args: list[str] | None = None) -> None:
        self.name = name
        self.log_path = log_dir / f"{name}.log"
        argv = ["--ros-args", "--params-file", str(params_file), *(ros_args or [])]
        log = open(self.log_path, "wb")
        try:
            if f"{module}.node" in sys.modules and forking.fork_is_safe():
                self.proc = forking.fork_node(module, argv, env, log.fileno())
            else:
                self.proc = subprocess.Popen(
                    [sys.executable, "-m", module, *argv],
                    stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT, env=env,
                    start_new_session=True, preexec_fn=signals.die_with_parent)
        finally:
            log.close()
        self.pidfd = os.pidfd_open(self.proc.pid)

    def exited(self) -> bool:
        return self.proc.poll() is not None

    def last_log_line(self) -> str:
        """The node's last word: its last log line but the bookkeeping ones every node writes."""
        lines = [line for line in self.log_path.read_text(errors="replace").splitlines()
                 if line.strip() and not line.startswith(BOOKKEEPING)]
        return lines[-1] if lines else ""


# quad_contract.ros: the lines every node writes at its start and end.
BOOKKEEPING = ("network: ", "parameters: ", "ended: ", "peak_rss_kib=")


def exit_text(child: Child) -> str:
    """How a node ended, in one line: killed by which signal, or its exit code and last word."""
    code = child.proc.returncode
    if code is not None and code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"{child.name} was killed by {name}"
    detail = child.last_log_line().removeprefix("error: ")
    return f"{child.name} exited with code {code}" + (f": {detail}" if detail else "")


def wait_any(children: list[Child], timeout: float) -> list[Child]:
    """Block until a child exits or timeout s pass; return the children that have exited."""
    live = [c for c in children if not c.exited()]
    if live:
        select.select([c.pidfd for c in live], [], [], max(timeout, 0.0))
    return [c for c in children if c.exited()]


def stop(children: list[Child], grace: float = 5.0) -> None:
    """SIGINT every live child, SIGKILL what is left after grace s, reap all."""
    for c in children:
        if not c.exited():
            _signal_group(c, signal.SIGINT)
            _signal_group(c, signal.SIGCONT)  # a stopped (hung) process handles SIGINT too
    deadline = time.monotonic() + grace
    while any(not c.exited() for c in children) and time.monotonic() < deadline:
        wait_any(children, deadline - time.monotonic())
    for c in children:
        if not c.exited():
            _signal_group(c, signal.SIGKILL)
        c.proc.wait()
        os.close(c.pidfd)


def _signal_group(child: Child, sig: int) -> None:
    try:
        os.killpg(child.proc.pid, sig)
    except ProcessLookupError:
        pass


def strays(run_dir: Path) -> dict[int, str]:
    """Live processes that a run's nodes left behind: pid -> command line.

    A fork of a node (a plug-in law's, say) keeps the node's title, which names
    RUN/params.yaml; a program a node started keeps the node's environment, whose
    ROS_LOG_DIR is RUN/logs/ros. Both survive their node, even in a session of their own.
    """
    run_dir = Path(run_dir).absolute()   # the nodes' titles and environments name it so
    return _titled_or_marked(f"{run_dir}/params.yaml", f"ROS_LOG_DIR={run_dir}/logs/ros")


def _titled_or_marked(word: str, env_entry: str) -> dict[int, str]:
    """Live processes with word as a whole word of their title, or env_entry in their
    environment: pid -> command line."""
    found = {}
    for pid in other_pids():
        cmdline, environ = proc_file(pid, "cmdline"), proc_file(pid, "environ")
        if cmdline is None or environ is None:
            continue
        # A whole word of the title (argv, or one string once retitled): a part of one
        # matched the nodes of every run whose folder ends the same way (.../x/run).
        title = cmdline.replace(b"\0", b" ")
        if word.encode() in title.split(b" ") or env_entry.encode() in environ.split(b"\0"):
            found[pid] = title.decode(errors="replace").strip()
    return found


def other_pids() -> list[int]:
    """Every live process but this one (Linux /proc)."""
    return [int(e.name) for e in os.scandir("/proc") if e.name.isdigit()
            and int(e.name) != os.getpid()]


def proc_file(pid: int, name: str) -> bytes | None:
    """/proc/PID/NAME (cmdline, environ, ...); None when the process is gone or not ours."""
    try:
        with open(f"/proc/{pid}/{name}", "rb") as f:
            return f.read()
    except OSError:
        return None


def end_strays(run_dir: Path, timeout: float = 2.0) -> list[str]:
    """SIGKILL what strays(run_dir) finds, wait up to timeout s for each to go; their lines."""
    return end(strays(run_dir), timeout)


RUN_MARK = "QUADSIL_RUN_DIR"   # in the environment of an in-process engine's task


def marked(run_dir: str) -> dict[int, str]:
    """Live processes an in-process engine's task left behind: pid -> command line.

    A fork of the task (a plug-in law's) keeps its title, which names run_dir as a word;
    a program it started keeps its environment, where RUN_MARK is run_dir."""
    return _titled_or_marked(run_dir, f"{RUN_MARK}={run_dir}")


def end(found: dict[int, str], timeout: float = 2.0) -> list[str]:
    """SIGKILL the processes of found (pid -> line), wait up to timeout s for each to go;
    their lines."""
    fds = []
    for pid in found:
        try:
            fds.append(os.pidfd_open(pid))
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            continue
    deadline = time.monotonic() + timeout
    for fd in fds:
        select.select([fd], [], [], max(deadline - time.monotonic(), 0.0))
        os.close(fd)
    return [found[pid] for pid in sorted(found)]
