"""The OS4 vehicle (Table 1, SI units): its constants, their parameter specs and its rotor
mixing (Eqs. 11-13); pure, no rclpy.

Shared knowledge: the plant simulates this vehicle, the model-based controllers and the
flight-stack bridges model it (a controller section may override the values to study
model mismatch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Sequence

import numpy as np

from quad_contract.params import Param


@dataclass(frozen=True)
class QuadParams:
    """Physical constants of Table 1 (SI units).

    thrust_coeff is 3.13e-5 N s^2: Table 1 prints "3.13", which would put the hover
    rotor speed sqrt(m g / 4 b) at 0.7 rad/s instead of 226 rad/s.
    max_torque limits each of U2, U3, U4 before mixing (Table 1's t_max).
    """

    mass: float = 0.65
    gravity: float = 9.81
    arm_length: float = 0.23
    thrust_coeff: float = 3.13e-5
    drag_coeff: float = 7.5e-7
    inertia_x: float = 7.5e-3
    inertia_y: float = 7.5e-3
    inertia_z: float = 1.3e-2
    rotor_inertia: float = 6.5e-5
    max_rotor_speed: float = 1000.0
    max_torque: float = 0.15

    @property
    def max_thrust(self) -> float:
        """N, all four rotors at max_rotor_speed (Eq. 9 summed)."""
        return 4 * self.thrust_coeff * self.max_rotor_speed ** 2


def rotor_speeds(u: np.ndarray, p: QuadParams) -> np.ndarray:
    """Rotor speeds (rad/s, (4,)) for the input u: torque limit, Eq. 13, clip to [0, w_max]."""
    u1 = float(u[0])
    t = p.max_torque
    u2, u3, u4 = (min(max(float(v), -t), t) for v in u[1:4])
    b, d, bl = p.thrust_coeff, p.drag_coeff, p.thrust_coeff * p.arm_length
    w_sq = (
        u1 / (4 * b) + u3 / (2 * bl) - u4 / (4 * d),
        u1 / (4 * b) - u2 / (2 * bl) + u4 / (4 * d),
        u1 / (4 * b) - u3 / (2 * bl) - u4 / (4 * d),
        u1 / (4 * b) + u2 / (2 * bl) + u4 / (4 * d),
    )
    w_max = p.max_rotor_speed
    return np.array([min(math.sqrt(max(v, 0.0)), w_max) for v in w_sq])


def wrench_from_rotor_speeds(w: np.ndarray, p: QuadParams) -> np.ndarray:
    """Eq. 12: (U1, U2, U3, U4) produced by rotor speeds w (rad/s)."""
    s1, s2, s3, s4 = (float(v) ** 2 for v in w)
    b, d, bl = p.thrust_coeff, p.drag_coeff, p.thrust_coeff * p.arm_length
    return np.array([
        b * (s1 + s2 + s3 + s4),
        bl * (s4 - s2),
        bl * (s1 - s3),
        d * (-s1 + s2 - s3 + s4),
    ])


def relative_rotor_speed(w: np.ndarray) -> float:
    """Eq. 11: w_r = -w1 + w2 - w3 + w4 (rad/s)."""
    return float(-w[0] + w[1] - w[2] + w[3])


def hover_input(p: QuadParams) -> np.ndarray:
    """The input that holds a level vehicle in place: (m g, 0, 0, 0); (4, N) when p is
    stacked."""
    thrust = p.mass * p.gravity
    return np.array([thrust, 0.0 * thrust, 0.0 * thrust, 0.0 * thrust])


# Many runs at once (the batch engine): each quantity is a row, each run a column, so an
# input is (4, N) and a vehicle is a QuadParams whose fields are (N,) arrays.

def stack_vehicles(vehicles: Sequence[QuadParams]) -> QuadParams:
    """One QuadParams for N runs: each field the (N,) array of the runs' values."""
    return QuadParams(**{f.name: np.array([getattr(v, f.name) for v in vehicles])
                         for f in fields(QuadParams)})


def rotor_speeds_many(u: np.ndarray, p: QuadParams) -> np.ndarray:
    """``rotor_speeds`` of N runs: u (4, N), p stacked (``stack_vehicles``); (4, N) rad/s.

    Also of one run (u (4,), p plain), to the bit: a law that serves both calls this."""
    t = p.max_torque
    u1 = u[0]
    u2, u3, u4 = np.clip(u[1:4], -t, t)
    b, d, bl = p.thrust_coeff, p.drag_coeff, p.thrust_coeff * p.arm_length
    w_sq = np.array([
        u1 / (4 * b) + u3 / (2 * bl) - u4 / (4 * d),
        u1 / (4 * b) - u2 / (2 * bl) + u4 / (4 * d),
        u1 / (4 * b) - u3 / (2 * bl) - u4 / (4 * d),
        u1 / (4 * b) + u2 / (2 * bl) + u4 / (4 * d),
    ])
    return np.minimum(np.sqrt(np.maximum(w_sq, 0.0)), p.max_rotor_speed)


def wrench_many(w: np.ndarray, p: QuadParams) -> np.ndarray:
    """``wrench_from_rotor_speeds`` of N runs: w (4, N) rad/s, p stacked; (4, N)."""
    s1, s2, s3, s4 = w * w
    b, d, bl = p.thrust_coeff, p.drag_coeff, p.thrust_coeff * p.arm_length
    return np.array([b * (s1 + s2 + s3 + s4), bl * (s4 - s2), bl * (s1 - s3),
                     d * (-s1 + s2 - s3 + s4)])



_D = QuadParams()

# Shared by the plant and the model-based controllers (the '/**' section of a scenario);
# a controller section may override them to study model mismatch.
# Bounds that keep a vehicle physical: a 1 g to 1 t craft, 1 mm to 10 m arms. Outside
# them a run once ended finished at an altitude of 1.2e299 m (mass 1e-300) or crashed the
# plant with a math domain error (inertia_x 1e-300).
VEHICLE_PARAMS = [
    Param("mass", _D.mass, "vehicle mass m", "kg", low=1e-3, high=1e3),
    Param("gravity", _D.gravity, "gravitational acceleration g", "m/s^2", low=0.1,
          high=100.0),
    Param("arm_length", _D.arm_length, "arm length l", "m", low=1e-3, high=10.0),
    Param("thrust_coeff", _D.thrust_coeff, "rotor thrust coefficient b (Table 1's 3.13 is 3.13e-5)",
          "N s^2", low=1e-12, high=1.0),
    Param("drag_coeff", _D.drag_coeff, "rotor drag coefficient d", "N m s^2", low=1e-15,
          high=1.0),
    Param("inertia_x", _D.inertia_x, "moment of inertia Ix", "kg m^2", low=1e-9,
          high=1e3),
    Param("inertia_y", _D.inertia_y, "moment of inertia Iy", "kg m^2", low=1e-9,
          high=1e3),
    Param("inertia_z", _D.inertia_z, "moment of inertia Iz", "kg m^2", low=1e-9,
          high=1e3),
    Param("rotor_inertia", _D.rotor_inertia, "rotor inertia J_R", "kg m^2", low=0.0, high=1.0),
    Param("max_rotor_speed", _D.max_rotor_speed, "rotor speed limit w_max", "rad/s",
          low=1.0, high=1e5),
    Param("max_torque", _D.max_torque, "limit on each body torque U2..U4 (Table 1's t_max)", "N m",
          low=1e-6, high=1e4),
]

def quad_params(values: dict[str, Any]) -> QuadParams:
    """QuadParams from resolved parameter values (extra keys ignored)."""
    return QuadParams(**{f.name: float(values[f.name]) for f in fields(QuadParams)})
