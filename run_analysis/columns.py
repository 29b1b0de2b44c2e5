"""A run's signals by name, in SI units: the columns of ``Run.to_dataframe`` and the names
``python -m run_analysis plot --psd`` takes (pure)."""

from __future__ import annotations

from typing import Any

import numpy as np

# RunData's arrays: what a bag is read into, and what a simulated run's signals.npz holds.
ARRAYS = ("t", "position", "velocity", "euler", "reference", "command", "noise", "applied",
          "rotor_speeds")
WRENCH_UNITS = ("u1_n", "u2_nm", "u3_nm", "u4_nm")
# (name, RunData array, column; None for a 1-D array), SI units in the name.
COLUMNS = (
    [("t_s", "t", None)]
    + [(f"{c}_m", "position", i) for i, c in enumerate("xyz")]
    + [(f"v{c}_m_s", "velocity", i) for i, c in enumerate("xyz")]
    + [(f"{a}_rad", "euler", i) for i, a in enumerate(("roll", "pitch", "yaw"))]
    + [(f"reference_{a}", "reference", i)
       for i, a in enumerate(("roll_rad", "pitch_rad", "yaw_rad", "altitude_m"))]
    + [(f"{kind}_{u}", kind, i) for kind in ("command", "noise", "applied")
       for i, u in enumerate(WRENCH_UNITS)]
    + [(f"rotor_{i + 1}_rad_s", "rotor_speeds", i) for i in range(4)])
NAMES = tuple(name for name, _, _ in COLUMNS)
UNITS = (("_rad_s", "rad/s"), ("_m_s", "m/s"), ("_rad", "rad"), ("_nm", "N m"), ("_n", "N"),
         ("_m", "m"), ("_s", "s"))   # a name's last part, longest first
# A response and its reference: its spectrum is the error's, not the step's own.
REFERENCES = {"roll_rad": "reference_roll_rad", "pitch_rad": "reference_pitch_rad",
              "yaw_rad": "reference_yaw_rad", "z_m": "reference_altitude_m"}


def unit_of(name: str) -> str:
    """The SI unit a signal's name ends with.

    Parameters
    ----------
    name : str
        One of NAMES.

    Returns
    -------
    str
        ``'rad/s'`` for ``rotor_1_rad_s``, ``'N m'`` for ``noise_u2_nm``, ``'rad'`` for
        ``roll_rad``.
    """
    return next(unit for suffix, unit in UNITS if name.endswith(suffix))


def columns(data: Any) -> dict[str, np.ndarray]:
    """Every signal of a run as a named column.

    Parameters
    ----------
    data : RunData
        A run's signals (run_analysis.reader.load_run, or a Simulation's data).

    Returns
    -------
    dict of str to ndarray
        NAMES -> (K,) array, one row per control step, SI units in each name.
    """
    return {name: column(data, name) for name in NAMES}


def column(data: Any, name: str) -> np.ndarray:
    """One named signal of a run.

    Parameters
    ----------
    data : RunData
        A run's signals.
    name : str
        One of NAMES (``roll_rad``, ``noise_u2_nm``, ``rotor_1_rad_s``, ...).

    Returns
    -------
    (K,) ndarray
        The signal, one value per control step, in the unit its name says.

    Raises
    ------
    ValueError
        An unknown name (one line, naming the valid ones).
    """
    check_name(name)
    _, field, index = next(c for c in COLUMNS if c[0] == name)
    values = getattr(data, field)
    return values if index is None else values[:, index]


def check_name(name: str) -> None:
    """Refuse a name that is no signal's.

    Parameters
    ----------
    name : str
        A signal's name, as ``column`` takes it.

    Raises
    ------
    ValueError
        One line, naming the valid names.
    """
    if name not in NAMES:
        raise ValueError(f"signal {name!r}: expected one of {', '.join(NAMES)}")
