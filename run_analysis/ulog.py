"""A run as a PX4 ULog file, for Flight Review and pyulog (pure, no rclpy).

ULog (docs.px4.io, "ULog File Format", version 1) is a header, then definitions (the
formats of the logged messages and key-value information), then data: each message a
uint16 size, a uint8 type and its bytes, little-endian, packed. A logged topic's payload
starts with ``uint64_t timestamp`` in microseconds.

What is written, under PX4's topic names and in PX4's frames (NED world, FRD body,
quad_contract.frames), one message per control step:

* ``vehicle_attitude``: q (FRD into NED, w x y z);
* ``vehicle_attitude_setpoint``: q_d, the reference's roll, pitch and yaw as a quaternion,
  and thrust_body (the command's U1 over the vehicle's full thrust, FRD: negative up);
* ``vehicle_angular_velocity``: xyz, the body rates (rad/s, FRD);
* ``vehicle_local_position``: x, y, z and vx, vy, vz (m, m/s, NED);
* ``vehicle_thrust_setpoint`` and ``vehicle_torque_setpoint``: the command normalised as
  PX4's are (thrust over the full thrust, torques over max_torque, FRD);
* ``actuator_motors``: control, each rotor's speed over max_rotor_speed (0 to 1).

A ULog holds PX4's field names, not its semantics: these are the bench's signals,
converted, and the file's info says so (``sys_name`` quadsil, ``ver_sw`` the run's
commit).
"""

from __future__ import annotations

import math
import struct
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from quad_contract import frames
from quad_contract.vehicle import QuadParams

MAGIC = b"ULog\x01\x12\x35"
VERSION = 1
FIELD_TYPES = {"uint64_t": "<u8", "float": "<f4", "uint8_t": "u1", "uint32_t": "<u4"}


def _message(kind: str, payload: bytes) -> bytes:
    """One ULog message: its size (uint16), its type (a letter) and its payload."""
    if len(payload) > 0xFFFF:
        raise ValueError(f"a ULog message holds at most 65535 bytes, not {len(payload)}")
    return struct.pack("<HB", len(payload), ord(kind)) + payload


def _format_text(name: str, fields: list[tuple[str, str, int]]) -> str:
    """A format message's text: ``name:type field;type[n] field;...``."""
    return name + ":" + "".join(f"{t}{f'[{n}]' if n > 1 else ''} {f};" for t, f, n in fields)


def _info(key_type: str, key: str, value: bytes) -> bytes:
    """An information message ('I'): ``type key`` and its value's bytes."""
    head = f"{key_type} {key}".encode()
    return _message("I", struct.pack("<B", len(head)) + head + value)


def _text_info(key: str, value: str) -> bytes:
    raw = value.encode()
    return _info(f"char[{len(raw)}]", key, raw)


def _topics_of(run: Any, vehicle: QuadParams) -> dict[str, tuple[list[tuple[str, str, int]],
                                                                 dict[str, np.ndarray]]]:
    """Each topic written: its fields (type, name, count) and their values, one row per
    control step, in PX4's frames and units."""
    t = np.asarray(run.t, float)
    k = len(t)
    euler, ref = np.asarray(run.euler, float), np.asarray(run.reference, float)
    attitude = np.array([frames.attitude_ned_frd(frames.euler_to_quaternion(*e)) for e in euler])
    wanted = np.array([frames.attitude_ned_frd(frames.euler_to_quaternion(*r[:3])) for r in ref])
    rates = np.array([frames.flu_to_frd(frames.euler_rates_to_body_rates(
        e[0], e[1], *d)) for e, d in zip(euler, _euler_rates(run))])
    position = np.array([frames.enu_to_ned(p) for p in np.asarray(run.position, float)])
    velocity = np.array([frames.enu_to_ned(v) for v in np.asarray(run.velocity, float)])
    command = np.asarray(run.command, float)
    thrust = np.zeros((k, 3))
    thrust[:, 2] = -command[:, 0] / vehicle.max_thrust
    torque = np.array([frames.flu_to_frd(u) for u in command[:, 1:4] / vehicle.max_torque])
    motors = np.asarray(run.rotor_speeds, float) / vehicle.max_rotor_speed
    stamps = {"timestamp": np.round(t * 1e6).astype(np.uint64)}
    sampled = {**stamps, "timestamp_sample": stamps["timestamp"]}
    return {
        "vehicle_attitude": (_fields(("timestamp_sample", "uint64_t", 1), ("q", "float", 4)),
                             {**sampled, "q": attitude}),
        "vehicle_attitude_setpoint": (_fields(("q_d", "float", 4), ("thrust_body", "float", 3)),
                                      {**stamps, "q_d": wanted, "thrust_body": thrust}),
        "vehicle_angular_velocity": (_fields(("timestamp_sample", "uint64_t", 1),
                                             ("xyz", "float", 3)), {**sampled, "xyz": rates}),
        "vehicle_local_position": (
            _fields(*((name, "float", 1) for name in ("x", "y", "z", "vx", "vy", "vz"))),
            {**stamps, **{n: position[:, i] for i, n in enumerate("xyz")},
             **{f"v{n}": velocity[:, i] for i, n in enumerate("xyz")}}),
        "vehicle_thrust_setpoint": (_fields(("timestamp_sample", "uint64_t", 1),
                                            ("xyz", "float", 3)), {**sampled, "xyz": thrust}),
        "vehicle_torque_setpoint": (_fields(("timestamp_sample", "uint64_t", 1),
                                            ("xyz", "float", 3)), {**sampled, "xyz": torque}),
        "actuator_motors": (_fields(("timestamp_sample", "uint64_t", 1), ("control", "float", 4)),
                            {**sampled, "control": motors}),
    }


def _fields(*rest: tuple[str, str, int]) -> list[tuple[str, str, int]]:
    """timestamp first, as ULog asks, then the topic's fields as (type, name, count)."""
    return [("uint64_t", "timestamp", 1), *((t, name, n) for name, t, n in rest)]


def _euler_rates(run: Any) -> np.ndarray:
    """Euler-angle rates (rad/s) by central differences of the recorded angles: a run's
    arrays (RunData) keep the angles, not the rates."""
    euler = np.unwrap(np.asarray(run.euler, float), axis=0)
    t = np.asarray(run.t, float)
    return np.gradient(euler, t, axis=0) if len(t) > 1 else np.zeros_like(euler)


def _payloads(fields: list[tuple[str, str, int]], values: dict[str, np.ndarray]) -> Iterable[bytes]:
    """Each row's packed bytes, in the format's field order."""
    dtype = np.dtype([(name, FIELD_TYPES[t], (n,)) if n > 1 else (name, FIELD_TYPES[t])
                      for t, name, n in fields])
    rows = np.zeros(len(values["timestamp"]), dtype=dtype)
    for _, name, _ in fields:
        rows[name] = values[name]
    raw = rows.tobytes()
    size = dtype.itemsize
    return (raw[i:i + size] for i in range(0, len(raw), size))


def write_ulog(path: Path, run: Any, vehicle: QuadParams | None = None) -> Path:
    """Write a run as a ULog file.

    Parameters
    ----------
    path : path
        The .ulg file to write (its folder must exist); written whole, then renamed.
    run : RunData
        A run's arrays (run_analysis.reader.load_run, or a Simulation's data).
    vehicle : QuadParams, optional
        Its vehicle, for the normalised setpoints and motor outputs (Table 1's by default).

    Returns
    -------
    Path
        The file written.
    """
    vehicle = vehicle or QuadParams()
    if not math.isfinite(vehicle.max_thrust) or vehicle.max_thrust <= 0:
        raise ValueError(f"vehicle: max thrust {vehicle.max_thrust} N, expected a number > 0")
    topics = _topics_of(run, vehicle)
    manifest = getattr(run, "manifest", {}) or {}
    parts = [MAGIC, struct.pack("<BQ", VERSION, 0),
             _message("B", bytes(16) + struct.pack("<3Q", 0, 0, 0)),
             _text_info("sys_name", "quadsil"), _text_info("ver_hw", "SITL"),
             _text_info("ver_sw", str(manifest.get("git_commit", "unknown"))),
             _text_info("quadsil_run", f"{manifest.get('noise', '?')} "
                                      f"{manifest.get('controller', '?')} seed "
                                      f"{manifest.get('seed', '?')}")]
    parts += [_message("F", _format_text(name, fields).encode()) for name, (fields, _) in topics.items()]
    for msg_id, name in enumerate(topics):
        parts.append(_message("A", struct.pack("<BH", 0, msg_id) + name.encode()))
    streams = [[_message("D", struct.pack("<H", msg_id) + row) for row in _payloads(*topics[name])]
               for msg_id, name in enumerate(topics)]
    for step in zip(*streams):   # in time order: each step's messages together
        parts.extend(step)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(b"".join(parts))
    tmp.replace(path)
    return path
