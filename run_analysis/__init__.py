"""Analysis of recorded runs: bags read back into arrays, step metrics, statistics, figures
and reports (pure, no rclpy). Reads the run folders the bench writes (quad_contract.runfolder)."""
