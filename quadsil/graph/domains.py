"""One ROS domain per run, and the network settings every process of a run gets.

A run holds its ROS_DOMAIN_ID by binding an abstract Unix socket named after it: the
kernel frees it when the holder dies, and unlike a lock file in $TMPDIR it does not
depend on the environment (two runs with different TMPDIRs shared a domain, and one
absorbed the other's 1,026 messages). A domain the run picks itself must also have no
DDS participant in it yet. Every process runs with discovery on loopback only and the
project's Fast DDS profile.
"""

from __future__ import annotations

import contextlib
import os
import random
import socket
import time
from pathlib import Path
from typing import Callable, Iterator

from quad_contract import signals

DOMAIN_RANGE = range(1, 101)  # 0 is everyone's default; Fast DDS ports stay below the ephemeral range
DOMAIN_RANGE_TEXT = f"{DOMAIN_RANGE.start} to {DOMAIN_RANGE.stop - 1}"
LEASE_NAME = "quadsil-ros-domain-{}"  # in the abstract socket namespace (Linux; no file)
# RTPS well-known ports (DDSI-RTPS 2.x, section 9.6.1.1): participant i of domain d takes
# the unicast discovery port PB + DG d + d1 + PG i. A participant in the domain holds one
# of the first ones (Fast DDS gives each new participant the lowest free i).
PORT_BASE, DOMAIN_GAIN, PARTICIPANT_GAIN, UNICAST_OFFSET = 7400, 250, 2, 10
PROBED_PARTICIPANTS = 16


def discovery_port(domain_id: int, participant: int) -> int:
    return PORT_BASE + DOMAIN_GAIN * domain_id + UNICAST_OFFSET + PARTICIPANT_GAIN * participant


def participant_port_in_use(domain_id: int) -> int | None:
    """The first discovery port of domain_id a process holds (a participant is in it), or None."""
    for participant in range(PROBED_PARTICIPANTS):
        port = discovery_port(domain_id, participant)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind(("0.0.0.0", port))
            except OSError:
                return port
    return None


def claim(name: str) -> socket.socket | None:
    """A hold on name (an abstract Unix socket: freed when its holder dies), or None
    while another process holds it."""
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)  # not inherited by children
    try:
        sock.bind("\0" + name)
    except OSError:
        sock.close()
        return None
    return sock


class DomainLease:
    """An exclusive ROS_DOMAIN_ID for one run, held while the run lasts (freed if we die).

    A wanted domain is only checked against other runs: the user chose it, maybe for a
    controller of their own that is already in it (a foreign publisher is then caught by
    the recorder). A picked domain is also skipped while any participant is in it.
    """

    def __init__(self, wanted: int | None = None) -> None:
        self.wanted = wanted
        self.domain_id: int | None = None
        self._sock: socket.socket | None = None

    def __enter__(self) -> int:
        if self.wanted is not None:
            self._sock = claim(LEASE_NAME.format(self.wanted))
            if self._sock is None:
                raise RuntimeError(f"ROS_DOMAIN_ID {self.wanted} is in use by another run")
            self.domain_id = self.wanted
            return self.wanted
        ids = list(DOMAIN_RANGE)
        start = random.randrange(len(ids))
        for domain_id in ids[start:] + ids[:start]:
            sock = claim(LEASE_NAME.format(domain_id))
            if sock is None:
                continue
            if participant_port_in_use(domain_id) is not None:
                sock.close()
                continue
            self.domain_id, self._sock = domain_id, sock
            return domain_id
        raise RuntimeError(f"no free ROS_DOMAIN_ID in {DOMAIN_RANGE.start}..{DOMAIN_RANGE.stop - 1}"
                           " (each is held by a run or has a ROS participant in it)")

    def __exit__(self, *exc) -> None:
        if self._sock is not None:
            self._sock.close()  # closing releases the name
            self._sock = None


@contextlib.contextmanager
def turn(name: str, on_wait: Callable[[], None] | None = None, poll: float = 0.2
         ) -> Iterator[None]:
    """Hold name for the block, waiting (interruptibly) while another run holds it;
    on_wait is called once if it has to wait. For what one machine has only one of, such
    as a flight firmware's fixed ports."""
    sock = claim(name)
    if sock is None and on_wait is not None:
        on_wait()
    while sock is None:
        signals.check_interrupt()
        time.sleep(poll)
        sock = claim(name)
    try:
        yield
    finally:
        sock.close()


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
