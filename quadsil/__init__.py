"""quadsil: a ROS 2 software-in-the-loop bench for quadrotor controllers under colored noise.

The top floor of three: ``quadsil.scenario``, ``quadsil.graph``, ``quadsil.engines`` and
``quadsil.campaigns`` run scenarios and campaigns, ``quadsil.api`` is the Python API and
``quadsil.cli`` the command lines, on top of the node packages (quad_plant,
quad_controllers, noise_injector, metrics_recorder, the flight-stack bridges) and the
analysis (run_analysis), which import only the bottom, ``quad_contract``. Imports point
down, with no cycle (tests/test_layers.py; README, "Layout").
"""

from quadsil.version import __version__  # noqa: F401

# The Python API (docs/api.md), imported on first use: the CLIs and the tools import this
# package, and most of them need neither the graph nor rclpy behind the API.
__all__ = ["run", "simulate", "simulate_batch", "load", "campaign", "build_scenario", "Run",
           "Simulation", "Table", "RunError"]


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


def __getattr__(name: str):
    if name in __all__:
        from quadsil import api
        return getattr(api, name)
    raise AttributeError(f"module 'quadsil' has no attribute {name!r}")
