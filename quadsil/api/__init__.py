"""The researcher's Python API: run scenarios, load runs, run campaigns (docs/api.md).

    import quadsil
    run = quadsil.run("brown", "backstepping", duration=5, seed=3)
    run.metrics()              # step metrics, as `python -m run_analysis metrics`
    run.t, run.euler           # NumPy arrays, one row per control step
    quadsil.load(run.run_dir)  # the same object, any day later

``run`` starts the same multi-process graph as `run_scenario.py`; the CLI is a layer
over these functions. Bad input raises ValueError with the line the CLI prints; a run
that starts and does not finish raises RunError (its folder stays, for ``load``).

The package has three parts: ``checks`` (the arguments, one line each), ``results``
(``Run``, ``Simulation``, ``Table``) and ``functions`` (what the names below do).
"""


from quadsil.api.checks import (CLI_NAMES, NOISE_LEVELS, PYTHON_NAMES, ArgumentError,  # noqa: F401
                                build_scenario, check_domain, check_out_dir, check_tags,
                                check_wait, default_out)
from quadsil.api.functions import (campaign, campaign_out, run, run_scenario,  # noqa: F401
                                   simulate, simulate_batch)
from quadsil.api.results import Run, Signals, Simulation, Table, load  # noqa: F401
from quadsil.errors import RunError  # noqa: F401
