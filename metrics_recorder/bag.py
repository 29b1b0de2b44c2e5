"""Writing a run's bag and manifest (pure, no rclpy).

Messages arrive already serialized (CDR); they are written as they are, stamped with
their simulated header time, so the bag is the run's record in simulated time.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
from pathlib import Path
from typing import Any

from rosbags.interfaces import Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from metrics_recorder import integrity
from quadsil.contract import locks

BAG_DIR = "bag"
MANIFEST = "manifest.json"
RUN_LOCK = "run.lock"  # held (shared) by the orchestrator and the recorder while a run lives


# A chunk ends at each whole second of bag time (simulated), on /clock: what a recorder
# that dies or a disk that fills can lose (rosbag2 promises "only the last chunk").
CHUNK_SPAN_NS = 1_000_000_000
CHUNK_CLOCK = "/clock"

ROS_DISTRO = "jazzy"  # the message definitions the bag carries (Stores.ROS2_JAZZY)


def bag_typestore(msgtypes=()):
    """ROS 2 Jazzy's types, and px4_msgs' (their .msg text) when a run records them."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    if any(t.startswith("px4_msgs/") for t in msgtypes):
        from rosbags.typesys import get_types_from_msg

        from quadsil.px4_msgs_build import message_definitions

        for name, text in message_definitions().items():
            typestore.register(get_types_from_msg(text, f"px4_msgs/msg/{name}"))
    return typestore


class BagRecorder:
    """A rosbag2 bag (version 9, MCAP) with one connection per topic.

    offered_qos: per topic, the QoS its publishers offered, as rosbag2 records it, so that
    `ros2 bag play` republishes with it (a topic without one gets the player's default).
    """

    def __init__(self, path: Path, topic_types: dict[str, str],
                 offered_qos: dict[str, Qos] | None = None) -> None:
        self.path = Path(path)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        typestore = bag_typestore(topic_types.values())
        offered = offered_qos or {}
        self._connections = {topic: self._writer.add_connection(
            topic, msgtype, typestore=typestore,
            offered_qos_profiles=[offered[topic]] if topic in offered else [])
            for topic, msgtype in topic_types.items()}
        self.counts = {topic: 0 for topic in topic_types}
        self.last_ns: dict[str, int] = {}
        self.newest_ns: dict[str, int] = {}  # the latest stamp, whatever came in after it
        self.closed = False
        self.next_cut_ns = CHUNK_SPAN_NS

    def write(self, topic: str, t_ns: int, data: bytes | memoryview) -> None:
        if topic == CHUNK_CLOCK and t_ns >= self.next_cut_ns:
            self.cut_chunk()
            self.next_cut_ns = (t_ns // CHUNK_SPAN_NS + 1) * CHUNK_SPAN_NS
        self._writer.write(self._connections[topic], t_ns, data)
        self.counts[topic] += 1
        self.last_ns[topic] = t_ns
        if t_ns > self.newest_ns.get(topic, -1):
            self.newest_ns[topic] = t_ns

    def cut_chunk(self) -> None:
        """End the pending chunk and put it on disk: a recorder that dies or a disk that
        fills loses at most the pending one. rosbags ends a chunk at 1 MiB only (8.5 s of a
        default run) and offers no setting, so this calls its MCAP writer's own close_chunk."""
        storage = self._writer.storage
        if storage is not None and storage.chunk.bio.tell():
            storage.close_chunk()
            storage.bio.flush()

    @property
    def mcap_path(self) -> Path:
        return self.path / f"{self.path.name}.mcap"  # rosbags' name for it

    def close(self) -> None:
        """Finish the file and fill in its CRCs; only a closed MCAP file is readable.

        Safe to call twice."""
        if not self.closed:
            self.closed = True
            self._writer.close()
            integrity.seal(self.mcap_path)
            # rosbags writes its own name as the distribution; the copy inside the MCAP
            # file keeps it (changing it there would move every record after it).
            metadata = self.path / "metadata.yaml"
            metadata.write_text(metadata.read_text().replace(
                "ros_distro: rosbags", f"ros_distro: {ROS_DISTRO}", 1))


MANIFEST_RESERVE = 16384  # bytes the early manifest keeps, so that a full disk can still take the last one


def write_manifest(run_dir: Path, manifest: dict[str, Any], reserve: int = 0) -> Path:
    """Write manifest.json atomically (a reader never sees half a file).

    reserve: pad the file to that many bytes (JSON allows trailing spaces). When the disk
    is full, a manifest that fits into the file already there overwrites it in place.
    """
    path = Path(run_dir) / MANIFEST
    text = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    text += " " * max(0, reserve - len(text.encode()))
    tmp = path.with_suffix(".json.tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        if err.errno != errno.ENOSPC or not path.exists() or path.stat().st_size < len(text.encode()):
            raise
        with open(path, "r+b") as f:  # blocks already allocated: no new space needed
            data = text.encode()
            f.write(data + b" " * (path.stat().st_size - len(data)))
    return path


def hold_run(run_dir: Path) -> int:
    """Mark the run as live for as long as the returned descriptor stays open."""
    fd = os.open(Path(run_dir) / RUN_LOCK, os.O_CREAT | os.O_RDWR | os.O_CLOEXEC, 0o644)
    fcntl.flock(fd, fcntl.LOCK_SH)
    return fd


def run_is_live(run_dir: Path) -> bool:
    """True while a process of the run (orchestrator or recorder) holds it."""
    return locks.held(Path(run_dir) / RUN_LOCK)


def run_folder(path: Path) -> Path:
    """A run folder, given the run folder or its bag folder."""
    path = Path(path)
    return path.parent if path.name == BAG_DIR and (path.parent / MANIFEST).is_file() else path


BAG_DIGEST = "bag_sha256"  # the manifest's key: the SHA-256 of RUN/bag/bag.mcap, once closed


def bag_digest_of(bag_dir: Path) -> str | None:
    """The digest the run's manifest keeps for bag_dir's MCAP file; None if it keeps none
    (no manifest beside it, a run still live, a bag recorded before digests were kept)."""
    run_dir = Path(bag_dir).parent
    if not (run_dir / MANIFEST).is_file():
        return None
    try:
        return read_manifest(run_dir).get(BAG_DIGEST)
    except ValueError:
        return None  # a broken manifest is its reader's to report


def read_manifest(run_dir: Path) -> dict[str, Any]:
    """RUN/manifest.json; ValueError (one line) when it is a folder, not a regular file, not
    JSON or not an object (FileNotFoundError when there is none)."""
    path = Path(run_dir) / MANIFEST
    if path.exists() and not path.is_file():
        raise ValueError(f"{path}: not a regular file (a folder?); expected a run's manifest")
    try:
        manifest = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not a run's manifest (JSON): {err}") from None
    if not isinstance(manifest, dict):
        raise ValueError(f"{path}: not a run's manifest: a JSON object expected, got "
                         f"{type(manifest).__name__}")
    return manifest
