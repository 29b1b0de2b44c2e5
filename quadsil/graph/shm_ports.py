"""Fast DDS port segments in /dev/shm that a process died creating (the segments of dead
participants are quad_contract.shm's).

Port files (fastrtps_port<N>) are named after the domain's ports and reused by the next
run in that domain; the one kind that is removed is a port a process died creating
(remove_unfinished_ports).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from quad_contract.shm import SHM_DIR
from quadsil.graph.domains import DOMAIN_GAIN, PORT_BASE

PORT = re.compile(r"^(fastrtps|fastdds)_port(\d+)$")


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
