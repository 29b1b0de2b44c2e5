"""A scenario as data, checked before any process starts (pure, no rclpy): its files read
and merged (files), the keys that name a run, its labels, a plug-in law's probe, and its
description in words."""
