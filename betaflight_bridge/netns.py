"""A network namespace of the firmware's own, so that two runs' firmwares never meet.

Betaflight SITL's ports are fixed (UDP 9002-9004, TCP 5761): two on one network stack
would take each other's packets. Started under ``unshare --net`` (Linux; root, or the
right to make namespaces), the firmware has a loopback of its own, which this module's
``python netns.py PROGRAM ...`` brings up before it becomes the firmware.
The bridge makes only the sockets it talks to the firmware with inside that namespace
(``inside``, one thread at a time); its ROS traffic stays on the run's own loopback.
Nothing leaves the machine: a new namespace has loopback and nothing else.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import os
import socket
import struct
import subprocess
import sys
from typing import Iterator

CLONE_NEWNET = 0x40000000
SIOCGIFFLAGS, SIOCSIFFLAGS = 0x8913, 0x8914
IFF_UP, IFF_RUNNING = 0x1, 0x40
UNSHARE = "unshare"


def loopback_up() -> None:
    """Bring up 'lo' in the calling process's network namespace."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        request = struct.pack("16sH14x", b"lo", 0)
        flags = struct.unpack("16sH14x", fcntl.ioctl(sock, SIOCGIFFLAGS, request))[1]
        fcntl.ioctl(sock, SIOCSIFFLAGS, struct.pack("16sH14x", b"lo",
                                                    flags | IFF_UP | IFF_RUNNING))


def available() -> bool:
    """Whether this process may start a program in a new network namespace."""
    try:
        return subprocess.run([UNSHARE, "--net", "true"], capture_output=True,
                              timeout=10).returncode == 0
    except (OSError, subprocess.SubprocessError):
        return False


def command(argv: list[str]) -> list[str]:
    """argv run in a new network namespace with its loopback up.

    This file runs as a script, not as ``-m betaflight_bridge.netns``: the firmware starts
    in its run folder, where the package need not be importable (a clone not installed).
    """
    return [UNSHARE, "--net", "--", sys.executable, os.path.abspath(__file__), *argv]


@contextlib.contextmanager
def inside(pid: int) -> Iterator[None]:
    """The calling thread in pid's network namespace for the block (sockets made here
    stay there), then back in its own."""
    libc = ctypes.CDLL(None, use_errno=True)
    own = os.open("/proc/thread-self/ns/net", os.O_RDONLY)
    target = os.open(f"/proc/{pid}/ns/net", os.O_RDONLY)
    try:
        if libc.setns(target, CLONE_NEWNET) != 0:
            raise OSError(ctypes.get_errno(), f"cannot enter the firmware's network namespace "
                                              f"(process {pid})")
        try:
            yield
        finally:
            libc.setns(own, CLONE_NEWNET)
    finally:
        os.close(own)
        os.close(target)


def main(argv: list[str]) -> None:
    loopback_up()
    os.execvp(argv[0], argv)


if __name__ == "__main__":
    main(sys.argv[1:])
