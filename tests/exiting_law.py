"""A plug-in module that exits at import (test_cli.py)."""
import sys

sys.exit(3)
