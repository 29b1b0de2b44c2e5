"""The OS4 quadrotor plant: the nonlinear model (core) and the node that owns /clock."""
