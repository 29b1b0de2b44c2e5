"""The contract layer: what every node imports (pure Python and rclpy helpers). Nothing
here imports a node package or quadsil.

- the public API: topic names and types (topics), frames (frames), the vehicle's
  parameters (vehicle), the references (references), the paper's names (paper);
- parameters: declarative specs (params), the command lines' parser (arguments);
- the wire and the bag: CDR (cdr, messages), the run folder and its manifest
  (runfolder), a bag's integrity (integrity), PX4's types (px4_types);
- the rules: lockstep stepping (stepping), a run's status (status);
- the process: the nodes' ROS helpers (ros), signals (signals), threads (threads),
  locks (locks), the dead participants' shared memory (shm).
"""
