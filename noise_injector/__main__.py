import sys

from noise_injector.node import main

sys.exit(main())
