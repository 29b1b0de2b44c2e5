"""The control laws a controller node can host: built-in by name, or a plug-in by path.

A plug-in is ``package.module:ClassName``: a class with the built-in laws' interface
(quad_controllers.base.ControlLaw): a ``PARAMS`` list of quad_contract.params.Param,
``__init__(gains, vehicle)`` and ``compute(measurement, reference) -> (U1, U2, U3, U4)``.
"""

from __future__ import annotations

import importlib
import inspect
import numbers

from quad_controllers.backstepping import Backstepping
from quad_controllers.base import Measurement
from quad_controllers.lyapunov import Lyapunov
from quad_controllers.pid import PID
from quad_contract.vehicle import QuadParams
from quad_contract.references import Reference
from quad_contract.params import Param, ParamError

LAWS = {"pid": PID, "lyapunov": Lyapunov, "backstepping": Backstepping}

CONTROLLER_PARAMS = [
    Param("law", "backstepping", "control law: " + ", ".join(LAWS)
          + ", or a plug-in package.module:ClassName"),
]


class LawError(ParamError):
    """A law that cannot be loaded (a bad ``law`` parameter); the message is one line."""


def load_law(name: str) -> type:
    """The class of a built-in law or a plug-in, with its interface checked."""
    if name in LAWS:
        return LAWS[name]
    module_name, sep, class_name = name.partition(":")
    if not (sep and module_name and class_name):
        raise LawError(f"unknown law {name!r} (valid: {', '.join(LAWS)}, "
                       "or a plug-in package.module:ClassName)")
    try:
        module = importlib.import_module(module_name)
    except SystemExit as err:  # sys.exit() at import: it exited the run with no message
        raise LawError(f"plug-in law {name!r}: importing {module_name!r} called "
                       f"sys.exit({err.code!r})") from None
    except Exception as err:  # a plug-in can fail to import in any way
        raise LawError(f"plug-in law {name!r}: cannot import {module_name!r}: "
                       f"{type(err).__name__}: {err}") from None
    cls = getattr(module, class_name, None)
    if not inspect.isclass(cls):
        raise LawError(f"plug-in law {name!r}: {module_name} has no class {class_name!r}")
    problems = interface_problems(cls)
    if problems:
        raise LawError(f"plug-in law {name!r} does not implement the law interface: {problems}")
    return cls


def interface_problems(cls: type) -> str:
    """'' if cls looks like a law, else what is missing."""
    missing = []
    params = getattr(cls, "PARAMS", None)
    if not isinstance(params, list) or not all(isinstance(p, Param) for p in params):
        missing.append("PARAMS (a list of quad_contract.params.Param)")
    if not callable(getattr(cls, "compute", None)):
        missing.append("compute(measurement, reference)")
    else:
        try:
            inspect.signature(cls).bind(None, None)
        except TypeError:
            missing.append("__init__(gains, vehicle)")
    return ", ".join(missing)


def check_output(name: str, law: type, gains: dict, vehicle: QuadParams) -> None:
    """Make the law once and ask it for one command (at rest, at the origin, reference 0).

    Before any node starts: a law whose constructor or compute fails, or whose compute
    does not return four numbers (a fifth was silently dropped), is refused here.
    """
    at_rest = Measurement(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                          (0.0, 0.0, 0.0))
    try:
        u = list(law(gains, vehicle).compute(at_rest, Reference()))
        if any(isinstance(v, (str, bytes, bool)) or not isinstance(v, numbers.Real) for v in u):
            raise LawError(f"law {name!r}: compute returned {u!r}; expected 4 numbers "
                           f"(U1 in N, U2-U4 in N m)")   # float("1.5") took a text
        values = [float(v) for v in u]
    except LawError:
        raise
    except Exception as err:
        raise LawError(f"law {name!r}: a first command at rest raised "
                       f"{type(err).__name__}: {err}") from None
    if len(values) != 4:
        raise LawError(f"law {name!r}: compute returned {len(values)} values; "
                       f"expected 4 (U1 in N, U2-U4 in N m)")


def all_law_params() -> list[Param]:
    return [p for law in LAWS.values() for p in law.PARAMS]
