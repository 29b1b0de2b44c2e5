"""python -m quadsil NOISE CONTROLLER [options]: the same CLI as run_scenario.py."""
from quadsil.cli import main_entry

main_entry()
