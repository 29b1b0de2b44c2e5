"""`python -m run_analysis CMD ...`: inspect recorded runs (run_analysis/cli.py)."""

import sys

from run_analysis.cli import main

sys.exit(main())
