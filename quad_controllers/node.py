"""Controller node: hosts one control law and answers every state with a command.

For each /quad/state stamped t it waits for the /quad/reference stamped t (they come
on separate topics, so either may arrive first), runs the law and publishes
/quad/wrench_command with the same stamp: force.z = U1 (N), torque = (U2, U3, U4) (N m),
body frame. Messages go in and out serialized (quad_contract.cdr), which costs less than
rclpy's message objects on the lockstep's critical path.
"""

from __future__ import annotations

from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from quad_controllers.base import measurement_from_odometry
from quad_controllers.laws import CONTROLLER_PARAMS, all_law_params, load_law
from quad_contract.vehicle import VEHICLE_PARAMS, quad_params
from quad_contract.references import Reference
from quad_contract import cdr, frames, topics
from quad_contract.messages import wrench_bytes
from quad_contract.params import EXECUTOR_PARAM
from quad_contract.ros import LOCKSTEP_QOS, READER_QOS, Heartbeat, NodeFailure, declare, run

State = tuple[int, int, tuple[float, ...], tuple[float, ...]]  # cdr.decode_odometry


def reference_from_pose(pose: tuple[float, ...]) -> Reference:
    """The Reference of a PoseStamped's (px, py, pz, qx, qy, qz, qw)."""
    roll, pitch, yaw = frames.quaternion_to_euler(*pose[3:7])
    return Reference(roll, pitch, yaw, pose[2])


def law_failure(law: str, t: float, err: BaseException) -> str:
    """One line for a law whose compute raised (or exited) at simulated time t (s)."""
    if isinstance(err, SystemExit):
        what = f"called sys.exit({err.code!r})"
    else:
        what = f"raised {type(err).__name__}" + (f": {err}" if str(err) else "")
    return f"law {law!r}: compute at t = {t:.3f} s {what}"


class ControllerNode(Node):
    # The built-in laws' gains are declared too, those of the law it hosts.
    SPECS = CONTROLLER_PARAMS + VEHICLE_PARAMS + [EXECUTOR_PARAM] + all_law_params()

    def __init__(self) -> None:
        super().__init__(topics.CONTROLLER_NODE)
        cfg = declare(self, CONTROLLER_PARAMS + VEHICLE_PARAMS + [EXECUTOR_PARAM])
        self.law_name = cfg["law"]
        law = load_law(self.law_name)
        self.law = law(declare(self, law.PARAMS), quad_params(cfg))
        self.states: dict[int, State] = {}
        self.references: dict[int, Reference] = {}
        self.heartbeat = heartbeat = Heartbeat(self)
        self.command_pub = heartbeat.watch("pub", topics.WRENCH_COMMAND, self.create_publisher(
            WrenchStamped, topics.WRENCH_COMMAND, LOCKSTEP_QOS))
        # The state topic as resolved (a sensor-noise run remaps it to /quad/state_measured).
        state = self.create_subscription(Odometry, topics.STATE, self.on_state, READER_QOS,
                                         raw=True)
        heartbeat.watch("sub", state.topic_name, state)
        heartbeat.watch("sub", topics.REFERENCE, self.create_subscription(
            PoseStamped, topics.REFERENCE, self.on_reference, READER_QOS, raw=True))

    def on_state(self, data: bytes) -> None:
        self.heartbeat.stepping()  # a no-op after the first state
        state = cdr.decode_odometry(data)
        t_ns = cdr.stamp_ns(state[0], state[1])
        self.states[t_ns] = state
        self.answer(t_ns)

    def on_reference(self, data: bytes) -> None:
        sec, nanosec, _, pose = cdr.decode_pose_stamped(data)
        t_ns = cdr.stamp_ns(sec, nanosec)
        self.references[t_ns] = reference_from_pose(pose)
        self.answer(t_ns)

    def answer(self, t_ns: int) -> None:
        if t_ns not in self.states or t_ns not in self.references:
            return
        sec, nanosec, pose, twist = self.states.pop(t_ns)
        reference = self.references.pop(t_ns)
        m = measurement_from_odometry(t_ns * 1e-9, pose[0:3], pose[3:7], twist[0:3], twist[3:6])
        try:
            command = self.law.compute(m, reference)
        except (Exception, KeyboardInterrupt, SystemExit) as err:  # the law's, named
            raise NodeFailure(law_failure(self.law_name, m.t, err)) from None
        self.command_pub.publish(wrench_bytes(sec, nanosec, command))


def main(args: list[str] | None = None) -> int:
    return run(ControllerNode, args)
