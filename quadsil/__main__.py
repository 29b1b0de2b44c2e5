"""python -m quadsil NOISE CONTROLLER [options]: the same CLI as run_scenario.py.

python -m quadsil install-px4-msgs: build PX4's message types into this Python.
"""
import sys

if sys.argv[1:2] == ["install-px4-msgs"]:
    from quadsil.px4_msgs_build import main
    sys.exit(main(sys.argv[2:]))

from quadsil.orchestration.cli import main_entry  # noqa: E402

main_entry()
