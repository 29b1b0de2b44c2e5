"""python -m quadsil NOISE CONTROLLER [options]: the same CLI as run_scenario.py."""
from quadsil.orchestration.cli import main_entry

main_entry()
