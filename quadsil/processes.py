"""Child processes of a run: started in their own session, never outliving the run.

Each node runs as ``python -m PACKAGE --ros-args --params-file params.yaml``. On Linux
the kernel sends SIGTERM to a child if the orchestrator dies (PR_SET_PDEATHSIG), so no
exit path of the orchestrator, even SIGKILL, leaves nodes behind; ``stop()`` ends the
rest: SIGINT (nodes close cleanly), then SIGKILL after a grace period.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import os
import random
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Iterator

_PR_SET_PDEATHSIG = 1
LOCK_DIR = Path(tempfile.gettempdir()) / "quadsil-domains"
DOMAIN_RANGE = range(1, 101)  # 0 is everyone's default; Fast DDS ports stay below the ephemeral range


_interrupted = threading.Event()
_deferring = threading.Event()


def on_interrupt_signal(signum, frame) -> None:
    """SIGINT/SIGTERM handler: raise at once, or only record it while a run is live.

    While a run's processes are watched, an exception raised at an arbitrary point can
    be lost inside rclpy's C++ wait, or can leave Popen's internal lock held (raised
    inside poll()) so that reaping the children blocks forever. There the waiting loops
    call check_interrupt() at every wake-up instead.
    """
    _interrupted.set()
    if not _deferring.is_set():
        raise KeyboardInterrupt


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Inside, SIGINT/SIGTERM only set a flag that check_interrupt() turns into KeyboardInterrupt."""
    _deferring.set()
    try:
        check_interrupt()
        yield
    finally:
        _deferring.clear()


def check_interrupt() -> None:
    """Raise KeyboardInterrupt if SIGINT or SIGTERM arrived."""
    if _interrupted.is_set():
        raise KeyboardInterrupt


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


class Child:
    """One node process with its log file."""

    def __init__(self, name: str, module: str, params_file: Path, log_dir: Path,
                 env: dict[str, str], ros_args: list[str] | None = None) -> None:
        self.name = name
        self.log_path = log_dir / f"{name}.log"
        log = open(self.log_path, "wb")
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", module, "--ros-args", "--params-file", str(params_file),
                 *(ros_args or [])],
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
