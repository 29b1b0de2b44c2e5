# PX4 v1.16's own ROS 2 interface in the controller's place: the PX4 adapter
# (px4_bridge) speaks px4_msgs to a user's offboard node, which joins
# from outside the run (docs/flight_stacks.md, "PX4"). Needs PX4's message types:
# python -m pip install -e '.[px4]' && python -m quadsil install-px4-msgs
# Lockstep (the default) for a node that answers each vehicle_odometry; a node that
# computes on its own timer needs --clock wallclock.
controller:
  ros__parameters:
    px4.offboard_loss_timeout: 1.0      # s, PX4's COM_OF_LOSS_T default
