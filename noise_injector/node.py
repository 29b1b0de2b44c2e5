"""Noise injector node: on the command path, controller -> injector -> plant.

Each /quad/wrench_command stamped t is answered with /quad/wrench_noise (the noise
alone) and /quad/wrench_applied (command + noise), both stamped t. The noise value at t
comes from the seeded generator and the stamp only, so runs are reproducible.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from noise_injector.colored import HeldNoise, rms_from_power
from noise_injector.config import NOISE_PARAMS
from quadsil import topics
from quadsil.ros import EXECUTOR_PARAM, LOCKSTEP_QOS, declare, from_time, run


def wrench_vector(msg: WrenchStamped) -> np.ndarray:
    """(U1, U2, U3, U4) carried by a WrenchStamped of the contract."""
    w = msg.wrench
    return np.array([w.force.z, w.torque.x, w.torque.y, w.torque.z])


def wrench_msg(stamp, frame_id: str, u: np.ndarray) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.wrench.force.z = float(u[0])
    msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = (float(v) for v in u[1:])
    return msg


class NoiseInjectorNode(Node):
    def __init__(self) -> None:
        super().__init__(topics.NOISE_NODE)
        cfg = declare(self, NOISE_PARAMS + [EXECUTOR_PARAM])
        self.noise = None
        if cfg["color"] != "none":
            rms = [rms_from_power(p, cfg["sample_time"]) for p in cfg["power"]]
            self.noise = HeldNoise(cfg["color"], cfg["sample_time"], rms, cfg["seed"],
                                   cfg["corner_frequency"])
        self.noise_pub = self.create_publisher(WrenchStamped, topics.WRENCH_NOISE, LOCKSTEP_QOS)
        self.applied_pub = self.create_publisher(WrenchStamped, topics.WRENCH_APPLIED,
                                                 LOCKSTEP_QOS)
        self.create_subscription(WrenchStamped, topics.WRENCH_COMMAND, self.on_command,
                                 LOCKSTEP_QOS)

    def on_command(self, msg: WrenchStamped) -> None:
        t_ns = from_time(msg.header.stamp)
        noise = np.zeros(4) if self.noise is None else self.noise.at(t_ns)
        self.noise_pub.publish(wrench_msg(msg.header.stamp, msg.header.frame_id, noise))
        self.applied_pub.publish(
            wrench_msg(msg.header.stamp, msg.header.frame_id, wrench_vector(msg) + noise))


def main(args: list[str] | None = None) -> int:
    return run(NoiseInjectorNode, args)
