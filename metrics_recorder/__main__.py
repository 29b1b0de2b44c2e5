import sys

from metrics_recorder.node import main

sys.exit(main())
