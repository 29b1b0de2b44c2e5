#!/usr/bin/env python3
"""python run_scenario.py NOISE CONTROLLER [options]: the CLI is quadsil/cli.py."""
from quadsil.cli import main_entry

main_entry()
