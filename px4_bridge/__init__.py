"""PX4 v1.16's own ROS 2 interface in the controller's place: px4_msgs, its commander, its frames."""
