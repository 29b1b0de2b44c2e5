from betaflight_bridge.node import main
from quad_contract.signals import exit_now

exit_now(main())
