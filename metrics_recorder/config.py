"""Parameter specs of the recorder node (pure, no rclpy)."""

from quad_contract import topics
from quad_contract.params import Param
from quad_contract.runfolder import DEFAULT_METRICS_WINDOW

RECORDER_PARAMS = [
    Param("run_dir", "", "run folder; the bag goes to RUN_DIR/bag, the manifest beside it"),
    Param("run_info", "{}", "JSON object copied into the manifest (scenario, seed, versions)"),
    Param("topics", list(topics.BASE_TOPICS), "topics to record",
          choices=tuple(topics.TYPES)),
    Param("drain_timeout", 5.0, "wall-clock seconds to wait for in-flight messages after "
          "the plant reports the end of the run", "s", strictly_positive=True),
    # Not used by the recorder: it is the run's, kept in the manifest (metrics_window_s),
    # and the analysis scores each step over it (run_analysis.metrics).
    Param("metrics_window", DEFAULT_METRICS_WINDOW, "seconds after each step over which its "
          "metrics are computed (or to the axis's next step, if sooner)", "s",
          strictly_positive=True, high=1e6),
]
