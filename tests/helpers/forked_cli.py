"""The tests' runs of the CLIs and the analysis tools, forked from a process that imported
them once (helpers.cli: run_python, run_cli, Run).

``python run_scenario.py`` started afresh spends about 0.9 CPU-s of a 1 s run before it
runs anything: the interpreter, then rclpy, NumPy, SciPy and rosbags, and the type support
of every message; the suite starts over a hundred such runs on 2 cores. So each pytest
process starts this file once as a server (``python tests/helpers/forked_cli.py FD``), which
imports all that and forks each ``python ARGV`` from its image with ``forking.fork_call``,
as the product's campaigns fork their runs. The child then runs the script
(runpy.run_path) or the module (-m: runpy.run_module) as the interpreter would: with its
argv, environment and folder, and the sys.path a fresh interpreter has (this server's
own, after the script's folder or, with -m, the current one); its own stdout, stderr,
exit code and process title. It never has the test's modules.

Tests of what happens before the script's imports (an interrupt there,
test_reliability.py) and of what a user types (test_tools.py) still start a fresh
interpreter, and test_reliability.py's test_concurrent_runs_equal_sequential_ones checks
that a forked run and a typed one (helpers.cli.Run(typed=True)) give the same bag. The server
dies with the pytest process that started it, and its runs with it (PR_SET_PDEATHSIG); it
also ends when that process closes its socket (stop_server, at the end of the session).
"""

from __future__ import annotations

import importlib
import json
import os
import runpy
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from quadsil.graph import forking

# What the scripts and modules the tests start import (a run's nodes: forking.preload).
PRELOADED = ("quadsil.cli.run", "quadsil.cli.campaign",
             "run_analysis.cli", "metrics_recorder.cli")
MESSAGE_MAX = 1 << 20  # a request: arguments and environment (SOCK_SEQPACKET, one each)

_client: dict[str, object] = {}  # this pytest process's server and socket, once started
_exit_codes: dict[int, int] = {}  # of forked scripts, by pid, as the server reported them


class Python:
    """``python ARGV`` (a script and its arguments, or -m MODULE and its) forked from the
    server's image, in the folder cwd: the parts of subprocess.Popen([sys.executable,
    *ARGV], cwd=CWD, stdout=PIPE, stderr=PIPE, text=True) that the tests use."""

    def __init__(self, *argv: str, cwd: Path) -> None:
        self.args = [sys.executable, *argv]
        self.returncode: int | None = None
        sock = _server_socket()
        out_r, out_w = os.pipe()
        err_r, err_w = os.pipe()
        try:
            request = {"argv": list(argv), "env": dict(os.environ), "cwd": str(cwd)}
            socket.send_fds(sock, [json.dumps(request).encode()], [out_w, err_w])
        finally:
            os.close(out_w)
            os.close(err_w)
        self.stdout = open(out_r, encoding="utf-8", errors="replace")
        self.stderr = open(err_r, encoding="utf-8", errors="replace")
        while "started" not in (reply := _receive(sock, block=True)):
            pass
        self.pid: int = reply["started"]

    def poll(self) -> int | None:
        while self.returncode is None and _receive(_client["socket"], block=False):
            pass
        if self.returncode is None:
            self.returncode = _exit_codes.pop(self.pid, None)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                raise subprocess.TimeoutExpired(self.args, timeout)
            select.select([_client["socket"]], [], [], left)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)

    def communicate(self, timeout: float | None = None) -> tuple[str, str]:
        """What the script writes to stdout and stderr from here on (as Popen's, without
        what readline() has already buffered), until it exits; then its exit code is in
        returncode."""
        deadline = None if timeout is None else time.monotonic() + timeout
        try:
            out, err = _read_until_closed([self.stdout.fileno(), self.stderr.fileno()],
                                          deadline)
        except subprocess.TimeoutExpired:
            raise subprocess.TimeoutExpired(self.args, timeout) from None
        self.stdout.close()
        self.stderr.close()
        self.wait(None if deadline is None else max(deadline - time.monotonic(), 0))
        return out, err


def stop_server() -> None:
    """End this process's server, if it started one, once its runs have ended."""
    if _client.get("pid") == os.getpid():
        _client.pop("socket").close()  # the server returns at the end of its socket
        _client.pop("server").wait(timeout=60)
        _client.clear()


def _server_socket() -> socket.socket:
    if _client.get("pid") != os.getpid():  # none yet, or started by a parent before a fork
        mine, its = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        server = subprocess.Popen([sys.executable, __file__, str(its.fileno())],
                                  pass_fds=[its.fileno()], stdin=subprocess.DEVNULL)
        its.close()
        _client.update(pid=os.getpid(), socket=mine, server=server)
    return _client["socket"]


def _receive(sock: socket.socket, block: bool) -> dict | None:
    """The server's next message (None: none waiting, if not block); exits are kept."""
    try:
        message = json.loads(sock.recv(MESSAGE_MAX, 0 if block else socket.MSG_DONTWAIT))
    except BlockingIOError:
        return None
    if "exited" in message:
        _exit_codes[message["exited"]] = message["code"]
    return message


def _read_until_closed(fds: list[int], deadline: float | None) -> list[str]:
    """Everything written to each pipe until every writer has closed it."""
    chunks: dict[int, list[bytes]] = {fd: [] for fd in fds}
    open_fds = list(fds)
    while open_fds:
        left = None if deadline is None else max(deadline - time.monotonic(), 0)
        ready, _, _ = select.select(open_fds, [], [], left)
        if not ready:
            raise subprocess.TimeoutExpired("", 0)
        for fd in ready:
            data = os.read(fd, 65536)
            if data:
                chunks[fd].append(data)
            else:
                open_fds.remove(fd)
    return [b"".join(chunks[fd]).decode(errors="replace") for fd in fds]


def serve(sock: socket.socket) -> None:
    """The server: fork a run for each request, and say when each has exited."""
    from quad_contract import signals  # the server's imports: a pytest process needs none
    from quadsil.graph import forking, orchestrator

    signals.die_with_parent()
    for module in PRELOADED:
        importlib.import_module(module)
    forking.preload(orchestrator.NODE_MODULES.values())
    sys_path = sys.path[1:]  # a fresh `python SCRIPT`'s, after the script's own folder
    live: dict[int, forking.ForkedProcess] = {}  # by pidfd
    while True:
        ready, _, _ = select.select([sock, *live], [], [])
        for fd in ready:
            if fd is sock:
                message, fds, _, _ = socket.recv_fds(sock, MESSAGE_MAX, 2)
                if not message:  # the pytest process closed its end
                    return
                proc = _start(json.loads(message), fds, sys_path)
                live[os.pidfd_open(proc.pid)] = proc
                sock.send(json.dumps({"started": proc.pid}).encode())
            else:
                proc = live.pop(fd)
                os.close(fd)
                sock.send(json.dumps({"exited": proc.pid, "code": proc.wait()}).encode())


def _start(request: dict, fds: list[int], sys_path: list[str]) -> forking.ForkedProcess:
    from quadsil.graph import forking

    argv, cwd = request["argv"], request["cwd"]

    def python_main() -> int:
        os.chdir(cwd)
        os.environ.clear()
        os.environ.update(request["env"])
        try:
            if argv[0] == "-m":  # sys.path starts with the folder, argv with the module's file
                sys.argv, sys.path[:] = argv[1:], [cwd, *sys_path]
                runpy.run_module(argv[1], run_name="__main__", alter_sys=True)
            else:
                script = os.path.join(cwd, argv[0])
                sys.argv, sys.path[:] = argv, [os.path.dirname(script), *sys_path]
                runpy.run_path(script, run_name="__main__")
        except SystemExit as end:  # as the interpreter ends on it
            if end.code is None or isinstance(end.code, int):
                return end.code or 0
            print(end.code, file=sys.stderr)
            return 1
        return 0

    try:
        short_title = argv[1] if argv[0] == "-m" else Path(argv[0]).name
        return forking.fork_call(python_main, [sys.executable, *argv], short_title,
                                 stdout_fd=fds[0], stderr_fd=fds[1], new_session=False)
    finally:
        for fd in fds:
            os.close(fd)


if __name__ == "__main__":
    serve(socket.socket(fileno=int(sys.argv[1])))
