"""Whether this process may fork: no thread that a fork would leave half-done (no rclpy)."""

from __future__ import annotations

import threading
from pathlib import Path


def fork_is_safe() -> bool:
    """True while this process runs no thread that a fork could leave half-done.

    Python threads and DDS threads (an rclpy context was started here) hold locks and
    state a forked child would inherit without them. The threads that importing NumPy
    (OpenBLAS) and rclpy (LTTng listeners) start are made for fork: a child simply
    runs without them.
    """
    return threading.active_count() == 1 and not dds_threads()


def dds_threads() -> set[str]:
    """The names of this process's Fast DDS threads (``dds.*``: a participant's, or the
    shared-memory watchdog that outlives the last one)."""
    names = set()
    for task in Path("/proc/self/task").iterdir():
        try:
            name = (task / "comm").read_text().strip()
        except OSError:
            continue
        if name.startswith("dds."):
            names.add(name)
    return names
