from quad_plant.node import main
from quad_contract.signals import exit_now

exit_now(main())
