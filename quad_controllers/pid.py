"""PID law, Eqs. 24-27 and Table 2 (pure, no rclpy).

Choices the paper leaves open, made as a control engineer would (docs/controllers.md):

* Derivative on measurement by default: d e/dt = -(measured rate), exact for a step
  reference except at the step, where differentiating the error would put a one-sample
  derivative kick (Kd * step / dt) on the output. ``pid.derivative: error`` restores the
  textbook form of Eq. 23 with a backward difference.
* Output limits: thrust in [0, 4 b w_max^2], torques within +-max_torque, the actuator
  range; the integrator stops integrating while its output is saturated in the direction
  of the error (conditional integration anti-windup).
* The integral is a backward rectangle with dt taken from the state stamps.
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
    Param("pid.kp", [0.82, 0.12, 0.14, 0.13], "Kp for altitude, roll, pitch, yaw (Table 2)",
          "1/s^2, N m/rad", length=4, low=0.0),
    Param("pid.ki", [1.0, 0.05, 0.07, 0.05], "Ki for altitude, roll, pitch, yaw (Table 2)",
          "1/s^3, N m/(rad s)", length=4, low=0.0),
    Param("pid.kd", [1.65, 0.06, 0.08, 0.1], "Kd for altitude, roll, pitch, yaw (Table 2)",
          "1/s, N m s/rad", length=4, low=0.0),
    Param("pid.derivative", "measurement", "differentiate the measurement or the error",
          choices=("measurement", "error")),
    Param("pid.min_tilt_cos", 0.1, "floor on cos(roll) cos(pitch) in Eq. 24", "",
          strictly_positive=True, high=1.0),
]


class PID:
    PARAMS = PARAMS
    BATCHED = True  # quad_controllers.base.ControlLaw: the same code over many runs

    def __init__(self, gains: dict[str, Any], vehicle: QuadParams) -> None:
        self.kp = np.array(gains["pid.kp"])
        self.ki = np.array(gains["pid.ki"])
        self.kd = np.array(gains["pid.kd"])
        self.on_error = gains["pid.derivative"] == "error"
        self.min_tilt_cos = gains["pid.min_tilt_cos"]
        self.v = vehicle
        t = vehicle.max_torque
        self.low = np.array([0.0 * t, -t, -t, -t])
        self.high = np.array([vehicle.max_thrust, t, t, t])
        self.integral = np.zeros(self.low.shape)
        self._prev_t: float | None = None
        self._prev_error = np.zeros(self.low.shape)

    def compute(self, m: Measurement, r: Reference) -> np.ndarray:
        error = np.array([r.altitude - m.position[2], wrap_angle(r.roll - m.euler[0]),
                          wrap_angle(r.pitch - m.euler[1]), wrap_angle(r.yaw - m.euler[2])])
        dt = 0.0 if self._prev_t is None else m.t - self._prev_t
        if self.on_error:
            d_error = (error - self._prev_error) / dt if dt > 0 else np.zeros(error.shape)
        else:
            d_error = -np.array([m.velocity[2], *m.euler_rates])
        integral = self.integral + error * dt
        raw = self.kp * error + self.ki * integral + self.kd * d_error
        # Eq. 24: gravity feed-forward and tilt compensation on the altitude channel.
        raw[0] = self.v.mass * (self.v.gravity + raw[0]) / tilt_cos(m, self.min_tilt_cos)
        out = np.clip(raw, self.low, self.high)
        winding = (out != raw) & (np.sign(raw - out) == np.sign(error))
        self.integral = np.where(winding, self.integral, integral)
        self._prev_t, self._prev_error = m.t, error
        return out
