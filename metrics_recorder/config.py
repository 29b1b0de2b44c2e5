"""Parameter specs of the recorder node (pure, no rclpy)."""

from quad_contract import topics
from quad_contract.params import Param

RECORDER_PARAMS = [
    Param("run_dir", "", "run folder; the bag goes to RUN_DIR/bag, the manifest beside it"),
    Param("run_info", "{}", "JSON object copied into the manifest (scenario, seed, versions)"),
    Param("topics", list(topics.BASE_TOPICS), "topics to record",
          choices=tuple(topics.TYPES)),
    Param("drain_timeout", 5.0, "wall-clock seconds to wait for in-flight messages after "
          "the plant reports the end of the run", "s", strictly_positive=True),
]
