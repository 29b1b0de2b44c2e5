from px4_bridge.node import main
from quadsil.contract.signals import exit_now

exit_now(main())
