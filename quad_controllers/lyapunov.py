"""Lyapunov-based law, Eqs. 33-35 and 39, Table 3 (pure, no rclpy).

Eqs. 33-35 are used as printed, including the factors Ix/l and Iy/l although the plant
applies U2/Ix (Eq. 20) rather than the (l/Ix) U2 of Eq. 32.

Eq. 39 is mended: as printed, U1 = -m/(c c) (z_d - z - g) - kz dz gives
ddz = (z - z_d) - (kz c c / m) dz, a positive position feedback, and Eq. 40 does not
follow from it. U1 = m/(c c) (z_d - z + g) - kz dz gives Eq. 40 exactly with the plant's
ddz = -g + c c U1/m (Eq. 19; Eq. 38 prints that term with the opposite sign).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from quad_controllers.base import Measurement, tilt_cos
from quad_contract.vehicle import QuadParams
from quad_contract.references import Reference
from quad_contract.frames import wrap_angle
from quad_contract.params import Param

PARAMS = [
    Param("lyapunov.kz", 2.15, "altitude damping k_z of Table 3", "N s/m", low=0.0),
    Param("lyapunov.k", [0.167, 0.168, 0.104], "(k1, k2, k3) of Table 3", "N m s/rad",
          length=3, low=0.0),
    Param("lyapunov.min_tilt_cos", 0.1, "floor on cos(roll) cos(pitch) in Eq. 39", "",
          strictly_positive=True, high=1.0),
]


class Lyapunov:
    PARAMS = PARAMS
    BATCHED = True  # quad_controllers.base.ControlLaw: the same code over many runs

    def __init__(self, gains: dict[str, Any], vehicle: QuadParams) -> None:
        self.kz = gains["lyapunov.kz"]
        self.k1, self.k2, self.k3 = gains["lyapunov.k"]
        self.min_tilt_cos = gains["lyapunov.min_tilt_cos"]
        self.v = vehicle

    def compute(self, m: Measurement, r: Reference) -> np.ndarray:
        v = self.v
        droll, dpitch, dyaw = m.euler_rates
        e_roll = wrap_angle(m.euler[0] - r.roll)
        e_pitch = wrap_angle(m.euler[1] - r.pitch)
        e_yaw = wrap_angle(m.euler[2] - r.yaw)
        u1 = (v.mass / tilt_cos(m, self.min_tilt_cos) * (r.altitude - m.position[2] + v.gravity)
              - self.kz * m.velocity[2])
        u2 = -v.inertia_x / v.arm_length * e_roll - self.k1 * droll       # Eq. 33
        u3 = -v.inertia_y / v.arm_length * e_pitch - self.k2 * dpitch     # Eq. 34
        u4 = -v.inertia_z * e_yaw - self.k3 * dyaw                         # Eq. 35
        return np.array([u1, u2, u3, u4])
