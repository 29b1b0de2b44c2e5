"""A metric over seeds in one line: n, mean, standard deviation and the 95 % confidence
interval of the mean (Student t), and how tables print it; which engine a report's runs
come from (pure)."""

from __future__ import annotations

import functools
import math
from collections import Counter
from dataclasses import dataclass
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
    """n, mean, standard deviation, 95 % confidence half-width, median and quartiles of the
    finite values.

    Parameters
    ----------
    values : list of float
        One metric over seeds; None and NaN (a metric that does not exist) are left out.

    Returns
    -------
    dict
        ``n`` (how many exist), ``mean``, ``std`` (n - 1), ``ci95`` (Student t half-width
        of the mean), ``median``, ``q1`` and ``q3`` (the quartiles, linear interpolation as
        numpy.percentile's default), in the values' units; NaN where undefined (std and
        ci95 for n < 2, the rest for n = 0).
    """
    x = finite(values)
    n = int(x.size)
    mean = float(np.mean(x)) if n else math.nan
    std = float(np.std(x, ddof=1)) if n > 1 else math.nan
    ci = float(_t975(n - 1) * std / math.sqrt(n)) if n > 1 else math.nan
    q1, median, q3 = (float(v) for v in np.percentile(x, [25, 50, 75])) if n else (math.nan,) * 3
    return {"n": n, "mean": mean, "std": std, "ci95": ci, "median": median, "q1": q1, "q3": q3}


def finite(values: Iterable[float | None]) -> np.ndarray:
    """The values that exist (not None, not NaN or inf), as an array.

    Parameters
    ----------
    values : iterable of float or None
        A metric over seeds.

    Returns
    -------
    ndarray
        The finite ones, in their order.
    """
    return np.array([v for v in values if v is not None and np.isfinite(v)], dtype=float)


@functools.cache
def _z975() -> float:
    from scipy.special import ndtri
    return float(ndtri(0.975))


def wilson_interval(k: int, n: int) -> tuple[float, float]:
    """The 95 % Wilson score interval of a fraction k / n (a settled or diverged fraction).

    Parameters
    ----------
    k, n : int
        How many of how many (runs).

    Returns
    -------
    (float, float)
        Its lower and upper ends, 0 to 1; (NaN, NaN) for n = 0. Unlike the normal
        approximation it never leaves [0, 1] and is not empty at k = 0 or k = n.
    """
    if n == 0:
        return math.nan, math.nan
    z, p = _z975(), k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # At k = 0 (k = n) the lower (upper) end is 0 (1) exactly; rounding left 3e-17, which
    # drew a negative error bar under a 0 % settled fraction.
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return low, high


BOOTSTRAP_RESAMPLES = 10_000


def bootstrap_ci(values: list[float], resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0
                 ) -> tuple[float, float]:
    """The 95 % percentile bootstrap interval of the mean of the finite values.

    Parameters
    ----------
    values : list of float
        One metric over seeds (None and NaN left out).
    resamples : int, optional
        Bootstrap resamples (10,000).
    seed : int, optional
        Seed of the resampling, so that a report is the same twice.

    Returns
    -------
    (float, float)
        The 2.5th and 97.5th percentiles of the resampled means, in the values' units;
        (NaN, NaN) for fewer than 2 values. It assumes no symmetric spread, so it never
        leaves the values' range (no negative overshoot).
    """
    x = finite(values)
    if x.size < 2:
        return math.nan, math.nan
    draws = np.random.default_rng(seed).integers(0, x.size, (resamples, x.size))
    low, high = np.percentile(x[draws].mean(axis=1), [2.5, 97.5])
    return float(low), float(high)


# The exact signed-rank test of fewer pairs cannot reach p < 0.05 (at best 2 / 2^5 for 5):
# below it the paired t-test compares, which assumes normal differences.
WILCOXON_MIN_PAIRS = 6
SIGNIFICANCE = 0.05


@dataclass(frozen=True)
class Paired:
    """Two laws on the seeds both have a metric for: their differences, tested."""

    test: str          # "paired t" or "Wilcoxon signed-rank"
    n: int             # common seeds
    difference: float  # mean of theirs - ours, in the metric's unit
    ci95: float        # paired Student t half-width of that mean
    p: float           # two-sided
    effect: float      # Cohen's d_z (paired t) or the matched-pairs rank-biserial r
    effect_name: str   # "d_z" or "r"

    def text(self) -> str:
        """The comparison as a verdict quotes it.

        Returns
        -------
        str
            ``paired t, n=5: difference 1.20 ± 0.40, p = 0.003, d_z = 2.9``.
        """
        return (f"{self.test}, n={self.n}: difference {fmt(self.difference)} ± "
                f"{fmt(self.ci95)}, p = {self.p:.2g}, {self.effect_name} = {self.effect:.2g}")


def paired_comparison(ours: dict, theirs: dict) -> Paired | None:
    """Compare two laws' metric on the seeds where both have it.

    Parameters
    ----------
    ours, theirs : dict
        seed -> the metric of that seed's run (NaN or None where it does not exist).

    Returns
    -------
    Paired or None
        The differences theirs - ours, tested two-sided: by Wilcoxon's signed-rank test
        (scipy.stats.wilcoxon: exact where it can be) from WILCOXON_MIN_PAIRS common seeds
        on, with the matched-pairs rank-biserial correlation as its effect size, else by
        the paired t-test with Cohen's d_z; None for fewer than 2 common seeds.
    """
    seeds = sorted(k for k in ours.keys() & theirs.keys()
                   if len(finite([ours[k], theirs[k]])) == 2)
    d = np.array([theirs[k] - ours[k] for k in seeds], dtype=float)
    n = int(d.size)
    if n < 2:
        return None
    mean, sd = float(np.mean(d)), float(np.std(d, ddof=1))
    ci = _t975(n - 1) * sd / math.sqrt(n)
    if n >= WILCOXON_MIN_PAIRS:
        p, r = _signed_rank(d)
        return Paired("Wilcoxon signed-rank", n, mean, ci, p, r, "r")
    if sd == 0:
        p, dz = (1.0, 0.0) if mean == 0 else (0.0, math.copysign(math.inf, mean))
    else:
        from scipy.special import stdtr
        t = mean / (sd / math.sqrt(n))
        p, dz = float(2 * stdtr(n - 1, -abs(t))), mean / sd
    return Paired("paired t", n, mean, ci, p, dz, "d_z")


def _signed_rank(d: np.ndarray) -> tuple[float, float]:
    """(two-sided p of Wilcoxon's signed-rank test, matched-pairs rank-biserial r) of d."""
    nonzero = d[d != 0]
    if nonzero.size == 0:
        return 1.0, 0.0
    from scipy.stats import rankdata, wilcoxon
    ranks = rankdata(np.abs(nonzero))
    plus, minus = float(ranks[nonzero > 0].sum()), float(ranks[nonzero < 0].sum())
    return float(wilcoxon(d).pvalue), (plus - minus) / (plus + minus)


# Where a metric cannot go: an interval of its mean that reaches past it is cut there and
# marked (Student t assumes a symmetric spread that a bounded quantity does not have).
LOWER_BOUNDS = {"rise_time": 0.0, "overshoot": 0.0, "settling_time": 0.0}
CROSSES_ZERO = "†"
CROSSES_ZERO_NOTE = (f"{CROSSES_ZERO} the interval (Student t, which assumes a symmetric spread) "
                     "reaches below 0, where the metric cannot be: it is cut at 0 and shown as "
                     "'mean (0 to upper end)'. 'n of N' counts the seeds where the metric "
                     "exists, of the seeds run: the mean is over those n, the others never rose "
                     "or never settled.")


def interval_text(summary: dict[str, float], lower_bound: float | None = None, digits: int = 2,
                  of: int | None = None) -> str:
    """A metric over seeds as a table prints it: ``mean ± 95 % CI (n=k)``.

    Parameters
    ----------
    summary : dict
        ``summarize``'s n, mean and ci95.
    lower_bound : float, optional
        Where the metric cannot go below (LOWER_BOUNDS): an interval that reaches past it
        is cut there and flagged with CROSSES_ZERO, ``mean (bound to high) †``.
    digits : int, optional
        Decimals of mean and CI.
    of : int, optional
        The seeds run: fewer with the metric reads ``n=k of N``, not as a mean of all.

    Returns
    -------
    str
        ``– (n=0)`` without a value, ``mean (n=1)`` for one seed; n is always shown.
    """
    n, mean, ci = summary["n"], summary["mean"], summary["ci95"]
    count = f"n={n}" if of is None or of == n else f"n={n} of {of}"
    if n == 0:
        return f"– ({count})"
    if n == 1:
        return f"{fmt(mean, digits)} ({count})"
    if lower_bound is not None and mean - ci < lower_bound:
        return (f"{fmt(mean, digits)} ({fmt(lower_bound, digits)} to {fmt(mean + ci, digits)}) "
                f"{CROSSES_ZERO} ({count})")
    return f"{fmt(mean, digits)} ± {fmt(ci, digits)} ({count})"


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
