"""Fast DDS shared-memory segments that a run's dead processes left in /dev/shm.

Each participant's shared-memory transport creates /dev/shm/fastrtps_<16 hex> and a
lock file <name>_el, which its process holds (flock) for as long as it lives, and
removes both when it closes. A node killed with SIGKILL leaves them behind: 14-18 files
per killed node, for ever. After a run, the orchestrator removes the segments that were
not there when the run began and whose lock nobody holds: the owner is dead, and it was
one of the run's processes or another that died meanwhile, whose segment is as dead.
That is the test Fast DDS's own `fastdds shm clean` makes. Port files (fastrtps_port<N>)
are named after the domain's ports, reused by the next run in that domain, and left alone.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from quad_contract import locks

SHM_DIR = Path("/dev/shm")
SEGMENT = re.compile(r"^(fastrtps|fastdds)_[0-9a-f]{16}$")  # Fast DDS 2.x names, and 3.x
LOCK_SUFFIX = "_el"


def segments(shm_dir: Path = SHM_DIR) -> set[str]:
    """Names of the Fast DDS segments in shm_dir now."""
    try:
        return {name for name in os.listdir(shm_dir) if SEGMENT.match(name)}
    except FileNotFoundError:
        return set()


def remove_dead(before: set[str], shm_dir: Path = SHM_DIR) -> int:
    """Remove segments that appeared since before and whose owner is dead; how many."""
    removed = 0
    for name in sorted(segments(shm_dir) - before):
        lock = shm_dir / (name + LOCK_SUFFIX)
        if not lock.exists() or locks.held(lock):
            continue  # alive (or not a segment with a lock: not ours to judge)
        for path in (shm_dir / name, lock):
            try:
                path.unlink()
            except FileNotFoundError:
                pass
        removed += 1
    return removed
