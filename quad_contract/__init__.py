"""The contract layer: what every node imports (pure Python and rclpy helpers).

Topic names and types (topics), frames (frames), parameter specs (params), the wire
format (cdr, messages), the nodes' ROS helpers (ros) and signal handling (signals).
Nothing here imports a node package or quadsil.
"""
