"""flock(2) helpers for files that say "a live process holds this" (pure, no rclpy)."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path


def held(path: Path) -> bool:
    """True while some live process holds a lock on path (False if path does not exist).

    The kernel drops a process's flock when it dies, so a lock that nobody holds means
    its owner is gone: the run's run.lock, a Fast DDS segment's _el file.
    """
    try:
        fd = os.open(path, os.O_RDWR | os.O_CLOEXEC)
    except FileNotFoundError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False
