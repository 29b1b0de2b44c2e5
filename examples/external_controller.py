#!/usr/bin/env python3
"""An external controller for quadsil, written only against docs/interfaces.md.

It imports nothing from the project: a stand-in for your own controller or flight
stack, written the usual ROS 2 way (rclpy's default QoS, depth 10, and a spin loop). It
answers every state with one command carrying the state's stamp, which is what the
default clock mode (lockstep) asks, and implements the paper's backstepping law
(os4_backstepping.py) so its results can be compared with the built-in one. It exits
when the plant reports the end of the run.

Terminal 1:  python run_scenario.py brown external --domain-id 42
Terminal 2:  ROS_DOMAIN_ID=42 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \\
             python examples/external_controller.py
"""

import sys

import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

import os4_backstepping as law


class ExternalBackstepping(Node):
    def __init__(self):
        super().__init__("external_controller")
        self.pub = self.create_publisher(WrenchStamped, "/quad/wrench_command", 10)
        self.create_subscription(Odometry, "/quad/state", self.on_state, 10)
        self.create_subscription(PoseStamped, "/quad/reference", self.on_reference, 10)
        self.states, self.refs = {}, {}
        self.last = law.HOVER

    @staticmethod
    def key(msg):
        return (msg.header.stamp.sec, msg.header.stamp.nanosec)

    def on_state(self, msg):
        self.states[self.key(msg)] = msg
        self.answer(self.key(msg))

    def on_reference(self, msg):
        self.refs[self.key(msg)] = msg
        self.answer(self.key(msg))

    def answer(self, key):
        """The state and the reference of one stamp arrive in either order: match them."""
        if key not in self.states or key not in self.refs:
            return
        state, ref = self.states.pop(key), self.refs.pop(key)
        self.last = law.command(state, ref, self.last)
        self.pub.publish(law.wrench(WrenchStamped, state.header.stamp, self.last))


def main():
    rclpy.init()
    return law.spin_until_run_ends(ExternalBackstepping())


if __name__ == "__main__":
    sys.exit(main())
