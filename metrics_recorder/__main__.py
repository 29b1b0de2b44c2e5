"""`python -m metrics_recorder recover RUN`; with --ros-args it is the recorder node."""

import sys

if "--ros-args" not in sys.argv:  # no subcommand, or a wrong one: the CLI says what there is
    from metrics_recorder.cli import main
    sys.exit(main())
else:
    from metrics_recorder.node import main
    from quad_contract.signals import exit_now
    exit_now(main())
