from quad_plant.node import main
from quadsil.processes import exit_now

exit_now(main())
