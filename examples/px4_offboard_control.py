#!/usr/bin/env python3
"""A PX4 offboard node, in the shape of PX4's own ROS 2 example (px4_ros_com's
offboard_control.py), that flies the OS4 with thrust and torque setpoints of its own.

It imports only rclpy and px4_msgs, and knows the bench only through PX4's interface:
the sensor-data QoS, a 100 ms timer that streams OffboardControlMode and, after 10
setpoints, switches to offboard (VehicleCommand 176, 1, 6) and arms (400, 1). Its own
attitude and altitude loop (a PD with gravity feed-forward, not the paper's) holds the
vehicle level at 1 m, keeping the heading it first sees; it never reads /quad/reference.

  control_mode:=thrust_and_torque  VehicleThrustSetpoint + VehicleTorqueSetpoint (normalised)
  control_mode:=direct_actuator    ActuatorMotors, through its own mixer for the OS4's
                                   geometry (docs/flight_stacks.md, "PX4": CA_ROTORn)
  answer:=each   sends its setpoints for each vehicle_odometry (lockstep, the default)
  answer:=timer  sends them every 1/rate_hz s of its own clock (needs --clock wallclock)

    python run_scenario.py none px4 --domain-id 42
    ROS_DOMAIN_ID=42 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST python examples/px4_offboard_control.py
"""

import math

import rclpy
from px4_msgs.msg import (ActuatorMotors, OffboardControlMode, VehicleCommand, VehicleOdometry,
                          VehicleStatus, VehicleThrustSetpoint, VehicleTorqueSetpoint)
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

MASS, G = 0.65, 9.81                              # kg, m/s^2 (Table 1)
ARM, THRUST_COEFF, DRAG_COEFF, W_MAX = 0.23, 3.13e-5, 7.5e-7, 1000.0   # m, N s^2, N m s^2, rad/s
MAX_THRUST, MAX_TORQUE = 4 * THRUST_COEFF * W_MAX ** 2, 0.15   # the adapter's scale (N, N m)
ALTITUDE = 1.0                                     # m, this node's own setpoint
KP_Z, KD_Z = 4.0, 3.0                              # 1/s^2, 1/s
KP_ATT, KD_ATT = (0.3, 0.3, 0.2), (0.04, 0.04, 0.05)   # N m/rad, N m s/rad


def euler_frd(q):
    """Roll, pitch, yaw (rad) of PX4's q (w, x, y, z; FRD into NED)."""
    w, x, y, z = q
    return (math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
            math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x)))),
            math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def clip(v, low=-1.0, high=1.0):
    return min(max(v, low), high)


def motor_outputs(thrust, torque_frd):
    """Each motor's thrust over its maximum for a thrust (N) and an FRD torque (N m), for
    the geometry CA_ROTOR1..4: (PX, PY) = (-l, 0), (0, l), (l, 0), (0, -l); KM +, -, +, -."""
    tx, ty, tz = torque_frd
    yaw = tz * THRUST_COEFF / (4 * DRAG_COEFF)
    per_motor = (thrust / 4 - ty / (2 * ARM) + yaw, thrust / 4 - tx / (2 * ARM) - yaw,
                 thrust / 4 + ty / (2 * ARM) + yaw, thrust / 4 + tx / (2 * ARM) - yaw)
    return [clip(t / (THRUST_COEFF * W_MAX ** 2), 0.0, 1.0) for t in per_motor]


class OffboardControl(Node):
    """Node for controlling a vehicle in offboard mode."""

    def __init__(self) -> None:
        super().__init__('offboard_control')
        self.control_mode = self.declare_parameter('control_mode', 'thrust_and_torque').value
        self.answer = self.declare_parameter('answer', 'each').value
        rate_hz = self.declare_parameter('rate_hz', 100.0).value

        qos_profile = QoSProfile(
            reliability=ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
            history=HistoryPolicy.KEEP_LAST,
            depth=1
        )

        # Create publishers
        self.offboard_control_mode_publisher = self.create_publisher(
            OffboardControlMode, '/fmu/in/offboard_control_mode', qos_profile)
        self.thrust_setpoint_publisher = self.create_publisher(
            VehicleThrustSetpoint, '/fmu/in/vehicle_thrust_setpoint', qos_profile)
        self.torque_setpoint_publisher = self.create_publisher(
            VehicleTorqueSetpoint, '/fmu/in/vehicle_torque_setpoint', qos_profile)
        self.actuator_motors_publisher = self.create_publisher(
            ActuatorMotors, '/fmu/in/actuator_motors', qos_profile)
        self.vehicle_command_publisher = self.create_publisher(
            VehicleCommand, '/fmu/in/vehicle_command', qos_profile)

        # Create subscribers
        self.vehicle_odometry_subscriber = self.create_subscription(
            VehicleOdometry, '/fmu/out/vehicle_odometry', self.vehicle_odometry_callback,
            qos_profile)
        self.vehicle_status_subscriber = self.create_subscription(
            VehicleStatus, '/fmu/out/vehicle_status_v1', self.vehicle_status_callback,
            qos_profile)

        # Initialize variables
        self.offboard_setpoint_counter = 0
        self.vehicle_odometry = None
        self.vehicle_status = VehicleStatus()
        self.heading = None

        # Create a timer to publish control commands
        self.timer = self.create_timer(0.1, self.timer_callback)
        if self.answer == 'timer':
            self.control_timer = self.create_timer(1.0 / rate_hz, self.publish_setpoints)

    def vehicle_odometry_callback(self, vehicle_odometry):
        """Callback function for vehicle_odometry topic subscriber."""
        self.vehicle_odometry = vehicle_odometry
        if self.answer == 'each':
            self.publish_setpoints()

    def vehicle_status_callback(self, vehicle_status):
        """Callback function for vehicle_status topic subscriber."""
        self.vehicle_status = vehicle_status

    def arm(self):
        """Send an arm command to the vehicle."""
        self.publish_vehicle_command(VehicleCommand.VEHICLE_CMD_COMPONENT_ARM_DISARM, param1=1.0)
        self.get_logger().info('Arm command sent')

    def engage_offboard_mode(self):
        """Switch to offboard mode."""
        self.publish_vehicle_command(VehicleCommand.VEHICLE_CMD_DO_SET_MODE, param1=1.0, param2=6.0)
        self.get_logger().info("Switching to offboard mode")

    def publish_offboard_control_heartbeat_signal(self):
        """Publish the offboard control mode."""
        msg = OffboardControlMode()
        msg.thrust_and_torque = self.control_mode == 'thrust_and_torque'
        msg.direct_actuator = self.control_mode == 'direct_actuator'
        msg.timestamp = int(self.get_clock().now().nanoseconds / 1000)
        self.offboard_control_mode_publisher.publish(msg)

    def publish_setpoints(self):
        """Thrust and torque (or motor outputs) from this node's own loops."""
        if self.vehicle_odometry is None:
            return
        thrust, torque = self.control(self.vehicle_odometry)
        timestamp = int(self.get_clock().now().nanoseconds / 1000)
        sample = self.vehicle_odometry.timestamp_sample
        if self.control_mode == 'direct_actuator':
            msg = ActuatorMotors(timestamp=timestamp, timestamp_sample=sample)
            msg.control = motor_outputs(thrust, torque) + [math.nan] * 8
            self.actuator_motors_publisher.publish(msg)
            return
        thrust_msg = VehicleThrustSetpoint(timestamp=timestamp, timestamp_sample=sample)
        thrust_msg.xyz = [0.0, 0.0, clip(-thrust / MAX_THRUST)]
        torque_msg = VehicleTorqueSetpoint(timestamp=timestamp, timestamp_sample=sample)
        torque_msg.xyz = [clip(t / MAX_TORQUE) for t in torque]
        self.thrust_setpoint_publisher.publish(thrust_msg)
        self.torque_setpoint_publisher.publish(torque_msg)

    def control(self, odometry):
        """Thrust (N) and FRD torque (N m) from NED/FRD odometry."""
        roll, pitch, yaw = euler_frd(odometry.q)
        if self.heading is None:
            self.heading = yaw
        up, climb = -odometry.position[2], -odometry.velocity[2]
        thrust = MASS * (G + KP_Z * (ALTITUDE - up) - KD_Z * climb) / max(
            math.cos(roll) * math.cos(pitch), 0.1)
        error = (-roll, -pitch, math.remainder(self.heading - yaw, 2 * math.pi))
        rates = odometry.angular_velocity
        torque = [kp * e - kd * r for kp, kd, e, r in zip(KP_ATT, KD_ATT, error, rates)]
        return thrust, torque

    def publish_vehicle_command(self, command, **params) -> None:
        """Publish a vehicle command."""
        msg = VehicleCommand()
        msg.command = command
        msg.param1 = params.get("param1", 0.0)
        msg.param2 = params.get("param2", 0.0)
        msg.param3 = params.get("param3", 0.0)
        msg.param4 = params.get("param4", 0.0)
        msg.param5 = params.get("param5", 0.0)
        msg.param6 = params.get("param6", 0.0)
        msg.param7 = params.get("param7", 0.0)
        msg.target_system = 1
        msg.target_component = 1
        msg.source_system = 1
        msg.source_component = 1
        msg.from_external = True
        msg.timestamp = int(self.get_clock().now().nanoseconds / 1000)
        self.vehicle_command_publisher.publish(msg)

    def timer_callback(self) -> None:
        """Callback function for the timer."""
        self.publish_offboard_control_heartbeat_signal()

        if self.offboard_setpoint_counter == 10:
            self.engage_offboard_mode()
            self.arm()

        if self.offboard_setpoint_counter < 11:
            self.offboard_setpoint_counter += 1


def main(args=None) -> None:
    print('Starting offboard control node...')
    rclpy.init(args=args)
    offboard_control = OffboardControl()
    rclpy.spin(offboard_control)
    offboard_control.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
