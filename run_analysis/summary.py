"""A metric over seeds in one line: n, mean, standard deviation and the 95 % confidence
interval of the mean (Student t), and how tables print it; which engine a report's runs
come from (pure)."""

from __future__ import annotations

import functools
import math
from collections import Counter
from pathlib import Path
from typing import Iterable

import numpy as np

from quad_contract.runfolder import ENGINE_BATCH, ENGINE_GRAPH, ENGINE_SIMULATE
from run_analysis.metrics import fmt


@functools.cache  # a report asks for a few degrees of freedom, hundreds of times
def _t975(dof: int) -> float:
    """Student t's 97.5 % quantile: scipy.special's inverse t distribution, which
    scipy.stats.t.ppf calls, without the 1.4 s more that importing scipy.stats takes
    (and imported here: python -m run_analysis plot needs none of it)."""
    from scipy.special import stdtrit
    return float(stdtrit(dof, 0.975))


def summarize(values: list[float]) -> dict[str, float]:
    """n, mean, standard deviation and 95 % confidence half-width of the finite values.

    Parameters
    ----------
    values : list of float
        One metric over seeds; None and NaN (a metric that does not exist) are left out.

    Returns
    -------
    dict
        ``n`` (how many exist), ``mean``, ``std`` (n - 1), ``ci95`` (Student t half-width
        of the mean), in the values' units; NaN where undefined (std and ci95 for n < 2).
    """
    x = np.array([v for v in values if v is not None and np.isfinite(v)], dtype=float)
    n = int(x.size)
    mean = float(np.mean(x)) if n else math.nan
    std = float(np.std(x, ddof=1)) if n > 1 else math.nan
    ci = float(_t975(n - 1) * std / math.sqrt(n)) if n > 1 else math.nan
    return {"n": n, "mean": mean, "std": std, "ci95": ci}


CROSSES_ZERO = "†"
CROSSES_ZERO_NOTE = (f"{CROSSES_ZERO} the interval reaches below 0, where overshoot cannot be: it "
                     "is shown as computed (Student t, which assumes a symmetric spread), so "
                     "read it as 'between 0 and the upper end'.")


def interval_text(summary: dict[str, float], bounded_below: bool = False, digits: int = 2
                  ) -> str:
    """A metric over seeds as a table prints it: ``mean ± 95 % CI (n=k)``.

    Parameters
    ----------
    summary : dict
        ``summarize``'s n, mean and ci95.
    bounded_below : bool, optional
        The quantity cannot be negative (overshoot): an interval that reaches below 0 is
        flagged with CROSSES_ZERO.
    digits : int, optional
        Decimals of mean and CI.

    Returns
    -------
    str
        ``– (n=0)`` without a value, ``mean (n=1)`` for one seed; n is always shown.
    """
    n, mean, ci = summary["n"], summary["mean"], summary["ci95"]
    if n == 0:
        return "– (n=0)"
    if n == 1:
        return f"{fmt(mean, digits)} (n=1)"
    flag = f" {CROSSES_ZERO}" if bounded_below and mean - ci < 0 else ""
    return f"{fmt(mean, digits)} ± {fmt(ci, digits)} (n={n}){flag}"


ENGINE_NOTES = {
    ENGINE_GRAPH: "Engine: graph, each run the ROS 2 graph of processes with a bag (the reference).",
    ENGINE_SIMULATE: ("Engine: simulate, each run the same closed loop computed in one process "
                      "(quadsil.simulate: the graph's arrays to 1e-9 in lockstep; no ROS, no "
                      "bag). Exploratory: a result that ends in a paper is the graph's "
                      "(run_campaign.py --engine graph)."),
    ENGINE_BATCH: ("Engine: batch, simulate's closed loop with many runs computed together as "
                   "arrays (each run simulate's to 1e-9; no ROS, no bag). Exploratory: a "
                   "result that ends in a paper is the graph's (run_campaign.py --engine graph)."),
}


def one_engine(engines: Iterable[str], where: Path) -> str:
    """The one engine that made a report's runs.

    Parameters
    ----------
    engines : iterable of str
        Each run's engine (``graph`` or ``simulate``).
    where : path
        The folder, for the message.

    Returns
    -------
    str
        The engine (``graph`` when there is no run).

    Raises
    ------
    ValueError
        Runs of two engines (one line, with how many of each): a report compares like with
        like, and the graph is the reference.
    """
    counts = Counter(engines)
    if len(counts) > 1:
        held = ", ".join(f"{n} of engine {name}" for name, n in sorted(counts.items()))
        raise ValueError(f"{where}: holds runs {held}; a report is of one engine's runs: "
                         f"report each from a folder of its own")
    return next(iter(counts), ENGINE_GRAPH)
