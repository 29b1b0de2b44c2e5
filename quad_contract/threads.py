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
    if threading.active_count() > 1:
        return False
    for task in Path("/proc/self/task").iterdir():
        try:
            if (task / "comm").read_text().startswith("dds."):
                return False
        except OSError:
            continue
    return True
