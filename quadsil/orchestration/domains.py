"""One ROS domain per run, and the network settings every process of a run gets.

A run holds its ROS_DOMAIN_ID by a file lock (freed if the holder dies) and runs every
process with discovery on loopback only and the project's Fast DDS profile.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
import tempfile
from pathlib import Path
from typing import Iterator

LOCK_DIR = Path(tempfile.gettempdir()) / "quadsil-domains"
DOMAIN_RANGE = range(1, 101)  # 0 is everyone's default; Fast DDS ports stay below the ephemeral range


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


def ros_env(domain_id: int, base: dict[str, str] | None = None,
            log_dir: Path | None = None) -> dict[str, str]:
    """Environment of every process of a run: its own domain, discovery on loopback only.

    Also the project's Fast DDS profile (faster discovery, see the file), unless the
    user points Fast DDS at a profile of their own; and ROS's own log files in log_dir
    (the run's folder), not ~/.ros/log, where every run left five empty files.
    """
    env = dict(os.environ if base is None else base)
    if log_dir is not None:
        env["ROS_LOG_DIR"] = str(log_dir)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    if not any(env.get(name) for name in _PROFILE_VARIABLES):
        env.update({name: str(FASTDDS_PROFILE) for name in _PROFILE_VARIABLES})
    env["PYTHONUNBUFFERED"] = "1"
    return env


@contextlib.contextmanager
def ros_env_here(domain_id: int, log_dir: Path | None = None) -> Iterator[None]:
    """This process has the run's environment inside (for its own DDS participant).

    The orchestrator's participant is one of the run's: without this it would use the
    shell's settings, whose default discovery range (SUBNET) multicasts on the network.
    """
    saved = dict(os.environ)
    os.environ.update(ros_env(domain_id, log_dir=log_dir))
    os.environ.pop("ROS_STATIC_PEERS", None)
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)
