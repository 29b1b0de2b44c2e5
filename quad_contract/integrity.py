"""CRCs in a run's MCAP file, and their check before anything reads it (pure, no rclpy).

MCAP has a CRC-32 for each chunk's records, one for the data section and one for the
summary (https://mcap.dev/spec). rosbags writes zeros there ("not available"), so a byte
flipped in the middle of a bag went unnoticed and changed the metrics. ``seal`` fills
them in once the recorder has closed the bag; ``verify`` recomputes them and names the
first record that disagrees. Both walk the file record by record, so a truncated or
empty file is named too, with the offset where it ends.

Record layout (little-endian): opcode uint8, length uint64, then the body. A Chunk
body: message start and end time (uint64 each), uncompressed size (uint64),
uncompressed CRC (uint32), compression (uint32 length + text), records (uint64 length +
bytes). DataEnd holds the data-section CRC (uint32): all bytes from the file's start to
the DataEnd record. Footer: summary start, summary offset start (uint64 each), summary
CRC (uint32): the bytes from the summary start through the footer's summary offset start.
"""

from __future__ import annotations

import hashlib
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

MAGIC = b"\x89MCAP0\r\n"
CHUNK, DATA_END, FOOTER, SCHEMA, CHANNEL, MESSAGE = 0x06, 0x0F, 0x02, 0x03, 0x04, 0x05
RECORD_HEAD = 9  # opcode + length
CHUNK_CRC_AT = 24  # in a Chunk's body


class BagDamaged(ValueError):
    """A bag whose bytes are not what was written; the message is one line."""


@dataclass(frozen=True)
class Layout:
    """Where the CRCs of one MCAP file are, and what each covers."""

    chunks: list[tuple[int, bytes]]   # (offset of the chunk record, its records, uncompressed)
    data_end: int                     # offset of the DataEnd record
    footer: int                       # offset of the Footer record
    summary_start: int                # 0: no summary section
    channels: dict[int, str]          # channel id -> topic, of the Channel records outside chunks
    schema_of: dict[int, int] = field(default_factory=dict)  # channel id -> schema id, likewise
    # (schema id, its data) of each Schema record outside chunks
    schemas: list[tuple[int, bytes]] = field(default_factory=list)


def _records(data: bytes, name: str):
    """(offset, opcode, body offset, body length) of each record after the magic."""
    if len(data) == 0:
        raise BagDamaged(f"{name} is empty (0 bytes)")
    if not data.startswith(MAGIC):
        raise BagDamaged(f"{name} is not an MCAP file (no magic at byte 0)")
    pos = len(MAGIC)
    while pos < len(data) - len(MAGIC):
        if pos + RECORD_HEAD > len(data):
            raise BagDamaged(f"{name} is truncated at byte {len(data)} (inside the record at {pos})")
        op = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        body = pos + RECORD_HEAD
        if body + length > len(data):
            raise BagDamaged(f"{name} is truncated at byte {len(data)} (the record at {pos} "
                             f"needs {body + length - len(data)} more)")
        yield pos, op, body, length
        pos = body + length
    if data[-len(MAGIC):] != MAGIC:
        raise BagDamaged(f"{name} is truncated at byte {len(data)} (no closing magic: "
                         f"the recorder did not close it; try python -m metrics_recorder recover)")


def _chunk_records(data: bytes, body: int, offset: int, name: str) -> bytes:
    (size,) = struct.unpack_from("<Q", data, body + 16)
    (text_len,) = struct.unpack_from("<I", data, body + 28)
    compression = data[body + 32: body + 32 + text_len]
    (records_len,) = struct.unpack_from("<Q", data, body + 32 + text_len)
    start = body + 40 + text_len
    if compression != b"":  # the recorder never compresses (docs/performance.md)
        raise BagDamaged(f"{name}: the chunk at byte {offset} has compression {compression!r}, "
                         f"which this check does not read")
    records = data[start: start + records_len]
    if len(records) != size:
        raise BagDamaged(f"{name}: the chunk at byte {offset} holds {len(records)} bytes of "
                         f"records, not the {size} it declares")
    return records


def _channel(records: bytes, body: int) -> tuple[int, str]:
    """(id, topic) of a Channel record: id uint16, schema id uint16, topic (uint32 + text)."""
    channel, _, topic_len = struct.unpack_from("<HHI", records, body)
    return channel, records[body + 8: body + 8 + topic_len].decode()


def _channel_schema(records: bytes, body: int) -> int:
    return struct.unpack_from("<H", records, body + 2)[0]


def _schema(records: bytes, body: int) -> tuple[int, bytes]:
    """(id, data) of a Schema record: id uint16, name and encoding (uint32 + text each),
    data (uint32 + bytes): the message definition a reader decodes with."""
    (schema,) = struct.unpack_from("<H", records, body)
    pos = body + 2
    for _ in range(2):   # name, encoding
        pos += 4 + struct.unpack_from("<I", records, pos)[0]
    (size,) = struct.unpack_from("<I", records, pos)
    return schema, records[pos + 4: pos + 4 + size]


def layout(data: bytes, name: str) -> Layout:
    chunks, data_end, footer, channels, schema_of, schemas = [], -1, -1, {}, {}, []
    for pos, op, body, _ in _records(data, name):
        if op == CHUNK:
            chunks.append((pos, _chunk_records(data, body, pos, name)))
        elif op == DATA_END:
            data_end = pos
        elif op == FOOTER:
            footer = pos
        elif op == CHANNEL:
            channel, topic = _channel(data, body)
            channels[channel] = topic
            schema_of[channel] = _channel_schema(data, body)
        elif op == SCHEMA:
            schemas.append(_schema(data, body))
    if data_end < 0 or footer < 0:
        raise BagDamaged(f"{name} has no {'data end' if data_end < 0 else 'footer'} record "
                         f"(truncated?)")
    (summary_start,) = struct.unpack_from("<Q", data, footer + RECORD_HEAD)
    return Layout(chunks, data_end, footer, summary_start, channels, schema_of, schemas)


def _summary_crc(data: bytes | bytearray, where: Layout) -> int:
    if where.summary_start == 0:
        return 0
    return zlib.crc32(data[where.summary_start: where.footer + RECORD_HEAD + 16])


def seal(path: Path) -> None:
    """Write every CRC into a closed MCAP file (in place)."""
    data = bytearray(Path(path).read_bytes())
    where = layout(bytes(data), Path(path).name)
    for offset, records in where.chunks:
        struct.pack_into("<I", data, offset + RECORD_HEAD + CHUNK_CRC_AT, zlib.crc32(records))
    # After the chunk CRCs, which are part of the data section.
    struct.pack_into("<I", data, where.data_end + RECORD_HEAD, zlib.crc32(data[: where.data_end]))
    struct.pack_into("<I", data, where.footer + RECORD_HEAD + 16, _summary_crc(data, where))
    with open(path, "r+b") as f:
        f.write(data)


def check_regular(path: Path) -> None:
    """BagDamaged unless path is a regular file: a FIFO or /dev/zero would block or never
    end, a folder is not a bag file."""
    if not Path(path).is_file():
        raise BagDamaged(f"{path}: not a regular file (a device, a FIFO or a folder?); "
                         f"expected a bag's MCAP file")


def read_mcap(path: Path) -> bytes:
    """The bytes of an MCAP file that is a regular file (check_regular); BagDamaged (one
    line, naming its size) when this process cannot hold them (an 8 GiB sparse file under
    ulimit -v raised MemoryError)."""
    check_regular(path)
    try:
        return Path(path).read_bytes()
    except MemoryError:
        size = Path(path).stat().st_size
        raise BagDamaged(f"{path}: {size / 2**30:.1f} GiB, more than this process can hold "
                         f"to check it (a bag of quadsil's is about 3.4 MB for 20 s at "
                         f"100 Hz); a foreign or sparse file?") from None


def digest(data: bytes) -> str:
    """The SHA-256 of a bag file's bytes, as the manifest keeps it (hex)."""
    return hashlib.sha256(data).hexdigest()


def check_bound(path: Path, data: bytes, expected: str | None) -> None:
    """BagDamaged unless data (the bytes of path) has the digest its run's manifest keeps;
    None (a run recorded before digests were kept) passes."""
    if expected is not None and digest(data) != expected:
        raise BagDamaged(f"{path}: not this run's bag: its SHA-256 {digest(data)[:12]}... "
                         f"differs from the manifest's {expected[:12]}... (replaced, by "
                         f"another run's bag?)")


def verify(path: Path, data: bytes | None = None) -> Layout:
    """Raise BagDamaged naming the first CRC that disagrees, or a truncation; else the
    file's layout (data: the file's bytes, when the caller has read them already).

    A file whose CRCs are all zero (a bag recorded before they were written) passes:
    there is nothing to check it against.
    """
    path = Path(path)
    data = read_mcap(path) if data is None else data
    name = str(path)
    where = layout(data, name)
    for offset, records in where.chunks:
        (stored,) = struct.unpack_from("<I", data, offset + RECORD_HEAD + CHUNK_CRC_AT)
        if stored and stored != zlib.crc32(records):
            raise BagDamaged(f"{name}: the chunk at byte {offset} fails its CRC "
                             f"(the bag was changed after it was written)")
    (stored,) = struct.unpack_from("<I", data, where.data_end + RECORD_HEAD)
    if stored and stored != zlib.crc32(data[: where.data_end]):
        raise BagDamaged(f"{name}: the data section (bytes 0-{where.data_end}) fails its CRC "
                         f"(the bag was changed after it was written)")
    (stored,) = struct.unpack_from("<I", data, where.footer + RECORD_HEAD + 16)
    if stored and stored != _summary_crc(data, where):
        raise BagDamaged(f"{name}: the summary section (from byte {where.summary_start}) fails "
                         f"its CRC (the bag was changed after it was written)")
    return where


_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time


def scan_messages(data: bytes, where: Layout, topics: set[str] | None):
    """(topic, log time ns, payload) of every message on topics (None: all), in file order.

    The fast twin of rosbags' reader for the bags quadsil writes (chunks uncompressed,
    channels before their messages): a walk over the records layout() found. Raises
    BagDamaged for a message whose channel was never declared.
    """
    channels = dict(where.channels)
    for op, records, body, length in _inner_records(where):
        if op == MESSAGE:
            channel, _, log_time, _ = _MESSAGE_HEAD.unpack_from(records, body)
            if channel not in channels:
                raise BagDamaged(f"a message on channel {channel}, which no Channel "
                                 f"record declares")
            if topics is None or channels[channel] in topics:
                yield channels[channel], log_time, records[body + 22: body + length]
        elif op == CHANNEL:
            channel, topic = _channel(records, body)
            channels[channel] = topic


def _inner_records(where: Layout):
    """(opcode, the chunk's records, body offset, body length) of each record in the chunks."""
    for _, records in where.chunks:
        pos = 0
        while pos < len(records):
            op = records[pos]
            (length,) = struct.unpack_from("<Q", records, pos + 1)
            yield op, records, pos + RECORD_HEAD, length
            pos += RECORD_HEAD + length


def payload_crc(t_ns: int, data: bytes | memoryview, crc: int = 0) -> int:
    """A topic's running CRC-32 over each message's log time and bytes, in order: what the
    recorder keeps as it writes and the read-back recomputes."""
    return zlib.crc32(data, zlib.crc32(t_ns.to_bytes(8, "little"), crc))


@dataclass(frozen=True)
class Written:
    """What a recorder wrote, per topic: messages, their payload_crc, the schema's data."""

    counts: dict[str, int]
    crcs: dict[str, int]
    schemas: dict[str, bytes]


def read_back(path: Path) -> Written:
    """What a closed MCAP file holds, after its CRCs are checked (BagDamaged for a truncated
    or changed file): per topic its messages, their payload_crc and its schema's data (b""
    when its copies differ)."""
    path = Path(path)
    data = read_mcap(path)
    where = verify(path, data)
    counts: dict[str, int] = {}
    crcs: dict[str, int] = {}
    for topic, log_time, payload in scan_messages(data, where, None):
        counts[topic] = counts.get(topic, 0) + 1
        crcs[topic] = payload_crc(log_time, payload, crcs.get(topic, 0))
    return Written(counts, crcs, _schemas_by_topic(where))


def _schemas_by_topic(where: Layout) -> dict[str, bytes]:
    """Each topic's schema data, from every Schema copy (in the chunks and the summary);
    b"" for a topic whose copies differ or that has none."""
    topic_of, schema_of, copies = dict(where.channels), dict(where.schema_of), {}
    for schema, text in where.schemas:
        copies.setdefault(schema, set()).add(bytes(text))
    for op, records, body, _ in _inner_records(where):
        if op == CHANNEL:
            channel, topic = _channel(records, body)
            topic_of[channel], schema_of[channel] = topic, _channel_schema(records, body)
        elif op == SCHEMA:
            schema, text = _schema(records, body)
            copies.setdefault(schema, set()).add(bytes(text))
    out = {}
    for channel, topic in topic_of.items():
        found = copies.get(schema_of.get(channel), set())
        out[topic] = next(iter(found)) if len(found) == 1 else b""
    return out


def read_back_problem(path: Path, written: Written) -> str:
    """'' when the file holds exactly what was written, else why not: per topic the same
    number of messages, the same bytes at the same times (payload_crc), and its schema
    (the message definition) as it was registered. The CRCs of the file are filled in as
    it closes, so they vouch only for what was on disk then: bytes overwritten in place
    during the run had matching CRCs."""
    try:
        found = read_back(path)
    except (OSError, BagDamaged) as err:
        return f"the closed bag does not read back: {err}"
    wrong = [f"{topic} {found.counts.get(topic, 0)} of {n}"
             for topic, n in sorted(written.counts.items()) if found.counts.get(topic, 0) != n]
    if wrong:
        return f"the closed bag holds other counts than were written: {', '.join(wrong)}"
    changed = [topic for topic, crc in sorted(written.crcs.items())
               if found.crcs.get(topic, 0) != crc]
    if changed:
        return (f"the closed bag's messages are not the bytes that were written on "
                f"{', '.join(changed)} (changed on disk during the run?)")
    bad = [topic for topic, text in sorted(written.schemas.items())
           if found.schemas.get(topic) != text]
    return (f"the closed bag's message definitions are not the ones written for "
            f"{', '.join(bad)} (changed on disk during the run?)") if bad else ""
