"""One run as a ROS 2 graph: the orchestrator that starts its node processes in a ROS
domain of their own, connects and steps them, watches them and never lets one outlive it."""
