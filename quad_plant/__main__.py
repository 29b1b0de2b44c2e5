from quad_plant.node import main
from quadsil.ros import exit_now

exit_now(main())
