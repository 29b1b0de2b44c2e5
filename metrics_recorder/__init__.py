"""Recording runs into rosbag2 (MCAP) bags, and reading them back into metrics."""
