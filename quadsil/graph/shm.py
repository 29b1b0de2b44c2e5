"""Fast DDS shared-memory segments that a run's dead processes left in /dev/shm.

Each participant's shared-memory transport creates /dev/shm/fastrtps_<16 hex> and a
lock file <name>_el, which its process holds (flock) for as long as it lives, and
removes both when it closes. A node killed with SIGKILL leaves them behind: 14-18 files
per killed node, for ever. After a run, the orchestrator removes the segments that were
not there when the run began and whose lock nobody holds: the owner is dead, and it was
one of the run's processes or another that died meanwhile, whose segment is as dead.
That is the test Fast DDS's own `fastdds shm clean` makes. Port files (fastrtps_port<N>)
are named after the domain's ports and reused by the next run in that domain; the one
kind that is removed is a port a process died creating (remove_unfinished_ports).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from quad_contract import locks
from quadsil.graph.domains import DOMAIN_GAIN, PORT_BASE

SHM_DIR = Path("/dev/shm")
SEGMENT = re.compile(r"^(fastrtps|fastdds)_[0-9a-f]{16}$")  # Fast DDS 2.x names, and 3.x
LOCK_SUFFIX = "_el"
PORT = re.compile(r"^(fastrtps|fastdds)_port(\d+)$")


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


def remove_unfinished_ports(domain_id: int, shm_dir: Path = SHM_DIR,
                            proc_dir: Path = Path("/proc")) -> int:
    """Remove the port segments of domain_id that a process died creating; how many.

    A port segment is created empty, then sized. A process killed in between leaves it
    empty for ever, and a participant that later opens that port waits for the size in a
    spin loop (boost's open_or_create) that never ends and that no Python signal handler
    can interrupt: a noise_injector stayed in rclpy.Node() for 80 min, outliving its run.
    Call while holding the domain (domains.DomainLease): an empty segment that no process
    has open is then nobody's to finish.
    """
    empty = []
    for name in os.listdir(shm_dir):
        match = PORT.match(name)
        if match and (int(match[2]) - PORT_BASE) // DOMAIN_GAIN == domain_id:
            path = shm_dir / name
            if path.stat().st_size == 0:
                empty.append(path)
    if not empty:
        return 0
    held = _open_files(proc_dir)
    unfinished = [path for path in empty if str(path) not in held]
    for path in unfinished:
        path.unlink(missing_ok=True)
    return len(unfinished)


def _open_files(proc_dir: Path) -> set[str]:
    """What every process here has open, as the paths its file descriptors point to."""
    found = set()
    for fd_dir in proc_dir.glob("[0-9]*/fd"):
        try:
            found.update(os.readlink(fd) for fd in fd_dir.iterdir())
        except OSError:  # the process ended meanwhile, or is not ours to read
            continue
    return found
