"""Colored noise: streaming generators (core) and the node that injects them."""
