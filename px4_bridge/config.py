"""The PX4 adapter's parameters (controller `px4`); pure, so scenarios check them first."""

from __future__ import annotations

from typing import Any, Callable

from px4_bridge.commander import COM_OF_LOSS_T
from quad_contract.vehicle import QuadParams
from quad_contract import px4_types, topics
from quad_contract.params import Param

P = "px4."
RUN_DIR = topics.FLIGHT_STACKS["px4"].run_dir_param
_V = QuadParams()
PX4_PARAMS = [
    Param(P + "max_thrust", _V.max_thrust,
          "thrust_and_torque: thrust at a normalised setpoint of -1 (all rotors at w_max)",
          "N", strictly_positive=True),
    Param(P + "max_torque", [_V.max_torque] * 3,
          "thrust_and_torque: torque at a normalised setpoint of 1, FRD x y z", "N m",
          length=3, strictly_positive=True),
    Param(P + "offboard_loss_timeout", COM_OF_LOSS_T,
          "PX4's COM_OF_LOSS_T: seconds without OffboardControlMode before an armed vehicle "
          "in offboard fails safe (the run ends failed); simulated seconds in lockstep "
          "flight, wall-clock seconds otherwise", "s",
          strictly_positive=True),
    Param(P + "pre_run_rate", 50.0, "VehicleOdometry of the vehicle at rest per wall second "
          "before the run (arming and the switch to offboard come first)", "Hz",
          strictly_positive=True),
    Param(RUN_DIR, "", "the run folder, set by the orchestrator (px4/adapter.json goes there)"),
]


# The flight-stack interface (quad_contract.topics.FlightStack): PARAMS, scenario_fault
# and shares_ports, which quadsil.scenario.stacks asks of every stack.
PARAMS = PX4_PARAMS


def scenario_fault(value: Callable[[str], Any], clock_mode: str, real_time_factor: float) -> str:
    """What stops a run of the adapter: '' when nothing does. The adapter imports PX4's
    own message types, which must be built into this Python."""
    if not px4_types.installed():
        return (f"controller 'px4': PX4's message types (px4_msgs {px4_types.PX4_RELEASE}) "
                f"are not installed here; install them with {px4_types.INSTALL_HINT}")
    return ""


def shares_ports(value: Callable[[str], Any]) -> bool:
    """The adapter speaks ROS only: no fixed ports."""
    return False
