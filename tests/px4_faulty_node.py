"""PX4's offboard example that misbehaves once it flies: the faults a PX4 user's node can
commit, for tests/test_px4_graph.py.

python tests/px4_faulty_node.py --ros-args -p fault:=FAULT -p at:=100
(FAULT: disarm, huge_thrust, nan_thrust, command_flood, silent or never_arm)

At its AT-th odometry it disarms (VehicleCommand 400, param1 0), or from then on sends a
thrust of -1e30 or NaN, or 20 VehicleCommands per odometry, or no more heartbeat
(OffboardControlMode; its setpoints go on); before that it is the example, unchanged.
never_arm: it streams its heartbeat and switches to offboard, but never arms.
"""

import importlib.util
import math
from pathlib import Path

import rclpy

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "px4_offboard_control.py"
spec = importlib.util.spec_from_file_location("px4_offboard_control", EXAMPLE)
example = importlib.util.module_from_spec(spec)
spec.loader.exec_module(example)


class FaultyOffboardControl(example.OffboardControl):
    def __init__(self) -> None:
        super().__init__()
        self.fault = self.declare_parameter("fault", "disarm").value
        self.at = self.declare_parameter("at", 100).value
        self.seen = 0

    def vehicle_odometry_callback(self, vehicle_odometry):
        self.seen += 1
        if self.seen == self.at and self.fault == "disarm":
            self.publish_vehicle_command(
                example.VehicleCommand.VEHICLE_CMD_COMPONENT_ARM_DISARM, param1=0.0)
        if self.seen >= self.at and self.fault == "command_flood":
            for _ in range(20):   # an unsupported command, 20 per odometry
                self.publish_vehicle_command(example.VehicleCommand.VEHICLE_CMD_DO_SET_HOME)
        super().vehicle_odometry_callback(vehicle_odometry)

    def arm(self):
        if self.fault != "never_arm":
            super().arm()

    def publish_offboard_control_heartbeat_signal(self):
        if self.seen < self.at or self.fault != "silent":
            super().publish_offboard_control_heartbeat_signal()

    def publish_setpoints(self):
        if self.seen < self.at or self.fault not in ("huge_thrust", "nan_thrust"):
            return super().publish_setpoints()
        thrust = -1e30 if self.fault == "huge_thrust" else math.nan
        sample = self.vehicle_odometry.timestamp_sample
        self.thrust_setpoint_publisher.publish(example.VehicleThrustSetpoint(
            timestamp_sample=sample, xyz=[0.0, 0.0, thrust]))
        self.torque_setpoint_publisher.publish(example.VehicleTorqueSetpoint(
            timestamp_sample=sample, xyz=[0.0, 0.0, 0.0]))


def main() -> None:
    rclpy.init()
    rclpy.spin(FaultyOffboardControl())


if __name__ == "__main__":
    main()
