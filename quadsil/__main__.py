"""python -m quadsil NOISE CONTROLLER [options]: the same CLI as run_scenario.py.

python -m quadsil install-px4-msgs: build PX4's message types into this Python.
python -m quadsil install-betaflight-lockstep: build Betaflight's lockstep SITL binary.
python -m quadsil linearize LAW: each law's loop around hover, gain and phase margins.
python -m quadsil bode RUN: a chirp run's frequency response beside its law's model.
python -m quadsil psd: draw the paper's Fig. 1, the PSDs of the five noise colors.
"""
import sys

from quad_contract import signals

if sys.argv[1:2] == ["install-px4-msgs"]:
    from quadsil.px4_msgs_build import main
    sys.exit(main(sys.argv[2:]))
if sys.argv[1:2] == ["install-betaflight-lockstep"]:
    from quadsil.betaflight_lockstep_build import main
    sys.exit(main(sys.argv[2:]))
if sys.argv[1:2] == ["linearize"]:
    from quadsil.linearize import main
    sys.exit(main(sys.argv[2:]))
if sys.argv[1:2] == ["bode"]:
    from quadsil.linearize import bode_main
    sys.exit(bode_main(sys.argv[2:]))
if sys.argv[1:2] == ["psd"]:
    from quadsil.noise_figure import main
    sys.exit(main(sys.argv[2:]))

signals.record_interrupts_from_start()  # before the imports: they take 0.5 s
from quadsil.cli.run import main_entry  # noqa: E402

main_entry()
