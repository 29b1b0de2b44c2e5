"""quadsil: a ROS 2 software-in-the-loop bench for quadrotor controllers under colored noise.

This package holds what every node shares: frame conversions, the parameter schema,
the topic contract, the ROS helpers and the orchestrator behind ``run_scenario.py``.
"""

__version__ = "0.1.0"
