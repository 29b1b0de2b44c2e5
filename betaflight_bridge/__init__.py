"""Betaflight SITL in the controller's place: the firmware process, its packets, the bridge node."""
