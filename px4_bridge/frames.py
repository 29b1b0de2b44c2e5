"""The bench's contract in PX4's offboard conventions, both ways (pure, no rclpy).

Bench (REP 103): world ENU-like (z up), body FLU, forces in N, torques in N m.
PX4: world NED, body FRD, VehicleOdometry.q rotates FRD into NED as (w, x, y, z),
thrust and torque setpoints normalised to [-1, 1] in FRD (a multicopter's upward thrust
is a negative z), timestamps in microseconds.
"""

from __future__ import annotations

from typing import Sequence

from quad_contract import frames
from quad_contract.frames import (attitude_enu_flu, attitude_ned_frd, enu_to_ned,  # noqa: F401
                                  flu_to_frd, frd_to_flu, ned_to_enu, quat_multiply)

Vec3 = tuple[float, float, float]

def wrench_to_setpoints(u: Sequence[float], max_thrust: float, max_torque: Sequence[float]
                        ) -> tuple[Vec3, Vec3]:
    """(U1 N, U2..U4 N m, FLU) to PX4 (thrust xyz, torque xyz), normalised, FRD."""
    torque = flu_to_frd(u[1:4])
    return ((0.0, 0.0, -u[0] / max_thrust),
            tuple(t / m for t, m in zip(torque, max_torque)))  # type: ignore[return-value]


def setpoints_to_wrench(thrust: Sequence[float], torque: Sequence[float], max_thrust: float,
                        max_torque: Sequence[float]) -> tuple[float, float, float, float]:
    """PX4 normalised FRD setpoints to (U1 N, U2..U4 N m, FLU); in-plane thrust is dropped.

    Saturated as PX4's allocation takes them: the collective thrust -z in [0, 1] (a
    multicopter has no downward thrust), each torque in [-1, 1] (setpoint_saturation
    says when a setpoint was out of range)."""
    z = min(max(-thrust[2], 0.0), 1.0)
    t = frd_to_flu([min(max(v, -1.0), 1.0) * m for v, m in zip(torque, max_torque)])
    return (z * max_thrust, t[0], t[1], t[2])


def setpoint_saturation(thrust: Sequence[float], torque: Sequence[float]) -> str:
    """What setpoints_to_wrench cut off ('' nothing): a thrust z outside [-1, 0] or a torque
    outside [-1, 1], with the values; non-finite values are not for it to cut."""
    out = []
    if not -1.0 <= thrust[2] <= 0.0:
        out.append(f"thrust z {thrust[2]:g} (range -1 to 0)")
    out += [f"torque {axis} {v:g} (range -1 to 1)" for axis, v in zip("xyz", torque)
            if not -1.0 <= v <= 1.0]
    return ", ".join(out)


def to_microseconds(t_ns: int) -> int:
    return t_ns // 1000


def from_microseconds(t_us: int) -> int:
    return t_us * 1000


# OS4's rotors as PX4 geometry (CA_ROTORn_PX, _PY in arm lengths, FRD; _KM sign, positive
# for a rotor turning counter-clockwise seen from above): motor n is OS4 rotor n.
MOTOR_GEOMETRY = ((-1.0, 0.0, 1.0), (0.0, 1.0, -1.0), (1.0, 0.0, 1.0), (0.0, -1.0, -1.0))


def motors_to_rotor_speeds(control: Sequence[float], max_rotor_speed: float
                           ) -> tuple[float, float, float, float]:
    """ActuatorMotors.control[0:4] to OS4 rotor speeds (rad/s).

    control is each motor's thrust over its maximum, 0 to 1, thrust linear in it (PX4's
    THR_MDL_FAC 0), so w = w_max sqrt(control); NaN is a stopped (disarmed) motor, and
    values outside [0, 1] are clipped, as PX4's output stage does.
    """
    out = []
    for c in control[:4]:
        c = 0.0 if c != c else min(max(float(c), 0.0), 1.0)
        out.append(max_rotor_speed * c ** 0.5)
    return tuple(out)  # type: ignore[return-value]


def odometry_fields(pose: Sequence[float], twist: Sequence[float]
                    ) -> tuple[Vec3, tuple[float, float, float, float], Vec3, Vec3]:
    """VehicleOdometry's position (NED), q (FRD into NED, w x y z), velocity (NED) and
    angular_velocity (FRD) from the bench's state: pose (px, py, pz, qx, qy, qz, qw, ENU
    and FLU into ENU) and twist (body FLU velocity, body FLU rates), SI units."""
    roll, pitch, yaw = frames.quaternion_to_euler(*pose[3:7])
    velocity_enu = frames.body_to_world(twist[0:3], roll, pitch, yaw)
    return (enu_to_ned(pose[0:3]), attitude_ned_frd(tuple(pose[3:7])),  # type: ignore[arg-type]
            enu_to_ned(velocity_enu), flu_to_frd(twist[3:6]))
