"""A node whose /quad/state reader asks for a deadline the plant never offers.

Such a reader can never match (rmw's QoS check: ERROR), so a run must refuse to step
and name the pair. It also publishes /quad/wrench_command, as a controller would.
"""
import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.qos import QoSProfile

rclpy.init()
node = rclpy.create_node("deadline_reader")
node.create_subscription(Odometry, "/quad/state", lambda msg: None,
                         QoSProfile(depth=10, deadline=Duration(seconds=0.05)))
node.create_publisher(WrenchStamped, "/quad/wrench_command", 10)
try:
    rclpy.spin(node)
except KeyboardInterrupt:
    pass
