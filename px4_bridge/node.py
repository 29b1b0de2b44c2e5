"""PX4-facing adapter node: the bench's contract in PX4's offboard conventions.

px4_msgs is not a wheel here, so PX4's field layouts travel in standard messages
(docs/interfaces.md, "PX4 adapter"); swapping in real px4_msgs changes this file only.

  /quad/state (Odometry, ENU/FLU)  ->  /fmu/out/vehicle_odometry (Odometry, NED/FRD)
  /fmu/in/vehicle_thrust_setpoint + /fmu/in/vehicle_torque_setpoint (Vector3Stamped,
  normalised FRD)  ->  /quad/wrench_command (WrenchStamped, N and N m, FLU)

Run with `python run_scenario.py NOISE external` and, in other terminals, this node and
the flight stack: python -m quad_controllers.px4_adapter --ros-args -p max_thrust:=125.2
A stack that answers each odometry with its stamp can lockstep; one on its own clock
needs --clock wallclock. The setpoint readers take the stack's QoS (BEST_EFFORT too),
and the node exits when the plant reports the end of the run.
"""

from __future__ import annotations

import sys

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future

from quad_controllers import px4
from quad_plant.model import QuadParams
from quadsil.contract import cdr, frames, topics
from quadsil.contract.messages import wrench_msg
from quadsil.contract.params import EXECUTOR_PARAM, Param
from quadsil.contract.ros import LOCKSTEP_QOS, READER_QOS, DeferredSubscription, declare, run

ODOMETRY_OUT = "/fmu/out/vehicle_odometry"
THRUST_IN = "/fmu/in/vehicle_thrust_setpoint"
TORQUE_IN = "/fmu/in/vehicle_torque_setpoint"
NED_FRAME, FRD_FRAME = "ned", "frd"

_V = QuadParams()
PARAMS = [
    Param("max_thrust", _V.max_thrust,
          "thrust at a normalised setpoint of -1 (all rotors at w_max)", "N", strictly_positive=True),
    Param("max_torque", [_V.max_torque] * 3, "torque at a normalised setpoint of 1, FRD x y z",
          "N m", length=3, strictly_positive=True),
    EXECUTOR_PARAM,
]


def px4_odometry(state: Odometry) -> Odometry:
    """VehicleOdometry's layout: NED position, q (FRD into NED), NED velocity, FRD rates."""
    p, q = state.pose.pose.position, state.pose.pose.orientation
    roll, pitch, yaw = frames.quaternion_to_euler(q.x, q.y, q.z, q.w)
    v, w = state.twist.twist.linear, state.twist.twist.angular
    out = Odometry()
    out.header.stamp = state.header.stamp
    out.header.frame_id, out.child_frame_id = NED_FRAME, FRD_FRAME
    pos = out.pose.pose.position
    pos.x, pos.y, pos.z = px4.enu_to_ned((p.x, p.y, p.z))
    qw, qx, qy, qz = px4.attitude_to_px4((q.x, q.y, q.z, q.w))
    o = out.pose.pose.orientation
    o.x, o.y, o.z, o.w = qx, qy, qz, qw
    vel = out.twist.twist.linear  # NED, as VehicleOdometry.velocity (velocity_frame NED)
    vel.x, vel.y, vel.z = px4.enu_to_ned(frames.body_to_world((v.x, v.y, v.z), roll, pitch, yaw))
    rates = out.twist.twist.angular
    rates.x, rates.y, rates.z = px4.flu_to_frd((w.x, w.y, w.z))
    return out


class Px4AdapterNode(Node):
    SPECS = PARAMS

    def __init__(self) -> None:
        super().__init__("px4_adapter")
        cfg = declare(self, PARAMS)
        self.max_thrust, self.max_torque = cfg["max_thrust"], cfg["max_torque"]
        self.thrust: dict[int, Vector3Stamped] = {}
        self.torque: dict[int, Vector3Stamped] = {}
        self.done = Future()
        self.odometry_pub = self.create_publisher(Odometry, ODOMETRY_OUT, LOCKSTEP_QOS)
        self.create_subscription(DiagnosticStatus, topics.RUN_STATUS,
                                 lambda m: self.done.done() or self.done.set_result(0), READER_QOS)
        # A flight stack often publishes BEST_EFFORT: each reader takes the publisher's QoS.
        self.setpoint_readers = [
            DeferredSubscription(self, Vector3Stamped, THRUST_IN,
                                 lambda m: self.on_setpoint(self.thrust, m)),
            DeferredSubscription(self, Vector3Stamped, TORQUE_IN,
                                 lambda m: self.on_setpoint(self.torque, m))]
        self.command_pub = None
        self._until_stack = self.create_timer(0.005, self.join_when_stack_matched,
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    def join_when_stack_matched(self) -> None:
        """Join the bench's contract only once the flight stack's side is matched.

        The run starts stepping when the contract's endpoints are matched; the stack's
        links are this node's own, so it shows itself to the run (reading /quad/state,
        publishing /quad/wrench_command) only when they are, and nothing is lost at the start.
        """
        readers = [reader.poll() for reader in self.setpoint_readers]
        if not all(readers) or any(r.get_publisher_count() < 1 for r in readers):
            return
        if self.odometry_pub.get_subscription_count() < 1:
            return
        self._until_stack.cancel()
        self.command_pub = self.create_publisher(WrenchStamped, topics.WRENCH_COMMAND,
                                                 LOCKSTEP_QOS)
        self.create_subscription(Odometry, topics.STATE,
                                 lambda m: self.odometry_pub.publish(px4_odometry(m)),
                                 READER_QOS)

    def on_setpoint(self, store: dict, msg: Vector3Stamped) -> None:
        t_ns = cdr.stamp_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)
        store[t_ns] = msg
        if t_ns in self.thrust and t_ns in self.torque:
            thrust, torque = self.thrust.pop(t_ns).vector, self.torque.pop(t_ns).vector
            # A half of a pair that lost its other half (best effort) is never joined.
            for older in (self.thrust, self.torque):
                for stamp in [s for s in older if s < t_ns]:
                    del older[stamp]
            u = px4.setpoints_to_wrench((thrust.x, thrust.y, thrust.z),
                                        (torque.x, torque.y, torque.z),
                                        self.max_thrust, self.max_torque)
            self.command_pub.publish(wrench_msg(msg.header.stamp, u))


def main(args: list[str] | None = None) -> int:
    return run(Px4AdapterNode, args)


if __name__ == "__main__":
    sys.exit(main())
