"""Rebuild a readable bag from what a killed recorder left on disk (pure, no rclpy).

rosbags writes MCAP in chunks of 1 MiB (about 850 control steps of the base topics,
8.5 s of simulated time at 100 Hz) and the index and metadata.yaml only on close. A
recorder killed with SIGKILL leaves the complete chunks readable: this reads them
in order, stops at the first incomplete record, and writes them into a new, closed bag.
The unreadable tail (at most one chunk) is what is lost.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from metrics_recorder.bag import BAG_DIR, BagRecorder, read_manifest, write_manifest

PARTIAL_DIR = "bag.partial"


def salvage(mcap_path: Path) -> tuple[dict[str, str], list[tuple[str, int, bytes]]]:
    """Topic types and (topic, time ns, data) of every message in complete chunks."""
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    found: list[tuple[str, int, bytes]] = []
    with open(mcap_path, "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, schemas[record.schema_id])
                elif isinstance(record, Message):
                    found.append((channels[record.channel_id][0], record.log_time, record.data))
        except (McapError, EOFError, ValueError):
            pass  # the first torn record: everything before it is intact
    return dict(channels.values()), found


def recover(run_dir: Path) -> dict[str, int]:
    """Replace RUN/bag by a closed bag of what survived; the original goes to bag.partial."""
    run_dir = Path(run_dir)
    bag_dir = run_dir / BAG_DIR
    if (bag_dir / "metadata.yaml").exists():
        raise ValueError(f"{bag_dir} was closed properly; nothing to recover")
    mcaps = sorted(bag_dir.glob("*.mcap"))
    if not mcaps:
        raise FileNotFoundError(f"no .mcap file in {bag_dir}")
    types, found = salvage(mcaps[0])
    partial = run_dir / PARTIAL_DIR
    shutil.move(str(bag_dir), str(partial))
    bag = BagRecorder(bag_dir, types)
    try:
        for topic, t_ns, data in found:
            bag.write(topic, t_ns, data)
    finally:
        bag.close()
    try:
        manifest = read_manifest(run_dir)
    except (OSError, ValueError):
        manifest = {}
    manifest.update(status="recovered", message_counts=bag.counts, bag=BAG_DIR,
                    recovered_from=PARTIAL_DIR)
    write_manifest(run_dir, manifest)
    return bag.counts
