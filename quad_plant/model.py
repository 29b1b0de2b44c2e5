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
from typing import NamedTuple

import numpy as np

from quad_contract.vehicle import (QuadParams, relative_rotor_speed, rotor_speeds,
                                   rotor_speeds_many, wrench_from_rotor_speeds, wrench_many)

STATE_SIZE = 12  # x, y, z, vx, vy, vz, roll, pitch, yaw and the three Euler-angle rates


def _derivative(s: list[float], u: tuple[float, float, float, float], w_r: float,
                p: QuadParams) -> list[float]:
    # Plain floats: a 12-state RK4 with NumPy would spend its time in per-call overhead.
    return _equations(s, u, w_r, p, math.cos, math.sin)


def _equations(s, u, w_r, p: QuadParams, cos, sin) -> list:
    """Eqs. 17-22 (21 mended), written once for floats (math's cos and sin) and for
    columns of runs (NumPy's)."""
    _, _, _, vx, vy, vz, roll, pitch, yaw, droll, dpitch, dyaw = s
    u1, u2, u3, u4 = u
    ix, iy, iz, jr = p.inertia_x, p.inertia_y, p.inertia_z, p.rotor_inertia
    cf, sf = cos(roll), sin(roll)
    ct, st = cos(pitch), sin(pitch)
    cp, sp = cos(yaw), sin(yaw)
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
    The result equals ``step_reference`` bit for bit; this form is faster.
    """
    w = rotor_speeds(u, p)
    u1, u2, u3, u4 = (float(v) for v in wrench_from_rotor_speeds(w, p))
    w_r = relative_rotor_speed(w)
    ix, iy, iz, jr = p.inertia_x, p.inertia_y, p.inertia_z, p.rotor_inertia
    # The input-only terms of Eqs. 17-22, computed once per control period in the
    # exact operation order of _derivative, so every rounding stays the same.
    held = _HeldTerms(u1 / p.mass, p.gravity, u2 / ix, (iy - iz) / ix, w_r * jr / ix,
                      u3 / iy, (iz - ix) / iy, w_r * jr / iy, u4 / iz, (ix - iy) / iz)
    return np.array(_rk4(tuple(float(v) for v in s), held, dt, substeps)), w


class _HeldTerms(NamedTuple):
    """The input-only terms of Eqs. 17-22 for one control period."""

    a: float    # U1 / m
    g: float
    c20: float  # U2 / Ix, then the two coefficients of Eq. 20
    k20: float
    r20: float
    c21: float  # Eq. 21
    k21: float
    r21: float
    c22: float  # Eq. 22
    k22: float


def _rk4(x: tuple[float, ...], held: _HeldTerms, dt: float, substeps: int) -> list[float]:
    # Unrolled on purpose: this loop is most of the plant's time on the lockstep's critical
    # path. Positions and angles integrate velocities and rates, so each of the 4 stages
    # evaluates only the 6 accelerations, written exactly as in _derivative.
    a, g, c20, k20, r20, c21, k21, r21, c22, k22 = held
    cos, sin = math.cos, math.sin
    h2, h6 = dt / 2, dt / 6
    px, py, pz, vx, vy, vz, r, t, y, dr, dt_, dy = x
    for _ in range(substeps):
        cf, sf, ct, st, cp, sp = cos(r), sin(r), cos(t), sin(t), cos(y), sin(y)
        ax1 = a * (cf * st * cp + sf * sp)
        ay1 = a * (st * sp * cf - sf * cp)
        az1 = -g + a * cf * ct
        ar1 = c20 + k20 * dy * dt_ + r20 * dt_
        at1 = c21 + k21 * dr * dy - r21 * dr
        ap1 = c22 + k22 * dt_ * dr
        vx2, vy2, vz2 = vx + h2 * ax1, vy + h2 * ay1, vz + h2 * az1
        r2, t2, y2 = r + h2 * dr, t + h2 * dt_, y + h2 * dy
        dr2, dt2, dy2 = dr + h2 * ar1, dt_ + h2 * at1, dy + h2 * ap1

        cf, sf, ct, st, cp, sp = cos(r2), sin(r2), cos(t2), sin(t2), cos(y2), sin(y2)
        ax2 = a * (cf * st * cp + sf * sp)
        ay2 = a * (st * sp * cf - sf * cp)
        az2 = -g + a * cf * ct
        ar2 = c20 + k20 * dy2 * dt2 + r20 * dt2
        at2 = c21 + k21 * dr2 * dy2 - r21 * dr2
        ap2 = c22 + k22 * dt2 * dr2
        vx3, vy3, vz3 = vx + h2 * ax2, vy + h2 * ay2, vz + h2 * az2
        r3, t3, y3 = r + h2 * dr2, t + h2 * dt2, y + h2 * dy2
        dr3, dt3, dy3 = dr + h2 * ar2, dt_ + h2 * at2, dy + h2 * ap2

        cf, sf, ct, st, cp, sp = cos(r3), sin(r3), cos(t3), sin(t3), cos(y3), sin(y3)
        ax3 = a * (cf * st * cp + sf * sp)
        ay3 = a * (st * sp * cf - sf * cp)
        az3 = -g + a * cf * ct
        ar3 = c20 + k20 * dy3 * dt3 + r20 * dt3
        at3 = c21 + k21 * dr3 * dy3 - r21 * dr3
        ap3 = c22 + k22 * dt3 * dr3
        vx4, vy4, vz4 = vx + dt * ax3, vy + dt * ay3, vz + dt * az3
        r4, t4, y4 = r + dt * dr3, t + dt * dt3, y + dt * dy3
        dr4, dt4, dy4 = dr + dt * ar3, dt_ + dt * at3, dy + dt * ap3

        cf, sf, ct, st, cp, sp = cos(r4), sin(r4), cos(t4), sin(t4), cos(y4), sin(y4)
        ax4 = a * (cf * st * cp + sf * sp)
        ay4 = a * (st * sp * cf - sf * cp)
        az4 = -g + a * cf * ct
        ar4 = c20 + k20 * dy4 * dt4 + r20 * dt4
        at4 = c21 + k21 * dr4 * dy4 - r21 * dr4
        ap4 = c22 + k22 * dt4 * dr4

        px = px + h6 * (vx + 2 * vx2 + 2 * vx3 + vx4)
        py = py + h6 * (vy + 2 * vy2 + 2 * vy3 + vy4)
        pz = pz + h6 * (vz + 2 * vz2 + 2 * vz3 + vz4)
        r = r + h6 * (dr + 2 * dr2 + 2 * dr3 + dr4)
        t = t + h6 * (dt_ + 2 * dt2 + 2 * dt3 + dt4)
        y = y + h6 * (dy + 2 * dy2 + 2 * dy3 + dy4)
        vx = vx + h6 * (ax1 + 2 * ax2 + 2 * ax3 + ax4)
        vy = vy + h6 * (ay1 + 2 * ay2 + 2 * ay3 + ay4)
        vz = vz + h6 * (az1 + 2 * az2 + 2 * az3 + az4)
        dr = dr + h6 * (ar1 + 2 * ar2 + 2 * ar3 + ar4)
        dt_ = dt_ + h6 * (at1 + 2 * at2 + 2 * at3 + at4)
        dy = dy + h6 * (ap1 + 2 * ap2 + 2 * ap3 + ap4)
    return [px, py, pz, vx, vy, vz, r, t, y, dr, dt_, dy]


def step_reference(s: np.ndarray, u: np.ndarray, p: QuadParams, dt: float, substeps: int
                   ) -> tuple[np.ndarray, np.ndarray]:
    """``step`` written straight from _derivative and the RK4 formula: the specification
    that ``step`` is tested against, bit for bit."""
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


def step_disturbed(s: np.ndarray, u: np.ndarray, p: QuadParams, dt: float, substeps: int,
                   drag: np.ndarray, air: np.ndarray, force: np.ndarray, torque: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """``step_reference`` with the disturbance terms of quad_plant.disturbances added.

    drag (3,) N s/m per world axis, air (3,) m/s world, force (3,) N world and torque
    (3,) N m body are held over the interval; the drag uses each stage's velocity. With
    all of them zero it is step_reference's arithmetic plus zeros (tests hold it equal
    to step to rounding)."""
    w = rotor_speeds(u, p)
    u_eff = tuple(float(v) for v in wrench_from_rotor_speeds(w, p))
    w_r = relative_rotor_speed(w)
    c = [float(v) for v in drag]
    wind = [float(v) for v in air]
    f = [float(v) for v in force]
    angular = [float(torque[0]) / p.inertia_x, float(torque[1]) / p.inertia_y,
               float(torque[2]) / p.inertia_z]

    def derivative(x: list[float]) -> list[float]:
        d = _derivative(x, u_eff, w_r, p)  # type: ignore[arg-type]
        for i in range(3):
            d[3 + i] += (c[i] * (wind[i] - x[3 + i]) + f[i]) / p.mass
            d[9 + i] += angular[i]
        return d

    x = [float(v) for v in s]
    h2, h6 = dt / 2, dt / 6
    for _ in range(substeps):
        k1 = derivative(x)
        k2 = derivative([a + h2 * b for a, b in zip(x, k1)])
        k3 = derivative([a + h2 * b for a, b in zip(x, k2)])
        k4 = derivative([a + dt * b for a, b in zip(x, k3)])
        x = [a + h6 * (b1 + 2 * b2 + 2 * b3 + b4)
             for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
    return np.array(x), w


def external_force(s: np.ndarray, drag: np.ndarray, air: np.ndarray, force: np.ndarray
                   ) -> np.ndarray:
    """(3,) N, world: the drag of the air on the state s plus the set force."""
    return np.asarray(drag) * (np.asarray(air) - np.asarray(s[3:6])) + np.asarray(force)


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


# N runs at once (the batch engine): a state is (12, N), one run per column, an input
# (4, N), the vehicle a stacked QuadParams (quad_contract.vehicle.stack_vehicles). The
# plain twins are step and divergence; tests/test_batch.py holds them equal.

def step_many(x: np.ndarray, u: np.ndarray, p: QuadParams, dt: float, substeps: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """``step`` of N runs: x (12, N), u (4, N) held for substeps RK4 steps of dt s.

    Returns the new states (12, N) and the rotor speeds (4, N) rad/s used. Equal to
    ``step`` run by run to a few ulps (the same terms, in another order);
    quad_plant.jit.step_many is its compiled twin, equal to the bit.
    """
    w = rotor_speeds_many(u, p)
    u1, u2, u3, u4 = wrench_many(w, p)
    w_r = -w[0] + w[1] - w[2] + w[3]
    ix, iy, iz, jr = p.inertia_x, p.inertia_y, p.inertia_z, p.rotor_inertia
    held = _HeldRows(u1 / p.mass, p.gravity, np.array([u2 / ix, u3 / iy, u4 / iz]),
                     np.array([(iy - iz) / ix, (iz - ix) / iy, (ix - iy) / iz]),
                     np.array([w_r * jr / ix, -(w_r * jr / iy)]))
    z = np.ascontiguousarray(np.asarray(x, float)[_TO_ROWS])
    return _rk4_many(z, held, dt, substeps)[_FROM_ROWS], w


class _HeldRows(NamedTuple):
    """_HeldTerms of N runs, grouped so that each term of Eqs. 17-22 is one NumPy call."""

    a: np.ndarray          # (N,) U1 / m
    g: np.ndarray          # (N,)
    torque: np.ndarray     # (3, N) U2/Ix, U3/Iy, U4/Iz
    coriolis: np.ndarray   # (3, N) the coefficients of Eqs. 20, 21 (mended) and 22
    gyro: np.ndarray       # (2, N) w_r J_R/Ix and -w_r J_R/Iy


# The batch integrates [position, angles, velocity, rates], so that the kinematic half of
# the derivative is one block: 8 of the 12 rows in 1 call.
_TO_ROWS = np.r_[0:3, 6:9, 3:6, 9:12]
_FROM_ROWS = np.argsort(_TO_ROWS)


def _rk4_many(z: np.ndarray, held: _HeldRows, dt: float, substeps: int) -> np.ndarray:
    # Into preallocated buffers: at a few hundred runs NumPy's time goes to calls, not
    # arithmetic, so every term is one call on a block of rows (88 calls a substep).
    n = z.shape[1]
    k, stage = np.empty((4, 12, n)), np.empty((12, n))
    scratch = (np.empty((6, n)), np.empty((5, n)), np.empty((2, n)), np.empty(n))
    for _ in range(substeps):
        _derivative_many(z, held, k[0], scratch)
        np.multiply(k[0], dt / 2, out=stage)
        stage += z
        _derivative_many(stage, held, k[1], scratch)
        np.multiply(k[1], dt / 2, out=stage)
        stage += z
        _derivative_many(stage, held, k[2], scratch)
        np.multiply(k[2], dt, out=stage)
        stage += z
        _derivative_many(stage, held, k[3], scratch)
        k[1] += k[2]
        k[1] *= 2
        k[1] += k[0]
        k[1] += k[3]
        k[1] *= dt / 6
        z += k[1]
    return z


_SIGNS = np.array([[1.0], [-1.0]])


def _derivative_many(z: np.ndarray, held: _HeldRows, out: np.ndarray, scratch: tuple) -> None:
    """Eqs. 17-22 (21 mended) of (12, N) states in the batch's row order, into out."""
    trig, rates, pair, cs = scratch
    out[0:6] = z[6:12]
    np.cos(z[3:6], out=trig[0:3])            # cos roll, pitch, yaw
    np.sin(z[3:6], out=trig[3:6])            # sin roll, pitch, yaw
    np.multiply(trig[0], trig[4], out=cs)    # cos roll sin pitch
    np.multiply(trig[2::3], cs, out=out[6:8])  # cos yaw, sin yaw times it
    np.multiply(trig[5::-3], trig[3], out=pair)  # sin yaw, cos yaw times sin roll
    pair *= _SIGNS
    out[6:8] += pair
    out[6:8] *= held.a                       # Eqs. 17, 18
    np.multiply(trig[0], trig[1], out=out[8])
    out[8] *= held.a
    out[8] -= held.g                         # Eq. 19
    rates[0:3] = z[9:12]                     # droll, dpitch, dyaw, droll, dpitch
    rates[3:5] = z[9:11]
    np.multiply(rates[1:4], rates[2:5], out=out[9:12])
    out[9:12] *= held.coriolis
    out[9:12] += held.torque
    np.multiply(held.gyro, rates[1::-1], out=pair)
    out[9:11] += pair                        # Eqs. 20-22


def divergence_many(x: np.ndarray, max_tilt: np.ndarray, min_altitude: np.ndarray
                    ) -> np.ndarray:
    """Which of N runs' states (12, N) ``divergence`` would name: a (N,) bool mask."""
    with np.errstate(invalid="ignore"):
        return (~np.all(np.isfinite(x), axis=0) | (np.abs(x[6]) > max_tilt)
                | (np.abs(x[7]) > max_tilt) | (x[2] < min_altitude))


def step_disturbed_many(x: np.ndarray, u: np.ndarray, p: QuadParams, dt: float, substeps: int,
                        drag: np.ndarray, air: np.ndarray, force: np.ndarray,
                        torque: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``step_disturbed`` of N runs: x (12, N), u (4, N); drag, air, force, torque (3, N),
    as step_disturbed takes them per run (zeros for a run without). Its plain twin is
    step_disturbed run by run (tests/test_batch.py holds them equal to rounding)."""
    w = rotor_speeds_many(u, p)
    u_eff = wrench_many(w, p)
    w_r = -w[0] + w[1] - w[2] + w[3]
    angular = np.array([torque[0] / p.inertia_x, torque[1] / p.inertia_y,
                        torque[2] / p.inertia_z])

    def derivative(s: np.ndarray) -> np.ndarray:
        d = _derivative_columns(s, u_eff, w_r, p)
        d[3:6] += (drag * (air - s[3:6]) + force) / p.mass
        d[9:12] += angular
        return d

    s = np.array(x, float)
    h2, h6 = dt / 2, dt / 6
    for _ in range(substeps):
        k1 = derivative(s)
        k2 = derivative(s + h2 * k1)
        k3 = derivative(s + h2 * k2)
        k4 = derivative(s + dt * k3)
        s = s + h6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s, w


def _derivative_columns(s: np.ndarray, u: np.ndarray, w_r: np.ndarray, p: QuadParams
                        ) -> np.ndarray:
    """_derivative of (12, N) states: the same equations on columns."""
    return np.array(_equations(s, u, w_r, p, np.cos, np.sin))
