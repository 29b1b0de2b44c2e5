"""Fast DDS shared-memory segments whose owner is dead, and their removal (pure, no rclpy).

Each participant's shared-memory transport creates /dev/shm/fastrtps_<16 hex> and a lock
file <name>_el, which its process holds (flock) for as long as it lives, and removes
both when it closes. A process killed with SIGKILL leaves them behind, for ever: 14-18
files per killed node, 2 for a killed orchestrator. A segment whose lock nobody holds is
dead, the test Fast DDS's own `fastdds shm clean` makes: Fast DDS takes the lock before
it makes the segment and unlinks the segment before it lets the lock go
(SharedMemManager::Segment), so no live owner leaves its segment unlocked. MIN_AGE is a
margin on top, for a lock file that is being made (open, then flock).

Who removes them: the orchestrator, before and after each run; a node whose orchestrator
died (the kernel's PR_SET_PDEATHSIG ended it), as it leaves; a test session, at its end.
Port files (fastrtps_port<N>) are not segments: quadsil/graph/shm_ports.py handles them.
"""

from __future__ import annotations

import os
import re
import time
from pathlib import Path

from quad_contract import locks

SHM_DIR = Path("/dev/shm")
SEGMENT = re.compile(r"^(fastrtps|fastdds)_[0-9a-f]{16}$")  # Fast DDS 2.x names, and 3.x
LOCK_SUFFIX = "_el"
MIN_AGE = 0.1   # s since its lock file was made before a segment may be judged dead


def segments(shm_dir: Path = SHM_DIR) -> set[str]:
    """Names of the Fast DDS segments in shm_dir now."""
    try:
        return {name for name in os.listdir(shm_dir) if SEGMENT.match(name)}
    except FileNotFoundError:
        return set()


def remove_dead(before: set[str] | frozenset[str] = frozenset(), shm_dir: Path = SHM_DIR,
                min_age: float = MIN_AGE) -> int:
    """Remove the segments not in before whose owner is dead and whose lock is at least
    min_age s old; how many."""
    removed = 0
    for name in sorted(segments(shm_dir) - set(before)):
        lock = shm_dir / (name + LOCK_SUFFIX)
        try:
            age = time.time() - lock.stat().st_mtime
        except FileNotFoundError:
            continue  # no lock yet (being made), or not a segment with one: not ours to judge
        if age < min_age or locks.held(lock):
            continue
        for path in (shm_dir / name, lock):
            try:
                path.unlink()
            except FileNotFoundError:
                pass
        removed += 1
    return removed
