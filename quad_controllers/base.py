"""What a control law sees and returns (pure, no rclpy).

A law gets a ``Measurement`` built only from the state topic and a ``Reference`` from
the reference topic, and returns the paper's (U1, U2, U3, U4): collective thrust (N)
and body torques (N m). Laws never see plant internals.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, Sequence

import numpy as np

from quad_contract.vehicle import QuadParams
from quad_contract.references import Reference
from quad_contract import frames
from quad_contract.params import Param


@dataclass(frozen=True)
class Measurement:
    """State as a controller sees it (SI units, world z up, Z-Y-X Euler angles)."""

    t: float                               # s, simulated time of the state
    position: tuple[float, float, float]   # m, world
    velocity: tuple[float, float, float]   # m/s, world
    euler: tuple[float, float, float]      # rad: roll, pitch, yaw
    euler_rates: tuple[float, float, float]  # rad/s


def measurement_from_odometry(t: float, position: Sequence[float], orientation: Sequence[float],
                              velocity_body: Sequence[float], rates_body: Sequence[float]
                              ) -> Measurement:
    """Measurement from nav_msgs/Odometry fields (quaternion x, y, z, w; body-frame twist)."""
    roll, pitch, yaw = frames.quaternion_to_euler(*orientation)
    velocity = frames.body_to_world(velocity_body, roll, pitch, yaw)
    rates = frames.body_rates_to_euler_rates(roll, pitch, *rates_body)
    return Measurement(t, tuple(position), velocity, (roll, pitch, yaw), rates)  # type: ignore[arg-type]


def measurement_from_state(t: float, s: Sequence[float]) -> Measurement:
    """Measurement straight from a plant state vector (for core-only closed loops)."""
    return Measurement(t, (s[0], s[1], s[2]), (s[3], s[4], s[5]), (s[6], s[7], s[8]),
                       (s[9], s[10], s[11]))


class ControlLaw(Protocol):
    """Interface every law (built-in or plug-in) implements.

    A law that sets ``BATCHED = True`` also computes many runs at once, for the batch
    engine: then every number it is given is a NumPy array over the runs, (N,) where a
    run has a float. Its gains hold each scalar as an (N,) array and each list of k numbers
    as a (k, N) array (texts stay one text: the runs of a batch share them); the vehicle's
    fields are (N,) arrays (quad_contract.vehicle.stack_vehicles); the measurement's and
    reference's fields are (N,) arrays (``t`` stays the batch's one float); and compute
    returns (4, N). Written with NumPy's elementwise functions (np.maximum, not max;
    np.where, not if), one class serves both. A law without it runs run by run there.
    """

    PARAMS: list[Param]
    BATCHED: bool  # optional; False when absent

    def __init__(self, gains: dict[str, Any], vehicle: QuadParams) -> None: ...

    def compute(self, m: Measurement, r: Reference) -> np.ndarray:
        """(U1, U2, U3, U4) for this measurement and reference."""


def tilt_cos(m: Measurement, floor: float) -> float:
    """cos(roll) cos(pitch), floored so the thrust compensation stays finite (per run, for
    a batch)."""
    return np.maximum(np.cos(m.euler[0]) * np.cos(m.euler[1]), floor)
