"""Forking a node from the orchestrator's preloaded image, as ``python -m PACKAGE`` would run.

Four fresh interpreters importing rclpy, NumPy and SciPy cost about 2 s of CPU per run,
so the orchestrator imports the nodes' code once (``preload``) and forks each node
from that image where it is safe (``fork_is_safe``). A child starts as a fresh
interpreter would, dies with its parent (PR_SET_PDEATHSIG) and has the title of the
command it stands for.
"""

from __future__ import annotations

import ctypes
import importlib
import io
import os
import signal
import sys
import traceback
from typing import Callable, Iterable

from quad_contract import signals
from quad_contract.threads import fork_is_safe  # noqa: F401  (where it is safe to fork)


def preload(modules: Iterable[str]) -> None:
    """Import each node package's code into this process, for the children forked from it.

    Also the type support of every ROS interface loaded by then, which rclpy would
    otherwise import in each child at its first publisher (through rosidl_generator_py,
    which imports a parser: 50 ms of a node's start-up here).
    """
    for module in modules:
        importlib.import_module(f"{module}.node")
    import rclpy.experimental.events_executor  # noqa: F401  (each node's default executor)
    import rclpy.type_description_service  # noqa: F401  (every node starts one)
    import setproctitle  # noqa: F401  (each child sets its title with it: 2 to 7 ms)
    from rclpy.type_support import check_for_type_support

    for interface in _loaded_interfaces():
        check_for_type_support(interface)


def _loaded_interfaces() -> list[type]:
    """Message and service classes of every imported PACKAGE.msg / PACKAGE.srv module."""
    found = []
    for name, module in list(sys.modules.items()):
        if module is None or name.rpartition(".")[2] not in ("msg", "srv"):
            continue
        found += [value for value in vars(module).values()
                  if isinstance(value, type) and hasattr(type(value), "__import_type_support__")]
    return found


class ForkedProcess:
    """The parts of subprocess.Popen the orchestrator uses, for a forked child."""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def wait(self) -> int:
        if self.returncode is None:
            _, status = os.waitpid(self.pid, 0)
            self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode




def fork_node(module: str, argv: list[str], env: dict[str, str], log_fd: int) -> ForkedProcess:
    """Start what ``python -m module *argv`` runs, as a fork of this (preloaded) process."""
    def node_main() -> int:
        sys.argv = [f"{module}/__main__.py", *argv]
        os.environ.clear()
        os.environ.update(env)
        return importlib.import_module(f"{module}.node").main()

    return fork_call(node_main, [sys.executable, "-m", module, *argv], module,
                     stdout_fd=log_fd, stderr_fd=log_fd, new_session=True)


def fork_call(target: Callable[[], int | None], title: list[str], short_title: str,
              stdout_fd: int, stderr_fd: int, new_session: bool) -> ForkedProcess:
    """Run target() in a forked child that dies with this process; its return is the exit code.

    The child starts as a fresh interpreter would: default signal handlers, stdin from
    /dev/null, its own stdout and stderr, no other file descriptor of this process, no
    interrupt recorded, and a process title
    (what ps and /proc/PID/cmdline show) of title. Call only where fork_is_safe().
    """
    sys.stdout.flush()
    sys.stderr.flush()
    parent = os.getpid()
    pid = os.fork()
    if pid:
        return ForkedProcess(pid)
    code: int | None = 1
    try:  # the child: never returns into the caller's code
        if new_session:
            os.setsid()
        signals.die_with_parent()
        if os.getppid() != parent:  # the parent died before prctl took effect
            os._exit(1)
        start_fresh(title, short_title, stdout_fd, stderr_fd)
        code = target()
    except SystemExit as end:
        code = end.code if isinstance(end.code, int) else 1
    except BaseException:
        traceback.print_exc()
    finally:
        signals.exit_now(code)


def start_fresh(title: list[str], short_title: str, stdout_fd: int, stderr_fd: int) -> None:
    """A forked child's first step, to go on as a fresh interpreter would (see fork_call):
    stdout and stderr on the two file descriptors, every other one closed."""
    signal.signal(signal.SIGINT, signal.default_int_handler)  # not the parent's handlers
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signals.forget_interrupts()
    devnull = os.open(os.devnull, os.O_RDONLY)
    os.dup2(devnull, 0)
    os.close(devnull)
    os.dup2(stdout_fd, 1)
    os.dup2(stderr_fd, 2)
    # As Popen's close_fds: no domain lock, log file or pidfd of the parent's stays open.
    os.closerange(3, os.sysconf("SC_OPEN_MAX"))
    sys.stdout = io.TextIOWrapper(io.FileIO(1, "w", closefd=False), line_buffering=True)
    sys.stderr = io.TextIOWrapper(io.FileIO(2, "w", closefd=False), line_buffering=True)
    _set_title(" ".join(title), short_title)


_program_name: ctypes.Array | None = None  # the child's own copy, see _set_title


def _set_title(title: str, short_title: str) -> None:
    """What ps shows; the C program name (ROS's log file names) stays the interpreter's.

    setproctitle writes the title over argv's memory, where glibc's
    program_invocation_name points, and rcutils names each ~/.ros/log file after it.
    Call before environ changes: setproctitle finds argv's memory next to environ's.
    """
    global _program_name
    import setproctitle
    libc = ctypes.CDLL(None)
    _program_name = ctypes.create_string_buffer(
        ctypes.c_char_p.in_dll(libc, "program_invocation_name").value or b"python")
    setproctitle.setproctitle(title)
    setproctitle.setthreadtitle(short_title)  # what ps -e and top show (15 characters)
    ctypes.c_void_p.in_dll(libc, "program_invocation_name").value = ctypes.addressof(_program_name)
