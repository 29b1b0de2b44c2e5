"""`python -m metrics_recorder CMD ...` inspects runs; with --ros-args it is the recorder node."""

import sys

from metrics_recorder.cli import COMMANDS

if len(sys.argv) > 1 and sys.argv[1] in COMMANDS + ("-h", "--help"):
    from metrics_recorder.cli import main
    sys.exit(main())
else:
    from metrics_recorder.node import main
    from quadsil.contract.signals import exit_now
    exit_now(main())
