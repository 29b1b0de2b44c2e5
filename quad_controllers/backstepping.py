"""Backstepping law, Eqs. 41-65 and Table 4 (pure, no rclpy).

As printed, except where a printed form cannot be what was simulated (each is derived
in docs/controllers.md and tested in tests/test_controllers.py):

* z7 = z_d - z (Eq. 57 prints z - z_d, which makes Eq. 65 a positive position feedback;
  Eq. 59's dV = z7 (dz_d - dz) only holds for z_d - z), and z8 = dz - dz_d - a7 z7.
* In Eqs. 50-52 the cancellation terms use the model coefficients (Iy - Iz)/Ix, J_R/Ix,
  (Iz - Ix)/Iy, J_R/Iy, (Ix - Iy)/Iz that Eq. 49 names a1, a2, ..., not the gains a1..a8
  of Table 4 that share those names. The pitch gyro term has the sign of the plant's.
* The printed factors Ix/l, Iy/l (Eqs. 50, 51) are kept although the plant (Eq. 20)
  applies U2/Ix: the attitude loops then run 1/l = 4.3 times stiffer than Eq. 49 assumes.

References are steps, so their derivatives are taken as zero. The gyroscopic w_r is the
law's estimate from its own previous command (Eq. 13 mixing, Eq. 11), since rotor speeds
are not part of the state the law reads.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from quad_controllers.base import Measurement, tilt_cos
from quad_contract.vehicle import QuadParams, hover_input, rotor_speeds_many
from quad_contract.references import Reference
from quad_contract.frames import wrap_angle
from quad_contract.params import Param

PARAMS = [
    Param("backstepping.roll", [8.6, 6.9], "(a1, a2) of Table 4", "1/s", length=2, low=0.0),
    Param("backstepping.pitch", [8.1, 3.9], "(a3, a4) of Table 4", "1/s", length=2, low=0.0),
    Param("backstepping.yaw", [8.4, 4.1], "(a5, a6) of Table 4", "1/s", length=2, low=0.0),
    Param("backstepping.altitude", [1.4, 5.9], "(a7, a8) of Table 4", "1/s", length=2, low=0.0),
    Param("backstepping.min_tilt_cos", 0.1, "floor on cos(roll) cos(pitch) in Eq. 65", "",
          strictly_positive=True, high=1.0),
]


class Backstepping:
    PARAMS = PARAMS
    BATCHED = True  # quad_controllers.base.ControlLaw: the same code over many runs

    def __init__(self, gains: dict[str, Any], vehicle: QuadParams) -> None:
        self.a1, self.a2 = gains["backstepping.roll"]
        self.a3, self.a4 = gains["backstepping.pitch"]
        self.a5, self.a6 = gains["backstepping.yaw"]
        self.a7, self.a8 = gains["backstepping.altitude"]
        self.min_tilt_cos = gains["backstepping.min_tilt_cos"]
        self.v = vehicle
        self._last = hover_input(vehicle)

    def compute(self, m: Measurement, r: Reference) -> np.ndarray:
        v = self.v
        ix, iy, iz, jr, arm = v.inertia_x, v.inertia_y, v.inertia_z, v.rotor_inertia, v.arm_length
        roll, pitch, yaw = m.euler
        droll, dpitch, dyaw = m.euler_rates
        w = rotor_speeds_many(self._last, v)
        w_r = -w[0] + w[1] - w[2] + w[3]  # Eq. 11

        z1 = wrap_angle(r.roll - roll)
        z2 = droll - self.a1 * z1
        z3 = wrap_angle(r.pitch - pitch)
        z4 = dpitch - self.a3 * z3
        z5 = wrap_angle(r.yaw - yaw)
        z6 = dyaw - self.a5 * z5
        z7 = r.altitude - m.position[2]
        z8 = m.velocity[2] - self.a7 * z7

        u2 = ix / arm * (z1 - (iy - iz) / ix * dpitch * dyaw - jr / ix * dpitch * w_r
                         - self.a1 * (z2 + self.a1 * z1) - self.a2 * z2)
        u3 = iy / arm * (z3 - (iz - ix) / iy * droll * dyaw + jr / iy * droll * w_r
                         - self.a3 * (z4 + self.a3 * z3) - self.a4 * z4)
        u4 = iz * (z5 - (ix - iy) / iz * droll * dpitch
                   - self.a5 * (z6 + self.a5 * z5) - self.a6 * z6)
        u1 = v.mass / tilt_cos(m, self.min_tilt_cos) * (
            z7 + v.gravity - self.a7 * (z8 + self.a7 * z7) - self.a8 * z8)
        self._last = np.array([u1, u2, u3, u4])
        return self._last.copy()


def lyapunov_value(m: Measurement, r: Reference, gains: dict[str, Any]) -> float:
    """Sum over the four loops of V = z_odd^2/2 + z_even^2/2 (Eqs. 47 and 62)."""
    a1, _ = gains["backstepping.roll"]
    a3, _ = gains["backstepping.pitch"]
    a5, _ = gains["backstepping.yaw"]
    a7, _ = gains["backstepping.altitude"]
    z = []
    for err, rate, a in ((r.roll - m.euler[0], m.euler_rates[0], a1),
                         (r.pitch - m.euler[1], m.euler_rates[1], a3),
                         (r.yaw - m.euler[2], m.euler_rates[2], a5),
                         (r.altitude - m.position[2], m.velocity[2], a7)):
        z += [err, rate - a * err]
    return 0.5 * float(np.dot(z, z))
