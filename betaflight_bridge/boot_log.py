"""What the firmware's log says while it starts (pure, no rclpy): that its serial port
listens, that it could not bind a port, and its last line, which every start failure
quotes.

The SITL build prints ``[SITL] start UDP server @9003...-1`` when it cannot bind its
state (or RC) port, and ``bind port 5761 for UART1 failed!!`` for its serial port, then
goes on running without them: the bridge waited for a serial port that never came,
booted it again ten times, and the run ended after 60 s naming no cause.
"""

from __future__ import annotations

import re
from pathlib import Path

SERIAL_READY = b"bind port 5761 for UART1\n"   # serial_tcp.c, once UART1 listens
# serial_tcp.c and sitl.c (udpInit returns -1 when bind() fails)
BIND_FAILED = (re.compile(rb"bind port (\d+) for UART\d+ failed"),
               re.compile(rb"start UDP server (?:for RC input )?@(\d+)\.\.\.-1"))
PROTOCOL = ("TCP", "UDP")
CARRY = 4096      # bytes of an unfinished line kept: a firmware once printed 20 MB of garbage
QUOTE = 160       # characters of a log line quoted in a message


class BootLog:
    """The firmware's log from offset on (one start's part), read as it grows.

    Only new bytes are read at each look, and only lines are kept that matter: the
    last complete one, and the first that says a port could not be bound.
    """

    def __init__(self, path: Path, offset: int) -> None:
        self.path, self.offset = path, offset
        self.ready = False
        self.bind_failure = ""     # '' or what it could not bind, in one sentence
        self.last_line = ""
        self._carry = b""

    def read(self) -> None:
        """Take what the firmware wrote since the last look (nothing if the file is gone)."""
        try:
            with open(self.path, "rb") as f:
                f.seek(self.offset)
                new = f.read()
        except OSError:
            return
        self.offset += len(new)
        *lines, self._carry = (self._carry + new).split(b"\n")
        self._carry = self._carry[-CARRY:]
        for line in lines:
            self._take(line)

    def _take(self, line: bytes) -> None:
        if line.endswith(SERIAL_READY.rstrip(b"\n")):   # as the old check's substring did
            self.ready = True
        for pattern, protocol in zip(BIND_FAILED, PROTOCOL):
            match = pattern.search(line)
            if match and not self.bind_failure:
                self.bind_failure = (f"the firmware could not bind {protocol} port "
                                     f"{int(match[1])} (its log: {printable(line)!r}): "
                                     f"another process holds it")
        if line.strip():
            self.last_line = printable(line)

    def quoted(self) -> str:
        """'; its log's last line: ...' to end a message with, or '' for an empty log."""
        return f"; its log's last line: {self.last_line!r}" if self.last_line else ""


def printable(line: bytes) -> str:
    """A log line as text one can quote: printable ASCII, cut to QUOTE characters."""
    text = "".join(c if c.isprintable() and c.isascii() else "?"
                   for c in line.decode("ascii", errors="replace").strip())
    return text if len(text) <= QUOTE else text[:QUOTE - 3] + "..."
