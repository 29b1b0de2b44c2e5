"""Writing a run's bag and manifest (pure, no rclpy).

Messages arrive already serialized (CDR); they are written as they are, stamped with
their simulated header time, so the bag is the run's record in simulated time.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

BAG_DIR = "bag"
MANIFEST = "manifest.json"


class BagRecorder:
    """A rosbag2 bag (version 9, MCAP) with one connection per topic."""

    def __init__(self, path: Path, topic_types: dict[str, str]) -> None:
        self.path = Path(path)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        typestore = get_typestore(Stores.ROS2_JAZZY)
        self._connections = {topic: self._writer.add_connection(topic, msgtype,
                                                                typestore=typestore)
                             for topic, msgtype in topic_types.items()}
        self.counts = {topic: 0 for topic in topic_types}
        self.last_ns: dict[str, int] = {}
        self.newest_ns: dict[str, int] = {}  # the latest stamp, whatever came in after it
        self.closed = False

    def write(self, topic: str, t_ns: int, data: bytes | memoryview) -> None:
        self._writer.write(self._connections[topic], t_ns, data)
        self.counts[topic] += 1
        self.last_ns[topic] = t_ns
        if t_ns > self.newest_ns.get(topic, -1):
            self.newest_ns[topic] = t_ns

    def close(self) -> None:
        """Finish the file; only a closed MCAP file is readable. Safe to call twice."""
        if not self.closed:
            self.closed = True
            self._writer.close()


def write_manifest(run_dir: Path, manifest: dict[str, Any]) -> Path:
    """Write manifest.json atomically (a reader never sees half a file)."""
    path = Path(run_dir) / MANIFEST
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)
    return path


def read_manifest(run_dir: Path) -> dict[str, Any]:
    return json.loads((Path(run_dir) / MANIFEST).read_text())
