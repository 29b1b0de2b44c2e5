"""The topic contract: names, types and frames (pure; see docs/interfaces.md).

This is the product's public API: a controller or a flight stack that honours these
topics and the lockstep rule can replace the built-in controller node.
"""

from __future__ import annotations

from dataclasses import dataclass

WORLD_FRAME = "world"      # REP 103, z up
BODY_FRAME = "base_link"   # FLU

CLOCK = "/clock"
STATE = "/quad/state"
REFERENCE = "/quad/reference"
ROTOR_SPEEDS = "/quad/rotor_speeds"
WRENCH_COMMAND = "/quad/wrench_command"
WRENCH_NOISE = "/quad/wrench_noise"
WRENCH_APPLIED = "/quad/wrench_applied"
RUN_STATUS = "/quad/run_status"
STATE_MEASURED = "/quad/state_measured"   # only with sensor-noise injection
STATE_NOISE = "/quad/state_noise"         # only with sensor-noise injection
STEP_TIMING = "/quad/step_timing"         # only in the stepped and wallclock clock modes
# Only with a disturbance set (quad_plant.disturbances), one per step, stamped t_k: the
# air's velocity (m/s, world) held over step k, and the force (N) and torque (N m) from
# outside on the airframe at the state of step k, drag included, in the body frame.
WIND = "/quad/wind"
EXTERNAL_WRENCH = "/quad/external_wrench"
# A controller that gives up (a flight stack that disarmed or failed safe) says so here,
# level ERROR: the plant ends the run with its message, diverged unless the status's
# KeyValue CONTROLLER_STATUS_ENDS says "failed". Optional.
CONTROLLER_STATUS = "/quad/controller_status"
CONTROLLER_STATUS_ENDS = "ends"
# What a flight stack in the controller's place saw and did (the Betaflight bridge):
# its motor outputs (position: [0, 1], velocity: rotor speed rad/s, per OS4 rotor) and
# the RC channels it was sent (position: us).
FLIGHT_STACK_MOTORS = "/betaflight/motor_outputs"
FLIGHT_STACK_RC = "/betaflight/rc_channels"
# In lockstep, what the firmware believed at each state: its attitude estimate (Vector3
# x roll, y pitch, z yaw in rad, Z-Y-X, as /quad/euler) and its rcCommand and debug values
# (JointState positions named rc_command_roll ... debug_7, in the firmware's own units).
FLIGHT_STACK_ATTITUDE = "/betaflight/attitude"
FLIGHT_STACK_STATE = "/betaflight/firmware_state"
# PX4 v1.16's own uXRCE-DDS topics and px4_msgs types, spoken by the PX4 adapter
# (controller `px4`) to a user's offboard node. VehicleStatus has MESSAGE_VERSION 1,
# hence the _v1 of its name; the others have 0.
PX4_ODOMETRY = "/fmu/out/vehicle_odometry"
PX4_STATUS = "/fmu/out/vehicle_status_v1"
PX4_COMMAND_ACK = "/fmu/out/vehicle_command_ack"
PX4_TIMESYNC = "/fmu/out/timesync_status"
PX4_OFFBOARD_MODE = "/fmu/in/offboard_control_mode"
PX4_THRUST_SETPOINT = "/fmu/in/vehicle_thrust_setpoint"
PX4_TORQUE_SETPOINT = "/fmu/in/vehicle_torque_setpoint"
PX4_ACTUATOR_MOTORS = "/fmu/in/actuator_motors"
PX4_COMMAND = "/fmu/in/vehicle_command"
PLANT_START_SERVICE = "/quad_plant/start"
# Wall-clock heartbeat (diagnostic_msgs/DiagnosticArray, ROS's usual diagnostics topic):
# the plant's progress for the orchestrator, a few times a second. Not recorded, so the
# bag stays free of anything that depends on wall time.
DIAGNOSTICS = "/diagnostics"
# A heartbeat value of a node not ready yet that knows why (a flight stack that boots
# again): the orchestrator's "graph not connected" names it.
WAITING_FOR = "waiting_for"
# The recorder's flow control (rosgraph_msgs/Clock, not recorded): the stamp of the newest
# step of which the bag holds /clock and /quad/state. In lockstep and stepped modes the
# plant runs at most RECORDER_WINDOW_STEPS ahead of it (quad_contract.stepping.RecorderWindow);
# the recorder sends it at least every RECORDED_EVERY steps. The window stays well under
# the writers' history depth (1000), so a recorder that is behind loses nothing.
RECORDED = "/quad/recorded"
RECORDER_WINDOW_STEPS = 200
RECORDED_EVERY = 50

TYPES = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    STATE: "nav_msgs/msg/Odometry",
    REFERENCE: "geometry_msgs/msg/PoseStamped",
    ROTOR_SPEEDS: "sensor_msgs/msg/JointState",
    WRENCH_COMMAND: "geometry_msgs/msg/WrenchStamped",
    WRENCH_NOISE: "geometry_msgs/msg/WrenchStamped",
    WRENCH_APPLIED: "geometry_msgs/msg/WrenchStamped",
    RUN_STATUS: "diagnostic_msgs/msg/DiagnosticStatus",
    STATE_MEASURED: "nav_msgs/msg/Odometry",
    STATE_NOISE: "sensor_msgs/msg/JointState",
    STEP_TIMING: "sensor_msgs/msg/JointState",
    WIND: "geometry_msgs/msg/Vector3Stamped",
    EXTERNAL_WRENCH: "geometry_msgs/msg/WrenchStamped",
    CONTROLLER_STATUS: "diagnostic_msgs/msg/DiagnosticStatus",
    FLIGHT_STACK_MOTORS: "sensor_msgs/msg/JointState",
    FLIGHT_STACK_RC: "sensor_msgs/msg/JointState",
    FLIGHT_STACK_ATTITUDE: "geometry_msgs/msg/Vector3Stamped",
    FLIGHT_STACK_STATE: "sensor_msgs/msg/JointState",
}
PX4_TYPES = {
    PX4_ODOMETRY: "px4_msgs/msg/VehicleOdometry",
    PX4_STATUS: "px4_msgs/msg/VehicleStatus",
    PX4_COMMAND_ACK: "px4_msgs/msg/VehicleCommandAck",
    PX4_TIMESYNC: "px4_msgs/msg/TimesyncStatus",
    PX4_OFFBOARD_MODE: "px4_msgs/msg/OffboardControlMode",
    PX4_THRUST_SETPOINT: "px4_msgs/msg/VehicleThrustSetpoint",
    PX4_TORQUE_SETPOINT: "px4_msgs/msg/VehicleTorqueSetpoint",
    PX4_ACTUATOR_MOTORS: "px4_msgs/msg/ActuatorMotors",
    PX4_COMMAND: "px4_msgs/msg/VehicleCommand",
}
# The PX4 topics a run records: all but the wall-clock time sync.
PX4_RECORDED = tuple(t for t in PX4_TYPES if t != PX4_TIMESYNC)
# The PX4 topics that the user's offboard node publishes (from outside the run).
PX4_INPUTS = tuple(t for t in PX4_TYPES if t.startswith("/fmu/in/"))
TYPES.update({t: PX4_TYPES[t] for t in PX4_RECORDED})
# Recordings the recorder derives from recorded messages and writes into the bag with the
# same stamp: nobody publishes them, they are not part of the lockstep chain. The Euler
# angles (roll, pitch, yaw in rad, Z-Y-X) of the state's and the reference's quaternions,
# for viewers that plot fields (Foxglove): a plot of a quaternion says little.
EULER = "/quad/euler"
REFERENCE_EULER = "/quad/reference_euler"
DERIVED = {EULER: (STATE, "geometry_msgs/msg/Vector3Stamped"),
           REFERENCE_EULER: (REFERENCE, "geometry_msgs/msg/Vector3Stamped")}
SENSOR_TOPICS = (STATE_MEASURED, STATE_NOISE)
TIMING_TOPICS = (STEP_TIMING,)
DISTURBANCE_TOPICS = (WIND, EXTERNAL_WRENCH)
FLIGHT_STACK_TOPICS = (CONTROLLER_STATUS, FLIGHT_STACK_MOTORS, FLIGHT_STACK_RC,
                       FLIGHT_STACK_ATTITUDE, FLIGHT_STACK_STATE) + PX4_RECORDED
# /quad/step_timing's JointState: one `position` entry per name, for each step.
STEP_TIMING_NAMES = ("commands_received", "command_age", "stale", "lateness")
# Topics that carry exactly one message per control step, stamped with that step's time.
LOCKSTEP_TOPICS = (CLOCK, REFERENCE, STATE, WRENCH_COMMAND, WRENCH_NOISE, WRENCH_APPLIED,
                   ROTOR_SPEEDS)
BASE_TOPICS = tuple(t for t in TYPES
                    if t not in SENSOR_TOPICS + TIMING_TOPICS + DISTURBANCE_TOPICS
                    + FLIGHT_STACK_TOPICS)
# Topics that a node from outside the run may publish into (an external controller).
OPEN_TOPICS = (WRENCH_COMMAND,)
SENSOR_NOISE_NAMES = ("roll", "pitch", "yaw", "z")
# /quad/state_noise with sensor errors set: also "roll_error", ... = measured - true
SENSOR_ERROR_SUFFIX = "_error"


ROTOR_NAMES = ("rotor_1", "rotor_2", "rotor_3", "rotor_4")

# The controller name of a run whose controller joins from outside (no controller node).
EXTERNAL_CONTROLLER = "external"
@dataclass(frozen=True)
class FlightStack:
    """A controller that is a flight stack behind a bridge node in the controller's place."""
    program: str                  # the module run as the controller node (same name, topics)
    recorded: tuple[str, ...]     # its topics the run records besides the contract's
    report: str                   # the file (in the run folder) the bridge writes as it ends
    run_dir_param: str            # set by the orchestrator to the run folder: bookkeeping
    outside: str = ""             # what joins from outside the run ('' : nothing)
    fixed_ports: bool = False     # its firmware's ports are fixed: runs take turns


FLIGHT_STACKS = {
    "betaflight": FlightStack("betaflight_bridge", (CONTROLLER_STATUS, FLIGHT_STACK_MOTORS,
                                                    FLIGHT_STACK_RC, FLIGHT_STACK_ATTITUDE,
                                                    FLIGHT_STACK_STATE),
                              "betaflight/bridge.json", "betaflight.run_dir", fixed_ports=True),
    "px4": FlightStack("px4_bridge", (CONTROLLER_STATUS,) + PX4_RECORDED,
                       "px4/adapter.json", "px4.run_dir", outside="a PX4 offboard node (px4_msgs)"),
}

# Node names the orchestrator starts (and scenario sections use).
PLANT_NODE = "quad_plant"
CONTROLLER_NODE = "controller"
NOISE_NODE = "noise_injector"
RECORDER_NODE = "metrics_recorder"

# The one node that publishes each recorded topic; anything else on it comes from outside
# the run. /quad/wrench_command's publisher is the controller node, or in external mode
# whichever single node joins.
PUBLISHER_OF = {
    CLOCK: PLANT_NODE, STATE: PLANT_NODE, REFERENCE: PLANT_NODE, ROTOR_SPEEDS: PLANT_NODE,
    RUN_STATUS: PLANT_NODE, STEP_TIMING: PLANT_NODE, WIND: PLANT_NODE,
    EXTERNAL_WRENCH: PLANT_NODE, WRENCH_COMMAND: CONTROLLER_NODE,
    WRENCH_NOISE: NOISE_NODE, WRENCH_APPLIED: NOISE_NODE, STATE_MEASURED: NOISE_NODE,
    STATE_NOISE: NOISE_NODE, CONTROLLER_STATUS: CONTROLLER_NODE,
    FLIGHT_STACK_MOTORS: CONTROLLER_NODE, FLIGHT_STACK_RC: CONTROLLER_NODE,
    FLIGHT_STACK_ATTITUDE: CONTROLLER_NODE, FLIGHT_STACK_STATE: CONTROLLER_NODE,
    **{t: CONTROLLER_NODE for t in PX4_RECORDED if t not in PX4_INPUTS},
    **{t: "" for t in PX4_INPUTS},   # the user's offboard node, whichever joins
}

STATUS_FINISHED = "finished"
STATUS_FAILED = "failed"
STATUS_DIVERGED = "diverged"
STATUS_STALE = "stale"
STATUS_CONTAMINATED = "contaminated"

# The manifest tag naming a run's noise level: "ours" (docs/noise.md) or "as_printed" (the
# paper's 0.01 power on every channel); a run without it is "ours". Reports group by it.
NOISE_LEVEL_TAG = "noise_level"
OUR_NOISE_LEVEL = "ours"

# Who publishes what: the lockstep chain, in the order a step travels it.
CHAIN = ((STATE, PLANT_NODE), (STATE_MEASURED, NOISE_NODE), (WRENCH_COMMAND, CONTROLLER_NODE),
         (WRENCH_APPLIED, NOISE_NODE))
