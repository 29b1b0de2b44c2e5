"""Child processes of a run: started in their own session, never outliving the run.

Each node runs what ``python -m PACKAGE --ros-args --params-file params.yaml`` runs,
and its process title says so. The orchestrator imports the nodes' code once
(``preload``) and forks each node from that image, because four fresh interpreters
importing rclpy, NumPy and SciPy cost about 2 s of CPU per run; it falls back to a
fresh interpreter where forking is unsafe (see ``fork_is_safe``). On Linux the kernel
sends SIGTERM to a child if the orchestrator dies (PR_SET_PDEATHSIG), so no exit path
of the orchestrator, even SIGKILL, leaves nodes behind; ``stop()`` ends the rest:
SIGINT (nodes close cleanly), then SIGKILL after a grace period.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import importlib
import io
import os
import random
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from pathlib import Path
from typing import Callable, Iterable, Iterator, NoReturn

_PR_SET_PDEATHSIG = 1
LOCK_DIR = Path(tempfile.gettempdir()) / "quadsil-domains"
DOMAIN_RANGE = range(1, 101)  # 0 is everyone's default; Fast DDS ports stay below the ephemeral range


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


class DomainLease:
    """An exclusive ROS_DOMAIN_ID for one run, held by a file lock (freed if we die)."""

    def __init__(self, wanted: int | None = None) -> None:
        self.wanted = wanted
        self.domain_id: int | None = None
        self._fd: int | None = None

    def __enter__(self) -> int:
        LOCK_DIR.mkdir(exist_ok=True)
        ids = list(DOMAIN_RANGE)
        start = random.randrange(len(ids))
        candidates = [self.wanted] if self.wanted is not None else ids[start:] + ids[:start]
        for domain_id in candidates:
            fd = os.open(LOCK_DIR / f"{domain_id}.lock", os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                continue
            self.domain_id, self._fd = domain_id, fd
            return domain_id
        if self.wanted is not None:
            raise RuntimeError(f"ROS_DOMAIN_ID {self.wanted} is in use by another run")
        raise RuntimeError(f"no free ROS_DOMAIN_ID in {DOMAIN_RANGE.start}..{DOMAIN_RANGE.stop - 1}")

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing releases the lock
            self._fd = None


FASTDDS_PROFILE = Path(__file__).resolve().with_name("fastdds_profile.xml")
_PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def ros_env(domain_id: int, base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment of every process of a run: its own domain, discovery on loopback only.

    Also the project's Fast DDS profile (faster discovery, see the file), unless the
    user points Fast DDS at a profile of their own.
    """
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    if not any(env.get(name) for name in _PROFILE_VARIABLES):
        env.update({name: str(FASTDDS_PROFILE) for name in _PROFILE_VARIABLES})
    env["PYTHONUNBUFFERED"] = "1"
    return env


@contextlib.contextmanager
def ros_env_here(domain_id: int) -> Iterator[None]:
    """This process has the run's environment inside (for its own DDS participant).

    The orchestrator's participant is one of the run's: without this it would use the
    shell's settings, whose default discovery range (SUBNET) multicasts on the network.
    """
    saved = dict(os.environ)
    os.environ.update(ros_env(domain_id))
    os.environ.pop("ROS_STATIC_PEERS", None)
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)


def preload(modules: Iterable[str]) -> None:
    """Import each node package's code into this process, for the children forked from it.

    Also the type support of every ROS interface loaded by then, which rclpy would
    otherwise import in each child at its first publisher (through rosidl_generator_py,
    which imports a parser: 50 ms of a node's start-up here).
    """
    for module in modules:
        importlib.import_module(f"{module}.node")
    import rclpy.type_description_service  # noqa: F401  (every node starts one)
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


def fork_is_safe() -> bool:
    """True while this process runs no thread that a fork could leave half-done.

    Python threads and DDS threads (an rclpy context was started here) hold locks and
    state a forked child would inherit without them. The threads that importing NumPy
    (OpenBLAS) and rclpy (LTTng listeners) start are made for fork: a child simply
    runs without them.
    """
    if threading.active_count() > 1:
        return False
    for task in Path("/proc/self/task").iterdir():
        try:
            if (task / "comm").read_text().startswith("dds."):
                return False
        except OSError:
            continue
    return True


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


class Child:
    """One node process with its log file."""

    def __init__(self, name: str, module: str, params_file: Path, log_dir: Path,
                 env: dict[str, str], ros_args: list[str] | None = None) -> None:
        self.name = name
        self.log_path = log_dir / f"{name}.log"
        argv = ["--ros-args", "--params-file", str(params_file), *(ros_args or [])]
        log = open(self.log_path, "wb")
        try:
            if f"{module}.node" in sys.modules and fork_is_safe():
                self.proc = _fork(module, argv, env, log.fileno())
            else:
                self.proc = subprocess.Popen(
                    [sys.executable, "-m", module, *argv],
                    stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT, env=env,
                    start_new_session=True, preexec_fn=die_with_parent)
        finally:
            log.close()
        self.pidfd = os.pidfd_open(self.proc.pid)

    def exited(self) -> bool:
        return self.proc.poll() is not None

    def last_log_line(self) -> str:
        lines = [line for line in self.log_path.read_text(errors="replace").splitlines()
                 if line.strip()]
        return lines[-1] if lines else ""


def _fork(module: str, argv: list[str], env: dict[str, str], log_fd: int) -> ForkedProcess:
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
        die_with_parent()
        if os.getppid() != parent:  # the parent died before prctl took effect
            os._exit(1)
        _start_fresh(title, short_title, stdout_fd, stderr_fd)
        code = target()
    except SystemExit as end:
        code = end.code if isinstance(end.code, int) else 1
    except BaseException:
        traceback.print_exc()
    finally:
        exit_now(code)


def _start_fresh(title: list[str], short_title: str, stdout_fd: int, stderr_fd: int) -> None:
    signal.signal(signal.SIGINT, signal.default_int_handler)  # not the parent's handlers
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _flags.update(interrupted=False, deferring=False)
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
