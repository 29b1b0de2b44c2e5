"""Parameter specs of the vehicle and the plant node (pure, no rclpy)."""

from __future__ import annotations


from quad_contract.params import Param, ParamError
from quad_contract.vehicle import VEHICLE_PARAMS
from quad_contract.references import REFERENCE_PARAMS
from quad_plant.disturbances import DISTURBANCE_PARAMS
from quad_contract.stepping import STEPPING_PARAMS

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
    Param("divergence_tilt", 1.5708, "a |roll| or |pitch| beyond this ends the run as diverged",
          "rad", strictly_positive=True),
    Param("divergence_min_altitude", -50.0, "an altitude below this ends the run as diverged",
          "m"),
    Param("lockstep_timeout", 10.0, "wall-clock seconds to wait for a step's command "
          "(stepped and wallclock modes: for any new command) before the run fails",
          "s", strictly_positive=True, high=3600.0),
    Param("seed", 0, "the run's seed, the noise injector's (set from it, never on its own): "
          "the turbulence's", low=0, high=2 ** 63 - 1),
] + REFERENCE_PARAMS + DISTURBANCE_PARAMS + STEPPING_PARAMS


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
