#!/usr/bin/env python3
"""An external controller for quadsil, written only against docs/interfaces.md.

It imports nothing from the project: a stand-in for your own controller or flight
stack. It implements the paper's backstepping law (Eqs. 41-65 with the project's
documented mends, Table 4 gains) so its results can be compared with the built-in one.

Terminal 1:  python run_scenario.py brown external --domain-id 42
Terminal 2:  ROS_DOMAIN_ID=42 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \\
             python examples/external_controller.py
"""

import math

import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# The contract's QoS: reliable, transient-local (docs/interfaces.md, "QoS").
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)

# Table 1 (thrust coefficient 3.13e-5) and Table 4.
M, G, L, B, D = 0.65, 9.81, 0.23, 3.13e-5, 7.5e-7
IX, IY, IZ, JR, W_MAX, T_MAX = 7.5e-3, 7.5e-3, 1.3e-2, 6.5e-5, 1000.0, 0.15
A = (8.6, 6.9, 8.1, 3.9, 8.4, 4.1, 1.4, 5.9)


def euler(x, y, z, w):
    """Z-Y-X Euler angles (rad) of a quaternion."""
    return (math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
            math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x)))),
            math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def rotor_speed_sum(u):
    """w_r = -w1 + w2 - w3 + w4 for a command, mixed (Eq. 13) and clipped like the plant."""
    u1 = u[0]
    u2, u3, u4 = (min(max(v, -T_MAX), T_MAX) for v in u[1:])
    bl = B * L
    sq = (u1 / (4 * B) + u3 / (2 * bl) - u4 / (4 * D), u1 / (4 * B) - u2 / (2 * bl) + u4 / (4 * D),
          u1 / (4 * B) - u3 / (2 * bl) - u4 / (4 * D), u1 / (4 * B) + u2 / (2 * bl) + u4 / (4 * D))
    w = [min(math.sqrt(max(v, 0.0)), W_MAX) for v in sq]
    return -w[0] + w[1] - w[2] + w[3]


class ExternalBackstepping(Node):
    def __init__(self):
        super().__init__("external_controller")
        self.pub = self.create_publisher(WrenchStamped, "/quad/wrench_command", QOS)
        self.create_subscription(Odometry, "/quad/state", self.on_state, QOS)
        self.create_subscription(PoseStamped, "/quad/reference", self.on_reference, QOS)
        self.states, self.refs = {}, {}
        self.last = (M * G, 0.0, 0.0, 0.0)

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
        if key not in self.states or key not in self.refs:
            return
        state, ref = self.states.pop(key), self.refs.pop(key)
        q = state.pose.pose.orientation
        roll, pitch, yaw = euler(q.x, q.y, q.z, q.w)
        cf, sf, ct, st = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        v, w = state.twist.twist.linear, state.twist.twist.angular   # body frame
        dz = -st * v.x + ct * sf * v.y + ct * cf * v.z                # world z velocity
        tt, sec = math.tan(pitch), 1.0 / ct                            # Eqs. 6-7
        droll = w.x + tt * sf * w.y + tt * cf * w.z
        dpitch = cf * w.y - sf * w.z
        dyaw = sec * sf * w.y + sec * cf * w.z
        rq = ref.pose.orientation
        r_roll, r_pitch, r_yaw = euler(rq.x, rq.y, rq.z, rq.w)
        a1, a2, a3, a4, a5, a6, a7, a8 = A
        w_r = rotor_speed_sum(self.last)
        z1, z3, z5 = wrap(r_roll - roll), wrap(r_pitch - pitch), wrap(r_yaw - yaw)
        z2, z4, z6 = droll - a1 * z1, dpitch - a3 * z3, dyaw - a5 * z5
        z7 = ref.pose.position.z - state.pose.pose.position.z
        z8 = dz - a7 * z7
        u2 = IX / L * (z1 - (IY - IZ) / IX * dpitch * dyaw - JR / IX * dpitch * w_r
                       - a1 * (z2 + a1 * z1) - a2 * z2)
        u3 = IY / L * (z3 - (IZ - IX) / IY * droll * dyaw + JR / IY * droll * w_r
                       - a3 * (z4 + a3 * z3) - a4 * z4)
        u4 = IZ * (z5 - (IX - IY) / IZ * droll * dpitch - a5 * (z6 + a5 * z5) - a6 * z6)
        u1 = M / max(cf * ct, 0.1) * (z7 + G - a7 * (z8 + a7 * z7) - a8 * z8)
        self.last = (u1, u2, u3, u4)
        cmd = WrenchStamped()
        cmd.header.stamp, cmd.header.frame_id = state.header.stamp, "base_link"
        cmd.wrench.force.z = u1
        cmd.wrench.torque.x, cmd.wrench.torque.y, cmd.wrench.torque.z = u2, u3, u4
        self.pub.publish(cmd)


def main():
    rclpy.init()
    node = ExternalBackstepping()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
