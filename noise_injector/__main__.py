"""`python -m noise_injector --ros-args ...`: the noise injector node (Fig. 1: python -m quadsil psd)."""

from noise_injector.node import main
from quad_contract.signals import exit_now

exit_now(main())
