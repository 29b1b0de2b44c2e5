import sys

from quad_plant.node import main

sys.exit(main())
