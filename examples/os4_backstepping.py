"""The paper's backstepping law on the contract's messages, for the example controllers.

Written only against docs/interfaces.md and importing nothing from the project: Eqs.
41-65 with the project's documented mends (docs/controllers.md), Table 4 gains, Table 1
vehicle (thrust coefficient 3.13e-5). Shared by external_controller.py and
timer_controller.py, which differ only in when they compute.
"""

import math

# Table 1 and Table 4.
M, G, L, B, D = 0.65, 9.81, 0.23, 3.13e-5, 7.5e-7
IX, IY, IZ, JR, W_MAX, T_MAX = 7.5e-3, 7.5e-3, 1.3e-2, 6.5e-5, 1000.0, 0.15
A = (8.6, 6.9, 8.1, 3.9, 8.4, 4.1, 1.4, 5.9)
HOVER = (M * G, 0.0, 0.0, 0.0)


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


def command(state, reference, last):
    """(U1, U2, U3, U4) from a nav_msgs/Odometry and a geometry_msgs/PoseStamped.

    last is the previous command (the gyroscopic term needs the rotor speeds it gave).
    """
    q = state.pose.pose.orientation
    roll, pitch, yaw = euler(q.x, q.y, q.z, q.w)
    cf, sf, ct, st = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    v, w = state.twist.twist.linear, state.twist.twist.angular   # body frame
    dz = -st * v.x + ct * sf * v.y + ct * cf * v.z                # world z velocity
    tt, sec = math.tan(pitch), 1.0 / ct                            # Eqs. 6-7
    droll = w.x + tt * sf * w.y + tt * cf * w.z
    dpitch = cf * w.y - sf * w.z
    dyaw = sec * sf * w.y + sec * cf * w.z
    rq = reference.pose.orientation
    r_roll, r_pitch, r_yaw = euler(rq.x, rq.y, rq.z, rq.w)
    a1, a2, a3, a4, a5, a6, a7, a8 = A
    w_r = rotor_speed_sum(last)
    z1, z3, z5 = wrap(r_roll - roll), wrap(r_pitch - pitch), wrap(r_yaw - yaw)
    z2, z4, z6 = droll - a1 * z1, dpitch - a3 * z3, dyaw - a5 * z5
    z7 = reference.pose.position.z - state.pose.pose.position.z
    z8 = dz - a7 * z7
    u2 = IX / L * (z1 - (IY - IZ) / IX * dpitch * dyaw - JR / IX * dpitch * w_r
                   - a1 * (z2 + a1 * z1) - a2 * z2)
    u3 = IY / L * (z3 - (IZ - IX) / IY * droll * dyaw + JR / IY * droll * w_r
                   - a3 * (z4 + a3 * z3) - a4 * z4)
    u4 = IZ * (z5 - (IX - IY) / IZ * droll * dpitch - a5 * (z6 + a5 * z5) - a6 * z6)
    u1 = M / max(cf * ct, 0.1) * (z7 + G - a7 * (z8 + a7 * z7) - a8 * z8)
    return (u1, u2, u3, u4)


def wrench(msg_type, stamp, u):
    """A geometry_msgs/WrenchStamped (msg_type) carrying U1..U4 in base_link."""
    cmd = msg_type()
    cmd.header.stamp, cmd.header.frame_id = stamp, "base_link"
    cmd.wrench.force.z = float(u[0])
    cmd.wrench.torque.x, cmd.wrench.torque.y, cmd.wrench.torque.z = (float(v) for v in u[1:])
    return cmd


FLUSH_S = 1.0  # s to wait, at the end, for each reader to acknowledge the last command


def spin_until_run_ends(node):
    """rclpy.spin until the plant publishes /quad/run_status (or Ctrl-C); always clean up.

    At the end, each publisher first waits until its readers have the last command: a
    node destroyed at once took its writer, and that command, before the recorder had it
    (the bag one command short, the run "incomplete").
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.duration import Duration
    from rclpy.executors import ExternalShutdownException

    ended = []
    node.create_subscription(DiagnosticStatus, "/quad/run_status",
                             lambda msg: ended.append(msg.message), 10)
    try:
        while rclpy.ok() and not ended:
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if ended and rclpy.ok():
            for publisher in list(node.publishers):
                publisher.wait_for_all_acked(Duration(seconds=FLUSH_S))
        node.destroy_node()
        rclpy.try_shutdown()
    if ended:
        node.get_logger().info(f"run ended: {ended[0]}")
    return 0
