"""Parameter specs of the vehicle and the plant node (pure, no rclpy)."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from quadsil.contract.params import Param, ParamError
from quad_plant.model import QuadParams
from quad_plant.stepping import STEPPING_PARAMS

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

RUN_PARAMS = [
    Param("duration", 20.0, "simulated length of the run", "s", strictly_positive=True,
          high=86400.0),
    Param("control_period", 0.01, "lockstep control period; a multiple of physics_step", "s",
          strictly_positive=True, high=1.0),
]

PLANT_PARAMS = RUN_PARAMS + VEHICLE_PARAMS + [
    Param("physics_step", 0.001, "fixed RK4 step", "s", strictly_positive=True, high=1.0),
    Param("initial_position", [0.0, 0.0, 0.0], "x, y, z at t = 0 (world, z up)", "m", length=3,
          low=-1e4, high=1e4),
    Param("initial_velocity", [0.0, 0.0, 0.0], "world velocity at t = 0", "m/s", length=3,
          low=-1e3, high=1e3),
    Param("initial_euler", [0.0, 0.0, 0.0], "roll, pitch, yaw at t = 0", "rad", length=3,
          low=-1.5, high=1.5),
    Param("initial_euler_rates", [0.0, 0.0, 0.0], "Euler-angle rates at t = 0", "rad/s", length=3,
          low=-100.0, high=100.0),
    Param("reference_times", [0.0, 1.0], "times at which the step references change", "s"),
    Param("reference_roll", [0.0, 0.1], "roll reference from each reference time", "rad",
          low=-0.5, high=0.5),
    Param("reference_pitch", [0.0, 0.1], "pitch reference from each reference time", "rad",
          low=-0.5, high=0.5),
    Param("reference_yaw", [0.0, 0.1], "yaw reference from each reference time", "rad",
          low=-3.14159, high=3.14159),
    Param("reference_altitude", [0.0, 1.0], "altitude reference from each reference time", "m",
          low=-100.0, high=100.0),
    Param("divergence_tilt", 1.5708, "a |roll| or |pitch| beyond this ends the run as diverged",
          "rad", strictly_positive=True),
    Param("divergence_min_altitude", -50.0, "an altitude below this ends the run as diverged",
          "m"),
    Param("lockstep_timeout", 10.0, "wall-clock seconds to wait for a step's command "
          "(stepped and wallclock modes: for any new command) before the run fails",
          "s", strictly_positive=True, high=3600.0),
] + STEPPING_PARAMS


def quad_params(values: dict[str, Any]) -> QuadParams:
    """QuadParams from resolved parameter values (extra keys ignored)."""
    return QuadParams(**{f.name: float(values[f.name]) for f in fields(QuadParams)})


def lockstep_counts(duration: float, control_period: float, physics_step: float
                    ) -> tuple[int, int, int]:
    """(control period in ns, number of control steps, RK4 substeps per step)."""
    period_ns = round(control_period * 1e9)
    substeps = round(control_period / physics_step)
    steps = round(duration / control_period)
    if substeps < 1 or abs(substeps * physics_step - control_period) > 1e-9 * control_period:
        raise ParamError(f"control_period {control_period} s is not a multiple of "
                         f"physics_step {physics_step} s")
    if abs(steps * control_period - duration) > 1e-9 * duration:
        raise ParamError(f"duration {duration} s is not a multiple of "
                         f"control_period {control_period} s")
    return period_ns, steps, substeps
