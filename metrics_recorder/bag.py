"""Writing a run's bag (pure, no rclpy).

Messages arrive already serialized (CDR); they are written as they are, stamped with
their simulated header time, so the bag is the run's record in simulated time.
"""

from __future__ import annotations

from pathlib import Path

from rosbags.interfaces import Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
# get_typestore imports the store's module on first use: 90 ms of CPU, for the types of
# every ROS 2 release it builds on. Imported with this module, it is already in a
# recorder forked from a preloaded orchestrator (quadsil/graph/forking.py).
from rosbags.typesys.stores import ros2_jazzy  # noqa: F401

from quad_contract import integrity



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

        from quad_contract.px4_types import message_definitions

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
        self.crcs = {topic: 0 for topic in topic_types}   # integrity.payload_crc, as written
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
        self.crcs[topic] = integrity.payload_crc(t_ns, data, self.crcs[topic])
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

    def written(self) -> integrity.Written:
        """What went into the bag: what its read-back must find (integrity.read_back)."""
        return integrity.Written(dict(self.counts), dict(self.crcs),
                                 {topic: c.msgdef.data.encode() for topic, c
                                  in self._connections.items()})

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
