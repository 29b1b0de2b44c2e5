"""The firmware's UART1 on TCP 5761: its CLI (``#``) and MSP v1 (``$M<``) sessions, and
the packets MSP speaks (no rclpy). ``firmware.Firmware`` opens them inside the
firmware's network namespace.
"""

from __future__ import annotations

import socket
import struct
import time
from dataclasses import dataclass
from typing import Iterable

HOST = "127.0.0.1"
CLI_PORT = 5761
PROMPT = b"\r\n# "

# MSP v1 commands (Betaflight's msp_protocol.h)
MSP_STATUS_EX = 150
MSP_RTC = 247
MSP_SET_RTC = 246
RTC_EPOCH = 1_000_000_000  # s: what the bridge sets the firmware's clock to once armed

# fc/runtime_config.c armingDisableFlagNames, bit i is name i
ARMING_DISABLE_FLAGS = (
    "NOGYRO", "FAILSAFE", "RXLOSS", "NOT_DISARMED", "BOXFAILSAFE", "RUNAWAY", "CRASH",
    "THROTTLE", "ANGLE", "BOOTGRACE", "NOPREARM", "LOAD", "CALIB", "CLI", "CMS", "BST",
    "MSP", "PARALYZE", "GPS", "RESCUE_SW", "DSHOT_TELEM", "REBOOT_REQD", "DSHOT_BBANG",
    "NO_ACC_CAL", "MOTOR_PROTO", "FLIP_SWITCH", "ALT_HOLD_SW", "POS_HOLD_SW", "ARM_SWITCH")


class FirmwareError(RuntimeError):
    """The firmware is missing, did not start, or did not answer; one line."""


class FirmwareRefused(FirmwareError):
    """The firmware answered a CLI line with an error: booting it again cannot help."""


def arming_flags(bits: int) -> list[str]:
    """Names of the arming-disable flags set in bits."""
    return [name for i, name in enumerate(ARMING_DISABLE_FLAGS) if bits >> i & 1]


# --- MSP v1 framing (pure) ---------------------------------------------------------

def msp_request(command: int, payload: bytes = b"") -> bytes:
    """'$M<' size command payload checksum (XOR of size, command and payload)."""
    body = bytes([len(payload), command]) + payload
    checksum = 0
    for byte in body:
        checksum ^= byte
    return b"$M<" + body + bytes([checksum])


def msp_parse(buffer: bytes) -> tuple[int, bytes, bytes] | None:
    """The first complete response in buffer: (command, payload, rest), or None if none yet.

    Raises FirmwareError for an error frame ('$M!') or a bad checksum.
    """
    start = buffer.find(b"$M")
    if start < 0 or len(buffer) < start + 5:
        return None
    kind, size, command = buffer[start + 2], buffer[start + 3], buffer[start + 4]
    end = start + 5 + size + 1
    if len(buffer) < end:
        return None
    payload = buffer[start + 5:end - 1]
    checksum = 0
    for byte in buffer[start + 3:end - 1]:
        checksum ^= byte
    if checksum != buffer[end - 1]:
        raise FirmwareError(f"MSP response to command {command}: bad checksum")
    if kind == ord("!"):
        raise FirmwareError(f"MSP command {command} is not supported by this firmware")
    return command, payload, buffer[end:]


@dataclass(frozen=True)
class Status:
    """What MSP_STATUS_EX says of arming."""

    armed: bool
    arming_disabled: list[str]
    pid_cycle_us: int


def parse_status_ex(payload: bytes) -> Status:
    """MSP_STATUS_EX (msp.c): cycle time, i2c errors, sensors, 4 bytes of flight-mode
    flags (bit 0: ARM, the first box), profile, load, counts, more flag bytes, then the
    arming-disable flag count and a u32 of them."""
    cycle, _, _, modes = struct.unpack_from("<HHHI", payload, 0)
    extra = payload[15]
    offset = 16 + extra
    bits = struct.unpack_from("<I", payload, offset + 1)[0]
    return Status(bool(modes & 1), arming_flags(bits), cycle)


def rtc_payload(seconds: int, millis: int = 0) -> bytes:
    return struct.pack("<IH", seconds, millis)


def parse_rtc(payload: bytes) -> float:
    """MSP_RTC's date and time (UTC) as seconds since the epoch, millisecond resolution."""
    import calendar

    year, month, day, hours, minutes, seconds, millis = struct.unpack("<HBBBBBH", payload[:9])
    return calendar.timegm((year, month, day, hours, minutes, seconds)) + millis / 1000


class Msp:
    """A blocking MSP v1 session on the firmware's UART1 (TCP)."""

    def __init__(self, timeout: float = 2.0) -> None:
        self.sock = connect(timeout)
        self.buffer = b""

    def ask(self, command: int, payload: bytes = b"", timeout: float = 2.0) -> bytes:
        """The response's payload; the request is sent again every 0.5 s without one (the
        firmware drops what comes before it has taken a new connection in)."""
        deadline = time.monotonic() + timeout
        self.sock.settimeout(0.5)
        self.sock.sendall(msp_request(command, payload))
        while True:
            parsed = msp_parse(self.buffer)
            if parsed is not None:
                got, data, self.buffer = parsed
                if got == command:
                    return data
                continue
            try:
                chunk = self.sock.recv(4096)
            except TimeoutError:
                if time.monotonic() > deadline:
                    raise FirmwareError(f"no MSP answer to command {command} within "
                                        f"{timeout:g} s") from None
                self.sock.sendall(msp_request(command, payload))
                continue
            if not chunk:
                raise FirmwareError("the firmware closed its MSP port")
            self.buffer += chunk

    def close(self) -> None:
        self.sock.close()


# Lines whose answer is one short paragraph: they may go to the CLI several at a time.
BATCHED_COMMANDS = ("set", "aux", "mixer")
# Bytes of CLI input sent at once: well within the 1400-byte ring the SITL receives its
# TCP serial input in (drivers/serial_tcp.h), which overwrites what it cannot hold.
BATCH_BYTES = 512


def cli_session(lines: Iterable[str], timeout: float = 5.0) -> str:
    """Enter the CLI, send each line, return everything it printed (the prompt kept).

    Each line waits for the prompt after the one before, but consecutive ``set``,
    ``aux`` and ``mixer`` lines go out together, up to BATCH_BYTES (the bridge's session
    took 1.8 s of each boot line by line, 1.1 s so). The CLI echoes each line it reads; a
    batch is done once the echo of its last line and the prompt after its answer have
    come, and one whose echoes are not every line it sent, in order (input lost or
    garbled), raises FirmwareError.

    The last line may end the process (``save``); the session does not wait for a prompt
    after it.
    """
    lines = list(lines)
    sock = connect(timeout)
    out = b""
    try:
        out += _enter_cli(sock, timeout)
        for batch in cli_batches(lines[:-1]):
            sock.sendall(b"".join(line.encode() + b"\r\n" for line in batch))
            out += _until_echoed(sock, out, batch, timeout)
        if lines:
            sock.sendall(lines[-1].encode() + b"\r\n")
            ends = lines[-1].split()[:1] in (["save"], ["exit"])
            out += _drain(sock, timeout) if ends else _until_prompt(sock, timeout)
    finally:
        sock.close()
    return out.decode(errors="replace").replace("\r\n", "\n")


CLI_ERROR = "###ERROR"  # how Betaflight's CLI begins every error it prints (cli/cli.c)


def refused_lines(transcript: str, lines: list[str]) -> list[str]:
    """Each sent line that the CLI answered with an error, with that answer on one line:
    ``'set x = 1' (###ERROR IN set: INVALID VALUE### Allowed range: 50 - 3000)`` (pure).

    transcript is cli_session's text; a line's answer is what follows its echo (the
    prompt ``# `` and the line) up to the echo of the next line sent.
    """
    marks, at = [], 0   # each line found: (line, where its echo begins, its answer begins)
    for line in lines:
        echo = f"# {line}\n"
        found = transcript.find(echo, at)
        if found < 0:
            break   # cli_session checked every echo; a transcript cut short ends the list
        at = found + len(echo)
        marks.append((line, found, at))
    ends = [echo_at for _, echo_at, _ in marks[1:]] + [len(transcript)]
    refused = []
    for (line, _, start), end in zip(marks, ends):
        answer = " ".join(transcript[start:end].split())
        if answer.startswith(CLI_ERROR):
            refused.append(f"{line!r} ({answer})")
    return refused


def cli_batches(lines: list[str]) -> list[list[str]]:
    """The lines in the groups they are sent in: runs of BATCHED_COMMANDS lines of up to
    BATCH_BYTES (with their CR LF), every other line alone (pure)."""
    batches: list[list[str]] = []
    size = 0
    for line in lines:
        if (_batched(line) and batches and _batched(batches[-1][-1])
                and size + len(line) + 2 <= BATCH_BYTES):
            batches[-1].append(line)
            size += len(line) + 2
        else:
            batches.append([line])
            size = len(line) + 2
    return batches


def _batched(line: str) -> bool:
    words = line.split()
    return bool(words) and words[0] in BATCHED_COMMANDS


def _until_echoed(sock: socket.socket, before: bytes, batch: list[str], timeout: float) -> bytes:
    """The CLI's answer to a batch of lines: until the echo of its last line and the
    prompt after that line's answer; every line's echo checked, in order."""
    if len(batch) == 1:
        return _until_prompt(sock, timeout)
    last = PROMPT + batch[-1].encode() + b"\r\n"
    got = b""
    deadline = time.monotonic() + timeout
    while not (last in (before[-len(PROMPT):] + got) and got.endswith(PROMPT)):
        try:  # a FirmwareError, not a TimeoutError: the bridge boots such a firmware again
            sock.settimeout(max(deadline - time.monotonic(), 1e-3))
            chunk = sock.recv(65536)
        except TimeoutError:
            raise FirmwareError(f"the firmware's CLI did not answer {batch[-1]!r} within "
                                f"{timeout:g} s") from None
        if not chunk:
            raise FirmwareError("the firmware closed its CLI port")
        got += chunk
    text, at = before[-len(PROMPT):] + got, 0
    for line in batch:
        at = text.find(PROMPT + line.encode() + b"\r\n", at)
        if at < 0:
            raise FirmwareError(f"the firmware's CLI lost input: no echo of {line!r}")
        at += len(PROMPT)
    return got


def _enter_cli(sock: socket.socket, timeout: float) -> bytes:
    """Send '#' until the CLI greets: input that comes before the firmware has taken the
    connection in is dropped."""
    deadline = time.monotonic() + timeout
    got = b""
    while time.monotonic() < deadline:
        sock.sendall(b"#")
        try:
            got += _until_prompt(sock, 0.5)
            return got
        except TimeoutError:
            continue
    raise FirmwareError(f"the firmware's CLI did not answer within {timeout:g} s")


def _until_prompt(sock: socket.socket, timeout: float) -> bytes:
    got = b""
    deadline = time.monotonic() + timeout
    sock.settimeout(timeout)
    while not got.endswith(PROMPT):
        if time.monotonic() > deadline:
            raise TimeoutError
        chunk = sock.recv(65536)
        if not chunk:
            raise FirmwareError("the firmware closed its CLI port")
        got += chunk
    return got


def _drain(sock: socket.socket, timeout: float) -> bytes:
    """What comes until the firmware closes the port (it reboots, i.e. exits)."""
    got = b""
    sock.settimeout(timeout)
    try:
        while chunk := sock.recv(65536):
            got += chunk
    except (TimeoutError, ConnectionResetError):
        pass
    return got


def connect(timeout: float) -> socket.socket:
    """A TCP connection to UART1 that the firmware keeps (it drops a second client, and a
    first one it has not yet seen closed): retried until timeout s."""
    deadline = time.monotonic() + timeout
    while True:
        sock = socket.create_connection((HOST, CLI_PORT), timeout=timeout)
        sock.settimeout(0.3)
        try:
            if sock.recv(1, socket.MSG_PEEK) == b"":
                raise ConnectionResetError
        except TimeoutError:  # nothing to read and still open: kept
            sock.settimeout(timeout)
            return sock
        except ConnectionResetError:
            pass
        sock.close()
        if time.monotonic() > deadline:
            raise FirmwareError(f"the firmware refused a serial (TCP {CLI_PORT}) connection "
                                f"for {timeout:g} s: is another client connected?")
        time.sleep(0.1)
