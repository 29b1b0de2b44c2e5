"""Rebuild a readable bag from what a killed recorder left on disk (pure, no rclpy).

The recorder writes MCAP in chunks of one simulated second (bag.CHUNK_SPAN_NS), and the
index and metadata.yaml only on close. A recorder killed with SIGKILL leaves the complete
chunks readable: this reads them in order, stops at the first incomplete record, and
writes them into a new, closed bag. The unreadable tail (at most one chunk) is what is lost.
"""

from __future__ import annotations

import os
import shutil
import struct
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from quad_contract import integrity
from metrics_recorder.bag import BagRecorder
from quad_contract.runfolder import BAG_DIGEST, BAG_DIR, RUN_LOCK, read_manifest, run_is_live, write_manifest

PARTIAL_DIR = "bag.partial"
BUILDING_DIR = ".recovering"  # the new bag is written here first


def salvage(mcap_path: Path) -> tuple[dict[str, str], list[tuple[str, int, bytes]]]:
    """Topic types and (topic, time ns, data) of every message in complete, intact chunks.

    Chunk CRCs are checked, so a damaged chunk ends the salvage like a torn one.
    """
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    found: list[tuple[str, int, bytes]] = []
    integrity.check_regular(mcap_path)
    with open(mcap_path, "rb") as f:
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, schemas[record.schema_id])
                elif isinstance(record, Message):
                    found.append((channels[record.channel_id][0], record.log_time, record.data))
        except (McapError, EOFError, ValueError, KeyError, struct.error):
            # the first torn or damaged record (struct.error: cut inside a chunk's
            # message index): everything before it is intact
            pass
    return dict(channels.values()), found


def recover(run_dir: Path) -> dict[str, int]:
    """Replace RUN/bag by a closed bag of what survived; the original goes to bag.partial.

    Refuses a run that is still live, and a bag that is closed and whole. The new bag is
    built beside the old one first, so a failure (a full disk) leaves the run as it was.
    """
    run_dir = Path(run_dir)
    bag_dir = run_dir / BAG_DIR
    if run_is_live(run_dir):
        raise ValueError(f"{run_dir} is still running (its orchestrator or recorder holds "
                         f"{RUN_LOCK}); recover a run once it has ended")
    mcaps = sorted(bag_dir.glob("*.mcap"))
    if not mcaps:
        raise FileNotFoundError(f"no .mcap file in {bag_dir}")
    if (bag_dir / "metadata.yaml").exists():
        try:
            integrity.verify(mcaps[0])
        except integrity.BagDamaged:
            pass  # closed once, damaged or cut since: salvage what is intact
        else:
            raise ValueError(f"{bag_dir} is closed and intact; nothing to recover")
    partial = run_dir / PARTIAL_DIR
    if partial.exists():
        raise ValueError(f"{partial} exists already (an earlier recover?); move it away first")
    types, found = salvage(mcaps[0])
    if not found:
        raise ValueError(f"{mcaps[0]} holds no complete chunk; nothing to recover")
    building = run_dir / BUILDING_DIR
    shutil.rmtree(building, ignore_errors=True)
    try:
        bag = BagRecorder(building / BAG_DIR, types)
        try:
            for topic, t_ns, data in found:
                bag.write(topic, t_ns, data)
        finally:
            bag.close()
    except OSError as err:
        shutil.rmtree(building, ignore_errors=True)
        raise ValueError(f"could not write the recovered bag in {building}: {err.strerror}; "
                         f"{bag_dir} is as it was") from None
    os.rename(bag_dir, partial)
    os.rename(building / BAG_DIR, bag_dir)
    building.rmdir()
    try:
        manifest = read_manifest(run_dir)  # the early manifest keeps the scenario and seed
    except (OSError, ValueError):
        manifest = {}
    manifest.update(status="recovered", message_counts=bag.counts, bag=BAG_DIR,
                    **{BAG_DIGEST: integrity.digest(integrity.read_mcap(bag_dir / bag.mcap_path.name))},
                    recovered_from=PARTIAL_DIR)
    write_manifest(run_dir, manifest)
    return bag.counts
