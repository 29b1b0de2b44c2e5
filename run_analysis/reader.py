"""Reading a run's bag back into arrays (pure, no rclpy; works on any later day).

``load_run(run_dir)`` gives the recorded signals on the lockstep time base, in the
paper's variables: Euler angles from the state quaternion, world velocity, the
reference, the controller output, the noise and the applied wrench. In lockstep each
step's command carries the step's stamp; in the stepped and wallclock clock modes a
command carries its sender's stamp, so row k holds the newest command, noise and applied
wrench recorded at or before t_k (bag time, simulated), a zero-order hold.
"""

from __future__ import annotations

import contextlib
import functools
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError
from rosbags.typesys import Stores, get_typestore

from quad_contract import integrity
from quad_contract.runfolder import (ARRAY_ENGINES, BAG_DIR, SIGNALS_FILE, bag_digest_of, engine_of,
                                     read_manifest)
from quad_contract.stepping import LOCKSTEP
from quad_contract import cdr, frames, topics
from run_analysis.columns import ARRAYS


@functools.cache
def _typestore() -> Any:
    """rosbags' Jazzy types, for the plain reader only: building them costs every process
    that imports this module 0.2 s, the run's CLI too, and the fast path never needs them."""
    return get_typestore(Stores.ROS2_JAZZY)


@contextlib.contextmanager
def open_bag(bag_dir: Path) -> Iterator[Reader]:
    """A rosbags Reader of a bag whose CRCs have been checked first.

    Parameters
    ----------
    bag_dir : path
        The bag folder (RUN/bag).

    Yields
    ------
    rosbags.rosbag2.Reader
        Open for the with block.

    Raises
    ------
    integrity.BagDamaged
        A damaged, truncated, foreign or unreadable bag (a ValueError, one line), never a
        rosbags traceback.
    """
    bag_dir = Path(bag_dir)
    for mcap_file in sorted(bag_dir.glob("*.mcap")):
        data = integrity.read_mcap(mcap_file)
        integrity.verify(mcap_file, data)
        integrity.check_bound(mcap_file, data, bag_digest_of(bag_dir))
    try:
        with Reader(bag_dir) as reader:
            yield reader
    except ReaderError as err:
        raise integrity.BagDamaged(f"{bag_dir}: {err}") from None


def messages(bag_dir: Path, topic_names: list[str] | None = None
             ) -> Iterator[tuple[str, int, Any]]:
    """The bag's messages, deserialized, in bag order.

    Parameters
    ----------
    bag_dir : path
        The bag folder.
    topic_names : list of str, optional
        Only these topics (default: every topic).

    Yields
    ------
    (str, int, object)
        Topic, bag time (ns of simulated time), the message (rosbags' Jazzy types).
    """
    with open_bag(bag_dir) as reader:
        conns = [c for c in reader.connections if topic_names is None or c.topic in topic_names]
        for conn, t_ns, raw in reader.messages(connections=conns):
            yield conn.topic, t_ns, _typestore().deserialize_cdr(raw, conn.msgtype)


def raw_messages(bag_dir: Path) -> dict[str, list[tuple[int, bytes]]]:
    """The bag's payload, topic by topic.

    Parameters
    ----------
    bag_dir : path
        The bag folder.

    Returns
    -------
    dict of str to list of (int, bytes)
        Per topic, the (bag time ns, serialized CDR bytes) sequence in time order: what two
        runs must share to be the same run, payload for payload.
    """
    out: dict[str, list[tuple[int, bytes]]] = {}
    for topic, t_ns, raw in _messages_of(bag_dir):
        out.setdefault(topic, []).append((t_ns, raw))
    for seq in out.values():
        seq.sort(key=lambda item: item[0])
    return out


def _state_row(data: bytes) -> tuple[int, list[float]]:
    sec, nanosec, pose, twist = cdr.decode_odometry(data)
    euler = frames.quaternion_to_euler(*pose[3:7])
    return (cdr.stamp_ns(sec, nanosec),
            [*pose[0:3], *frames.body_to_world(twist[0:3], *euler), *euler])


def _reference_row(data: bytes) -> tuple[int, list[float]]:
    sec, nanosec, _, pose = cdr.decode_pose_stamped(data)
    return cdr.stamp_ns(sec, nanosec), [*frames.quaternion_to_euler(*pose[3:7]), pose[2]]


def _rotor_row(data: bytes) -> tuple[int, list[float]]:
    sec, nanosec, _, _, velocity, _ = cdr.decode_joint_state(data)
    return cdr.stamp_ns(sec, nanosec), list(velocity)


def _wrench_row(data: bytes) -> tuple[int, list[float]]:
    sec, nanosec, _, (_, _, u1, u2, u3, u4) = cdr.decode_wrench(data)  # quad_contract.messages' layout
    return cdr.stamp_ns(sec, nanosec), [u1, u2, u3, u4]


# The signals analysis reads, decoded straight from their CDR bytes (quad_contract.cdr; the
# general deserializer is several times slower, and the analysis of a campaign reads
# every message of every run).
_ROWS = {topics.STATE: _state_row, topics.REFERENCE: _reference_row,
         topics.ROTOR_SPEEDS: _rotor_row, topics.WRENCH_COMMAND: _wrench_row,
         topics.WRENCH_NOISE: _wrench_row, topics.WRENCH_APPLIED: _wrench_row}
_COMMAND_PATH = (topics.WRENCH_COMMAND, topics.WRENCH_NOISE, topics.WRENCH_APPLIED)


@dataclass
class RunData:
    """Signals of one run; row k of every array is control step k (t[k] seconds)."""

    t: np.ndarray            # (K,) s
    position: np.ndarray     # (K, 3) m, world
    velocity: np.ndarray     # (K, 3) m/s, world
    euler: np.ndarray        # (K, 3) rad: roll, pitch, yaw
    reference: np.ndarray    # (K, 4): roll, pitch, yaw (rad), altitude (m)
    command: np.ndarray      # (K, 4): U1 (N), U2..U4 (N m), controller output
    noise: np.ndarray        # (K, 4), added by the injector
    applied: np.ndarray      # (K, 4), what the plant applied (before its limits)
    rotor_speeds: np.ndarray  # (K, 4) rad/s
    manifest: dict[str, Any]

    def axis(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """One degree of freedom's response and reference.

        Parameters
        ----------
        name : {"roll", "pitch", "yaw", "altitude"}
            The degree of freedom.

        Returns
        -------
        response, reference : (K,) ndarray
            rad for the angles, m for the altitude.

        Raises
        ------
        ValueError
            Another name (one line, naming the valid ones).
        """
        if name == "altitude":
            return self.position[:, 2], self.reference[:, 3]
        if name not in ("roll", "pitch", "yaw"):
            raise ValueError(f"axis {name!r}: expected one of roll, pitch, yaw, altitude")
        i = ("roll", "pitch", "yaw").index(name)
        return self.euler[:, i], self.reference[:, i]


def _scan_bag(bag_dir: Path, topic_names: set[str]) -> Iterator[tuple[str, int, bytes]]:
    """(topic, bag time ns, serialized message) on topic_names, CRCs checked first: the fast
    twin of raw reading through rosbags (_messages_of), for the bags quadsil writes."""
    files = sorted(Path(bag_dir).glob("*.mcap"))
    if not files:
        raise integrity.BagDamaged(f"{bag_dir}: no MCAP file (the recorder never opened "
                                   f"one, or it was removed)")
    for mcap_file in files:
        data = integrity.read_mcap(mcap_file)
        where = integrity.verify(mcap_file, data)
        integrity.check_bound(mcap_file, data, bag_digest_of(bag_dir))
        try:
            yield from integrity.scan_messages(data, where, topic_names)
        except integrity.BagDamaged as err:
            raise integrity.BagDamaged(f"{mcap_file}: {err}") from None


def _messages_of(bag_dir: Path, topic_names: set[str] | None = None
                ) -> Iterator[tuple[str, int, bytes]]:
    """The same as _scan_bag, through rosbags' reader (and the bag's metadata.yaml); every
    topic when topic_names is None."""
    with open_bag(bag_dir) as reader:
        conns = [c for c in reader.connections if topic_names is None or c.topic in topic_names]
        for conn, bag_ns, raw in reader.messages(connections=conns):
            yield conn.topic, bag_ns, bytes(raw)


def load_run(run_dir: Path, fast: bool = True) -> RunData:
    """The signals of a run folder (RUN_DIR/bag and RUN_DIR/manifest.json), as arrays.

    Parameters
    ----------
    run_dir : path
        The run folder.
    fast : bool, optional
        Read the MCAP file's records directly (_scan_bag, about twice as fast: rosbags
        parses every topic's QoS from metadata.yaml); False reads through rosbags. The
        two agree on every bag quadsil writes (tests/test_payloads.py).

    Returns
    -------
    RunData
        One row per control step: t (s), position (m), velocity (m/s), euler (rad),
        reference (rad, m), command, noise, applied (N, N m), rotor_speeds (rad/s).

    Raises
    ------
    integrity.BagDamaged
        A damaged, truncated or foreign bag (a ValueError, one line).
    """
    run_dir = Path(run_dir)
    manifest = read_manifest(run_dir)
    if engine_of(manifest) in ARRAY_ENGINES:
        return _read_signals(run_dir, manifest)
    held = manifest.get("clock_mode", LOCKSTEP) != LOCKSTEP
    rows: dict[str, dict[int, list[float]]] = {t: {} for t in _ROWS}
    for topic, bag_ns, raw in (_scan_bag if fast else _messages_of)(run_dir / BAG_DIR, set(_ROWS)):
        stamp, row = _ROWS[topic](raw)
        rows[topic][bag_ns if held and topic in _COMMAND_PATH else stamp] = row
    stamps = sorted(rows[topics.STATE])

    def table(topic: str, width: int) -> np.ndarray:
        if held and topic in _COMMAND_PATH:
            return _held(rows[topic], stamps, width)
        return np.array([rows[topic].get(t, [np.nan] * width) for t in stamps]).reshape(-1, width)

    state = table(topics.STATE, 9)
    return RunData(
        t=np.array(stamps) * 1e-9, position=state[:, 0:3], velocity=state[:, 3:6],
        euler=state[:, 6:9], reference=table(topics.REFERENCE, 4),
        command=table(topics.WRENCH_COMMAND, 4), noise=table(topics.WRENCH_NOISE, 4),
        applied=table(topics.WRENCH_APPLIED, 4), rotor_speeds=table(topics.ROTOR_SPEEDS, 4),
        manifest=manifest)


def write_signals(run_dir: Path, data: RunData) -> Path:
    """Store a simulated run's arrays, as a bag holds the graph's.

    Parameters
    ----------
    run_dir : path
        The run folder; RUN/signals.npz is written whole or not at all (a file beside it,
        then renamed).
    data : RunData
        The arrays (run_analysis.columns.ARRAYS).

    Returns
    -------
    Path
        RUN/signals.npz.
    """
    path = Path(run_dir) / SIGNALS_FILE
    tmp = path.with_name(f".{SIGNALS_FILE}.tmp")
    with open(tmp, "wb") as f:
        np.savez(f, **{name: getattr(data, name) for name in ARRAYS})
    tmp.replace(path)
    return path


def _read_signals(run_dir: Path, manifest: dict[str, Any]) -> RunData:
    """The arrays write_signals stored; ValueError (one line) when the file is missing or
    not one of ours."""
    path = Path(run_dir) / SIGNALS_FILE
    try:
        with np.load(path, allow_pickle=False) as arrays:
            return RunData(**{name: arrays[name] for name in ARRAYS}, manifest=manifest)
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise ValueError(f"{path}: a simulated run's signals are missing or damaged "
                         f"({type(err).__name__}: {err})") from None


def _held(rows: dict[int, list[float]], stamps: list[int], width: int) -> np.ndarray:
    """Row k: the newest row at or before stamps[k] (nan before the first)."""
    times = np.array(sorted(rows), dtype=np.int64)
    values = np.array([rows[t] for t in times]).reshape(-1, width)
    index = np.searchsorted(times, np.array(stamps, dtype=np.int64), side="right") - 1
    out = np.full((len(stamps), width), np.nan)
    out[index >= 0] = values[index[index >= 0]]
    return out
