"""Controller node: hosts one control law and answers every state with a command.

For each /quad/state stamped t it waits for the /quad/reference stamped t (they come
on separate topics, so either may arrive first), runs the law and publishes
/quad/wrench_command with the same stamp: force.z = U1 (N), torque = (U2, U3, U4) (N m),
body frame.
"""

from __future__ import annotations

from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from quad_controllers.base import measurement_from_odometry
from quad_controllers.laws import CONTROLLER_PARAMS, load_law
from quad_plant.config import VEHICLE_PARAMS, quad_params
from quad_plant.references import Reference
from quadsil import frames, topics
from quadsil.messages import fill_wrench
from quadsil.ros import EXECUTOR_PARAM, LOCKSTEP_QOS, declare, from_time, run


def reference_from_pose(msg: PoseStamped) -> Reference:
    q = msg.pose.orientation
    roll, pitch, yaw = frames.quaternion_to_euler(q.x, q.y, q.z, q.w)
    return Reference(roll, pitch, yaw, msg.pose.position.z)


class ControllerNode(Node):
    def __init__(self) -> None:
        super().__init__(topics.CONTROLLER_NODE)
        cfg = declare(self, CONTROLLER_PARAMS + VEHICLE_PARAMS + [EXECUTOR_PARAM])
        law = load_law(cfg["law"])
        self.law = law(declare(self, law.PARAMS), quad_params(cfg))
        self.states: dict[int, Odometry] = {}
        self.references: dict[int, Reference] = {}
        self._command = WrenchStamped()  # refilled per step: publish copies it out
        self.command_pub = self.create_publisher(WrenchStamped, topics.WRENCH_COMMAND,
                                                 LOCKSTEP_QOS)
        self.create_subscription(Odometry, topics.STATE, self.on_state, LOCKSTEP_QOS)
        self.create_subscription(PoseStamped, topics.REFERENCE, self.on_reference, LOCKSTEP_QOS)

    def on_state(self, msg: Odometry) -> None:
        t_ns = from_time(msg.header.stamp)
        self.states[t_ns] = msg
        self.answer(t_ns)

    def on_reference(self, msg: PoseStamped) -> None:
        t_ns = from_time(msg.header.stamp)
        self.references[t_ns] = reference_from_pose(msg)
        self.answer(t_ns)

    def answer(self, t_ns: int) -> None:
        if t_ns not in self.states or t_ns not in self.references:
            return
        state = self.states.pop(t_ns)
        reference = self.references.pop(t_ns)
        pose, twist = state.pose.pose, state.twist.twist
        m = measurement_from_odometry(
            t_ns * 1e-9, (pose.position.x, pose.position.y, pose.position.z),
            (pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w),
            (twist.linear.x, twist.linear.y, twist.linear.z),
            (twist.angular.x, twist.angular.y, twist.angular.z))
        self.command_pub.publish(fill_wrench(self._command, state.header.stamp,
                                             self.law.compute(m, reference)))


def main(args: list[str] | None = None) -> int:
    return run(ControllerNode, args)
