#!/usr/bin/env python3
"""python run_scenario.py NOISE CONTROLLER [options]: the CLI is quadsil/cli/run.py."""
import sys

try:
    from quad_contract import signals

    signals.record_interrupts_from_start()  # before the imports: they take 0.5 s
    from quadsil.cli.run import main_entry
except KeyboardInterrupt:  # before the line above took effect; nothing has started
    print("interrupted before anything started; nothing was written", file=sys.stderr)
    sys.exit(130)

main_entry()
