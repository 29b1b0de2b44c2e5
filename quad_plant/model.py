"""Nonlinear OS4 quadrotor model of the paper (Eqs. 9-22, Table 1); pure, no rclpy.

State vector ``s`` (12,), world positions and velocities, Z-Y-X Euler angles and their
rates, as in Eqs. 17-22::

    s = [x, y, z, vx, vy, vz, roll, pitch, yaw, droll, dpitch, dyaw]
         m  m  m  m/s m/s m/s  rad   rad    rad  rad/s  rad/s   rad/s

Input ``u`` (4,) is the paper's (U1, U2, U3, U4): collective thrust along body z (N) and
body torques about x, y, z (N m), Eq. 12.

Two corrections to the printed Eqs. 20-21, both required for a rigid body (see
docs/controllers.md, "Errata", and tests/test_plant_model.py):

* Eq. 21's Coriolis term is ((Iz - Ix)/Iy) droll*dyaw (Euler's equation for the y axis),
  not dpitch*dyaw as printed: only the former conserves rotational kinetic energy.
* The gyroscopic rotor terms are antisymmetric, +w_r J_R/Ix dpitch in roll (as printed)
  and -w_r J_R/Iy droll in pitch: gyroscopic torque does no work. With the paper's
  w_r = -w1 + w2 - w3 + w4 and Eq. 12's yaw-torque signs, this is the sign a rotor
  angular momentum of -J_R w_r along body z produces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

STATE_SIZE = 12
STATE_NAMES = (
    "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "droll", "dpitch", "dyaw",
)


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

    def hover_rotor_speed(self) -> float:
        """Rotor speed (rad/s) at which four rotors carry the weight."""
        return math.sqrt(self.mass * self.gravity / (4 * self.thrust_coeff))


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


def _derivative(s: list[float], u: tuple[float, float, float, float], w_r: float,
                p: QuadParams) -> list[float]:
    # Plain floats: a 12-state RK4 with NumPy would spend its time in per-call overhead.
    _, _, _, vx, vy, vz, roll, pitch, yaw, droll, dpitch, dyaw = s
    u1, u2, u3, u4 = u
    ix, iy, iz, jr = p.inertia_x, p.inertia_y, p.inertia_z, p.rotor_inertia
    cf, sf = math.cos(roll), math.sin(roll)
    ct, st = math.cos(pitch), math.sin(pitch)
    cp, sp = math.cos(yaw), math.sin(yaw)
    a = u1 / p.mass
    return [
        vx, vy, vz,
        a * (cf * st * cp + sf * sp),                                        # Eq. 17
        a * (st * sp * cf - sf * cp),                                        # Eq. 18
        -p.gravity + a * cf * ct,                                            # Eq. 19
        droll, dpitch, dyaw,
        u2 / ix + (iy - iz) / ix * dyaw * dpitch + w_r * jr / ix * dpitch,  # Eq. 20
        u3 / iy + (iz - ix) / iy * droll * dyaw - w_r * jr / iy * droll,    # Eq. 21, mended
        u4 / iz + (ix - iy) / iz * dpitch * droll,                          # Eq. 22
    ]


def derivative(s: np.ndarray, u_applied: np.ndarray, w_r: float, p: QuadParams) -> np.ndarray:
    """ds/dt of Eqs. 17-22 for a state s and the wrench the rotors actually produce."""
    u = tuple(float(v) for v in u_applied)
    return np.array(_derivative([float(v) for v in s], u, w_r, p))  # type: ignore[arg-type]


def step(s: np.ndarray, u: np.ndarray, p: QuadParams, dt: float, substeps: int
         ) -> tuple[np.ndarray, np.ndarray]:
    """Advance the state by ``substeps`` fixed RK4 steps of ``dt`` seconds under input u.

    u is held for the whole interval (zero-order hold over one control period): it is
    limited, mixed to rotor speeds, clipped, and the wrench the clipped rotors produce
    drives Eqs. 17-22. Returns the new state and the rotor speeds (rad/s) used.
    """
    w = rotor_speeds(u, p)
    u_eff = tuple(float(v) for v in wrench_from_rotor_speeds(w, p))
    w_r = relative_rotor_speed(w)
    x = [float(v) for v in s]
    h2, h6 = dt / 2, dt / 6
    for _ in range(substeps):
        k1 = _derivative(x, u_eff, w_r, p)  # type: ignore[arg-type]
        k2 = _derivative([a + h2 * b for a, b in zip(x, k1)], u_eff, w_r, p)  # type: ignore[arg-type]
        k3 = _derivative([a + h2 * b for a, b in zip(x, k2)], u_eff, w_r, p)  # type: ignore[arg-type]
        k4 = _derivative([a + dt * b for a, b in zip(x, k3)], u_eff, w_r, p)  # type: ignore[arg-type]
        x = [a + h6 * (b1 + 2 * b2 + 2 * b3 + b4)
             for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
    return np.array(x), w


def hover_input(p: QuadParams) -> np.ndarray:
    """The input that holds a level vehicle in place: (m g, 0, 0, 0)."""
    return np.array([p.mass * p.gravity, 0.0, 0.0, 0.0])


def divergence(s: np.ndarray, max_tilt: float, min_altitude: float) -> str:
    """Why the state counts as diverged ('' if it does not): non-finite, tilt or altitude."""
    if not np.all(np.isfinite(s)):
        return "state is not finite"
    for name, angle in (("roll", s[6]), ("pitch", s[7])):
        if abs(angle) > max_tilt:
            return f"|{name}| = {abs(angle):.3f} rad > {max_tilt:.4g} rad"
    if s[2] < min_altitude:
        return f"altitude {s[2]:.2f} m < {min_altitude:g} m"
    return ""
