"""A node from outside the run that publishes into it: python tests/intruder.py TOPIC.

On /quad/wrench_command it sends commands stamped 0 (a second controller started by
mistake); on /quad/state, junk states stamped 0. rclpy's defaults, 100 Hz of wall time.
"""
import sys

import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry

topic = sys.argv[1]
kind = Odometry if topic.endswith("state") else WrenchStamped
rclpy.init()
node = rclpy.create_node("intruder")
pub = node.create_publisher(kind, topic, 10)


matched = False


def junk() -> None:
    global matched
    if not matched and pub.get_subscription_count() > 0:
        matched = True
        print("matched", flush=True)  # a node of the run reads what we send from now on
    msg = kind()
    if kind is WrenchStamped:
        msg.wrench.force.z = 20.0
    else:
        msg.pose.pose.position.z = 5.0
    pub.publish(msg)


node.create_timer(0.01, junk)
print("publishing", flush=True)
try:
    rclpy.spin(node)
except KeyboardInterrupt:
    pass
