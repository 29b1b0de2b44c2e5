#!/usr/bin/env python3
"""A stand-in for a PX4 offboard controller, for the PX4 adapter (docs/interfaces.md).

Written only against docs/interfaces.md's PX4 section, importing nothing from the
project. It reads /fmu/out/vehicle_odometry (NED position and velocity, FRD rates, q
FRD into NED) with the QoS px4_ros_com's examples use (BEST_EFFORT, TRANSIENT_LOCAL,
depth 1), and publishes the normalised thrust and torque setpoints BEST_EFFORT, as a
stack behind uXRCE-DDS does. It has its own setpoints, as a flight stack does: hover at
1 m, level, holding the heading it first sees; it never reads /quad/reference. A PD
law with gravity feed-forward, not the paper's.

answer:=each   answers each odometry with its stamp (works with the default lockstep)
answer:=timer  computes every 10 ms of its own wall clock (needs --clock wallclock)

    python run_scenario.py none external --clock wallclock --domain-id 42
    ROS_DOMAIN_ID=42 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST python -m quad_controllers.px4_adapter
    ROS_DOMAIN_ID=42 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \\
        python examples/px4_offboard_standin.py --ros-args -p answer:=timer
"""

import math
import sys

import rclpy
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from os4_backstepping import M, G, euler, spin_until_run_ends

MAX_THRUST, MAX_TORQUE = 125.2, 0.15          # the adapter's defaults (N, N m)
ALTITUDE = 1.0                                 # m, the stand-in's own setpoint
KP_Z, KD_Z = 4.0, 3.0                          # 1/s^2, 1/s
KP_ATT, KD_ATT = (0.3, 0.3, 0.2), (0.04, 0.04, 0.05)   # N m/rad, N m s/rad
PX4_OUT = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
PX4_IN = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)


def clip(v):
    return min(max(v, -1.0), 1.0)


class OffboardStandIn(Node):
    def __init__(self):
        super().__init__("px4_offboard_standin")
        self.answer = self.declare_parameter("answer", "each").value
        self.thrust_pub = self.create_publisher(Vector3Stamped, "/fmu/in/vehicle_thrust_setpoint",
                                                PX4_IN)
        self.torque_pub = self.create_publisher(Vector3Stamped, "/fmu/in/vehicle_torque_setpoint",
                                                PX4_IN)
        self.create_subscription(Odometry, "/fmu/out/vehicle_odometry", self.on_odometry, PX4_OUT)
        self.odometry = None
        self.heading = None
        if self.answer == "timer":
            self.create_timer(0.01, lambda: self.publish(self.get_clock().now().to_msg()))

    def on_odometry(self, msg):
        self.odometry = msg
        if self.answer == "each":
            self.publish(msg.header.stamp)

    def publish(self, stamp):
        if self.odometry is None:
            return
        thrust, torque = self.setpoints(self.odometry)
        for pub, (x, y, z) in ((self.thrust_pub, thrust), (self.torque_pub, torque)):
            msg = Vector3Stamped()
            msg.header.stamp = stamp
            msg.vector.x, msg.vector.y, msg.vector.z = x, y, z
            pub.publish(msg)

    def setpoints(self, odo):
        """Normalised thrust (FRD, up is -z) and torque (FRD) from NED/FRD odometry."""
        q = odo.pose.pose.orientation
        roll, pitch, yaw = euler(q.x, q.y, q.z, q.w)
        if self.heading is None:
            self.heading = yaw
        up, climb = -odo.pose.pose.position.z, -odo.twist.twist.linear.z
        thrust = M * (G + KP_Z * (ALTITUDE - up) - KD_Z * climb) / max(
            math.cos(roll) * math.cos(pitch), 0.1)
        error = (-roll, -pitch, math.remainder(self.heading - yaw, 2 * math.pi))
        w = odo.twist.twist.angular
        torque = [kp * e - kd * r for kp, kd, e, r in zip(KP_ATT, KD_ATT, error, (w.x, w.y, w.z))]
        return (0.0, 0.0, clip(-thrust / MAX_THRUST)), tuple(clip(t / MAX_TORQUE) for t in torque)


def main():
    rclpy.init()
    return spin_until_run_ends(OffboardStandIn())


if __name__ == "__main__":
    sys.exit(main())
