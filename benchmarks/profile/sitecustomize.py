"""cProfile of every node's run, for finding where a node's time goes.

Loaded by Python at start-up when this folder is on PYTHONPATH and QUADSIL_PROFILE_DIR
is set; the orchestrator loads it, and every node forked from it inherits the wrapped
``quad_contract.ros.run``. Each node writes QUADSIL_PROFILE_DIR/NODE_PID.prof (read
it with ``python -m pstats``):

    PYTHONPATH=benchmarks/profile QUADSIL_PROFILE_DIR=/tmp/prof \\
        python run_scenario.py brown backstepping --no-metrics
"""

import os

_DIR = os.environ.get("QUADSIL_PROFILE_DIR")

if _DIR:
    import cProfile
    import sys

    from quad_contract import ros

    _run = ros.run

    def profiled_run(make_node, args=None):
        profiler = cProfile.Profile()
        profiler.enable()
        try:
            return _run(make_node, args)
        finally:
            profiler.disable()
            name = os.path.basename(os.path.dirname(sys.argv[0])) or "node"
            profiler.dump_stats(os.path.join(_DIR, f"{name}_{os.getpid()}.prof"))

    ros.run = profiled_run
