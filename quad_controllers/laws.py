"""Registry of the built-in control laws, by the name a scenario uses."""

from __future__ import annotations

from quad_controllers.backstepping import Backstepping
from quad_controllers.lyapunov import Lyapunov
from quad_controllers.pid import PID
from quadsil.params import Param

LAWS = {"pid": PID, "lyapunov": Lyapunov, "backstepping": Backstepping}

CONTROLLER_PARAMS = [
    Param("law", "backstepping", "control law hosted by the node", choices=tuple(LAWS)),
]


def law_params(name: str) -> list[Param]:
    """Specs of one law's gains and options."""
    return list(LAWS[name].PARAMS)


def all_law_params() -> list[Param]:
    return [p for law in LAWS.values() for p in law.PARAMS]
