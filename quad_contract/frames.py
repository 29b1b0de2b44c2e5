"""Frame and attitude conversions (pure, no rclpy).

Conventions (REP 103): the world frame is ENU-like with z up, the body frame is FLU
(x forward, y left, z up). Attitude is the paper's Z-Y-X Euler sequence
(yaw psi, then pitch theta, then roll phi), so the body-to-world rotation is
Rz(psi) Ry(theta) Rx(phi), the transpose of the paper's Eq. 5.

The paper's model (Eqs. 20-22) is written in Euler-angle rates; ROS messages carry body
rates (p, q, r). Eqs. 6-7 convert between them. Flight stacks (PX4, its ULog) work in
NED (world) and FRD (body): enu_to_ned, flu_to_frd and attitude_ned_frd convert.
"""

from __future__ import annotations

import math
from typing import Sequence

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # (x, y, z, w), the order of geometry_msgs/Quaternion


def euler_to_quaternion(roll: float, pitch: float, yaw: float) -> Quat:
    """Z-Y-X Euler angles (rad) to a unit quaternion (x, y, z, w)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def quaternion_to_euler(x: float, y: float, z: float, w: float) -> Vec3:
    """Unit quaternion (x, y, z, w) to Z-Y-X Euler angles (rad); pitch in [-pi/2, pi/2]."""
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def body_to_world_matrix(roll: float, pitch: float, yaw: float) -> tuple[Vec3, Vec3, Vec3]:
    """Rows of Rz(yaw) Ry(pitch) Rx(roll); its third column is the bracket of Eqs. 17-19."""
    cf, sf = math.cos(roll), math.sin(roll)
    ct, st = math.cos(pitch), math.sin(pitch)
    cp, sp = math.cos(yaw), math.sin(yaw)
    return (
        (cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf),
        (sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf),
        (-st, ct * sf, ct * cf),
    )


def world_to_body(vec: Sequence[float], roll: float, pitch: float, yaw: float) -> Vec3:
    """Express a world-frame vector in the body frame (R^T v)."""
    r = body_to_world_matrix(roll, pitch, yaw)
    return (
        r[0][0] * vec[0] + r[1][0] * vec[1] + r[2][0] * vec[2],
        r[0][1] * vec[0] + r[1][1] * vec[1] + r[2][1] * vec[2],
        r[0][2] * vec[0] + r[1][2] * vec[1] + r[2][2] * vec[2],
    )


def body_to_world(vec: Sequence[float], roll: float, pitch: float, yaw: float) -> Vec3:
    """Express a body-frame vector in the world frame (R v)."""
    r = body_to_world_matrix(roll, pitch, yaw)
    return (
        r[0][0] * vec[0] + r[0][1] * vec[1] + r[0][2] * vec[2],
        r[1][0] * vec[0] + r[1][1] * vec[1] + r[1][2] * vec[2],
        r[2][0] * vec[0] + r[2][1] * vec[1] + r[2][2] * vec[2],
    )


def body_rates_to_euler_rates(roll: float, pitch: float, p: float, q: float, r: float) -> Vec3:
    """Eqs. 6-7: body rates (p, q, r) in rad/s to Euler-angle rates; singular at pitch = +-pi/2."""
    cf, sf = math.cos(roll), math.sin(roll)
    tt, sec = math.tan(pitch), 1.0 / math.cos(pitch)
    return (
        p + tt * sf * q + tt * cf * r,
        cf * q - sf * r,
        sec * sf * q + sec * cf * r,
    )


def euler_rates_to_body_rates(
    roll: float, pitch: float, droll: float, dpitch: float, dyaw: float
) -> Vec3:
    """Inverse of Eqs. 6-7: Euler-angle rates in rad/s to body rates (p, q, r)."""
    cf, sf = math.cos(roll), math.sin(roll)
    ct, st = math.cos(pitch), math.sin(pitch)
    return (
        droll - st * dyaw,
        cf * dpitch + sf * ct * dyaw,
        -sf * dpitch + cf * ct * dyaw,
    )


def wrap_angle(angle: float) -> float:
    """Wrap an angle (rad) to [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def flu_to_frd(v: Sequence[float]) -> Vec3:
    """A body vector from REP 103's FLU (forward, left, up) to aerospace FRD (forward,
    right, down), as flight stacks use it; its own inverse."""
    return (v[0], -v[1], -v[2])


frd_to_flu = flu_to_frd


# --- NED and FRD, the flight stacks' frames ---

_S = 0.5 ** 0.5
Q_ENU_TO_NED = (_S, _S, 0.0, 0.0)   # x, y, z, w: pi about (1, 1, 0)/sqrt(2)
Q_FLU_TO_FRD = (1.0, 0.0, 0.0, 0.0)  # pi about x


def enu_to_ned(v: Sequence[float]) -> Vec3:
    return (v[1], v[0], -v[2])


ned_to_enu = enu_to_ned  # the swap is its own inverse


def quat_multiply(a: Quat, b: Quat) -> Quat:
    """Hamilton product a * b, both (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def attitude_ned_frd(q_enu_flu: Quat) -> tuple[float, float, float, float]:
    """An attitude (FLU into ENU, x y z w) as a flight stack's (FRD into NED), as (w, x, y, z)
    with w >= 0: PX4's VehicleOdometry.q and ULog's vehicle_attitude.q."""
    x, y, z, w = quat_multiply(quat_multiply(Q_ENU_TO_NED, q_enu_flu), Q_FLU_TO_FRD)
    if w < 0:  # one of the two equal quaternions, PX4's habit of w >= 0
        x, y, z, w = -x, -y, -z, -w
    return (w, x, y, z)


def attitude_enu_flu(q_wxyz: Sequence[float]) -> Quat:
    """attitude_ned_frd's inverse: (w, x, y, z), FRD into NED, to (x, y, z, w), FLU into ENU."""
    w, x, y, z = q_wxyz
    inverse_e2n = (-Q_ENU_TO_NED[0], -Q_ENU_TO_NED[1], -Q_ENU_TO_NED[2], Q_ENU_TO_NED[3])
    return quat_multiply(quat_multiply(inverse_e2n, (x, y, z, w)), Q_FLU_TO_FRD)
