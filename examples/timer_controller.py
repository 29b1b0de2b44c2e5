#!/usr/bin/env python3
"""A timer-driven controller, the most common shape of a ROS 2 controller.

Written only against docs/interfaces.md, importing nothing from the project. Every
10 ms of its own clock it computes the backstepping law (os4_backstepping.py) from the
newest state and reference it holds, and stamps the command with its own clock. It never
matches stamps, so it cannot lockstep; it exits when the plant reports the end.

On simulated time (its timer fires as /clock moves):
    python run_scenario.py white external --clock stepped --domain-id 42
    ROS_DOMAIN_ID=42 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \\
        python examples/timer_controller.py --ros-args -p use_sim_time:=true
On the wall clock, at 100 Hz (as a flight stack runs):
    python run_scenario.py white external --clock wallclock --domain-id 42
    ROS_DOMAIN_ID=42 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST python examples/timer_controller.py
The rate is a parameter: --ros-args -p rate_hz:=50.0
"""

import sys

import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

import os4_backstepping as law


class TimerBackstepping(Node):
    def __init__(self):
        super().__init__("timer_controller")
        rate = self.declare_parameter("rate_hz", 100.0).value
        self.pub = self.create_publisher(WrenchStamped, "/quad/wrench_command", 10)
        self.create_subscription(Odometry, "/quad/state", self.on_state, 10)
        self.create_subscription(PoseStamped, "/quad/reference", self.on_reference, 10)
        self.state = self.reference = None
        self.last = law.HOVER
        self.create_timer(1.0 / rate, self.on_timer)

    def on_state(self, msg):
        self.state = msg

    def on_reference(self, msg):
        self.reference = msg

    def on_timer(self):
        if self.state is None or self.reference is None:
            return
        self.last = law.command(self.state, self.reference, self.last)
        self.pub.publish(law.wrench(WrenchStamped, self.get_clock().now().to_msg(), self.last))


def main():
    rclpy.init()
    return law.spin_until_run_ends(TimerBackstepping())


if __name__ == "__main__":
    sys.exit(main())
