#!/usr/bin/env python3
"""python run_scenario.py NOISE CONTROLLER [options]: the CLI is quadsil/orchestration/cli.py."""
from quadsil.orchestration.cli import main_entry

main_entry()
