"""A run's signals in the formats people open: CSV, Parquet, MATLAB's .mat and PX4's
ULog (pure, no rclpy). ``Run.to_csv`` and its siblings in the API, and ``python -m
run_analysis export RUN FILE``, call these.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np

from quad_contract.vehicle import QuadParams
from run_analysis.columns import columns
from run_analysis.tidy import table_labels


def _csv(path: Path, run: Any, vehicle: QuadParams | None = None) -> Path:
    """The columns (run_analysis.columns) as CSV: a header row, then one row per control
    step, 9 significant digits, SI units in each name."""
    named = columns(run)
    np.savetxt(path, np.column_stack(list(named.values())), delimiter=",",
               header=",".join(named), comments="", fmt="%.9g")
    return Path(path)


def _parquet(path: Path, run: Any, vehicle: QuadParams | None = None) -> Path:
    """The columns as a Parquet file (pandas and pyarrow: the ``parquet`` extra)."""
    pandas = optional("pandas", "parquet")
    optional("pyarrow", "parquet")
    pandas.DataFrame(columns(run)).to_parquet(path, index=False)
    return Path(path)


def _mat(path: Path, run: Any, vehicle: QuadParams | None = None) -> Path:
    """The columns as a MATLAB .mat file (scipy.io.savemat, version 5): each signal a column
    vector under its column name, and ``run``, a struct of what names the run."""
    from scipy.io import savemat
    labels = {k: ("" if v is None else v) for k, v in table_labels(run.manifest).items()
              if isinstance(v, (str, int, float)) or v is None}
    savemat(path, {**columns(run), "run": labels}, oned_as="column")
    return Path(path)


def _ulog(path: Path, run: Any, vehicle: QuadParams | None = None) -> Path:
    """The run as a PX4 ULog file (run_analysis.ulog)."""
    from run_analysis import ulog
    return ulog.write_ulog(path, run, vehicle)


WRITERS: dict[str, Callable[..., Path]] = {".csv": _csv, ".parquet": _parquet, ".mat": _mat,
                                          ".ulg": _ulog}


def export(path: Path, run: Any, vehicle: QuadParams | None = None,
           suffix: str | None = None) -> Path:
    """Write a run in the format its file name says (or suffix, whatever the name).

    Parameters
    ----------
    path : path
        The file: .csv, .parquet, .mat or .ulg.
    run : RunData
        A run's arrays.
    vehicle : QuadParams, optional
        Its vehicle (the ULog's normalised setpoints); Table 1's by default.
    suffix : str, optional
        The format, as a suffix (``.csv``), for a file named otherwise.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        Another suffix (one line, naming the valid ones).
    """
    path = Path(path)
    suffix = (suffix or path.suffix).lower()
    writer = WRITERS.get(suffix)
    if writer is None:
        raise ValueError(f"{path}: unknown format {suffix or '(no suffix)'!r} (valid: "
                         f"{', '.join(WRITERS)})")
    return writer(path, run, vehicle)


def optional(module: str, extra: str):
    """An optional dependency, or ImportError naming the extra that installs it.

    Parameters
    ----------
    module : str
        Its import name.
    extra : str
        The quadsil extra that installs it.

    Returns
    -------
    module
        The imported module.
    """
    try:   # __import__, as an import statement: a test stands in for a missing module there
        __import__(module)
    except ImportError:
        raise ImportError(f"this needs {module}, which quadsil does not require: "
                          f"pip install -e '.[{extra}]' (or pip install {module})") from None
    return sys.modules[module]
