"""The engines that compute a run without ROS, through the graph's lockstep rule: one run
in one process (closed_loop, engine simulate) and many runs at once as arrays (batch)."""
