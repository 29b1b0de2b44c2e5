import sys

from quad_controllers.node import main

sys.exit(main())
