"""The paper's claim, checked: backstepping has the least overshoot and the shortest
settling time under all noise types (pure, no rclpy).

A cell is one (noise color, controller, axis): the first-step metrics of each seed's run,
a list of ``Cell``. With one seed the values are compared as they are. With several, the
laws flew the same seeds, so backstepping is compared with each other law on the seeds
both have the metric for, a paired test (summary.paired_comparison); where they share
fewer than 2 such seeds, the means are compared through their 95 % confidence intervals.
Where the test (or the intervals) cannot tell them apart the verdict is "not separable"
rather than a win or a loss.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Union

from run_analysis.metrics import AXES, fmt
from run_analysis.summary import SIGNIFICANCE, paired_comparison, summarize


@dataclass(frozen=True)
class Cell:
    """First-step metrics of one run on one axis: s, %, s (NaN where there is none)."""

    rise_time: float
    overshoot: float
    settling_time: float
    seed: int | None = None   # the run's: the laws fly the same seeds, compared in pairs


Cells = dict[tuple[str, str, str], Union[Cell, list[Cell]]]  # (noise, controller, axis)

CLAIMED = "backstepping"
CLAIM_METRICS = (("overshoot", "least overshoot"), ("settling_time", "shortest settling time"))
CLAIM_RULE = (
    "Checked per (noise color, axis) cell on the first step of each axis, for each metric "
    "on its own. It holds in a cell when backstepping's value exists and is smaller than "
    "every other controller's; a tie does not count for backstepping. A controller with no "
    "value (it never settled; for overshoot, it never reached 90 % of its step, so its "
    "0 % overshoot is no achievement) cannot win and counts as worse. With several seeds "
    "the value is the mean over the seeds where the metric exists, with its 95 % CI "
    "(Student t). The laws fly the same seeds, so backstepping is compared with each other "
    "controller on the seeds where both have the metric (a seed where either has none "
    "is left out of the pairs), by Wilcoxon's "
    "signed-rank test from 6 such seeds on (fewer cannot reach p < 0.05), by the paired "
    "t-test below, two-sided at p < 0.05, each named with its effect size (the "
    "rank-biserial r; Cohen's d_z) and the mean difference with its 95 % CI. Backstepping "
    "wins against a controller when its values are significantly lower, loses when they are "
    "significantly higher, and is 'not separable' otherwise; with fewer than 2 common seeds "
    "it wins only when its whole interval lies below the other's and loses when the "
    "other's lies wholly below its own. Every cell where backstepping and another controller ran is in the "
    "count, so both metrics have the same denominator. `none` is not a noise type and is "
    "left out.")


@dataclass(frozen=True)
class Estimate:
    """A metric over seeds: mean, its 95 % CI half-width (0 for one seed), seeds with it."""

    mean: float
    ci: float
    n: int

    @property
    def low(self) -> float:
        """The interval's lower end, in the metric's unit."""
        return self.mean - self.ci

    @property
    def high(self) -> float:
        """The interval's upper end, in the metric's unit."""
        return self.mean + self.ci

    def text(self) -> str:
        """The estimate as a verdict quotes it.

        Returns
        -------
        str
            ``mean`` for one seed, ``mean ± ci`` for several.
        """
        return fmt(self.mean) if self.ci == 0 else f"{fmt(self.mean)} ± {fmt(self.ci)}"


def samples(cell: Cell | list[Cell] | None) -> list[Cell]:
    """A cell's runs as a list.

    Parameters
    ----------
    cell : Cell, list of Cell or None
        One run's metrics, several seeds', or none.

    Returns
    -------
    list of Cell
        Empty for None.
    """
    if cell is None:
        return []
    return [cell] if isinstance(cell, Cell) else list(cell)


def _claim_value(cell: Cell, key: str) -> float:
    """The metric as the claim compares it: NaN when there is none, or when it does not count."""
    if key == "overshoot" and not math.isfinite(cell.rise_time):
        return math.nan  # never rose: no overshoot to be proud of
    return getattr(cell, key)


def estimate(cell: Cell | list[Cell] | None, key: str) -> Estimate | None:
    """The claim's value of a cell over its seeds.

    Parameters
    ----------
    cell : Cell, list of Cell or None
        The seeds' first-step metrics on one axis.
    key : {"overshoot", "settling_time"}
        The metric; an overshoot of a run that never rose does not count.

    Returns
    -------
    Estimate or None
        Mean, 95 % CI half-width (0 for one seed) and n, in the metric's unit (%, s); None
        when no seed has the metric.
    """
    s = summarize([_claim_value(c, key) for c in samples(cell)])
    if s["n"] == 0:
        return None
    return Estimate(s["mean"], s["ci95"] if s["n"] > 1 else 0.0, s["n"])


def by_seed(cell: Cell | list[Cell] | None, key: str) -> dict[int, float]:
    """A cell's claim values by seed (the runs that name their seed).

    Parameters
    ----------
    cell : Cell, list of Cell or None
        The seeds' first-step metrics on one axis.
    key : {"overshoot", "settling_time"}
        The metric, as the claim counts it (an overshoot that never rose: none).

    Returns
    -------
    dict of int to float
        seed -> value (NaN where it does not exist).
    """
    return {c.seed: _claim_value(c, key) for c in samples(cell) if c.seed is not None}


def winners(cells: Cells, noise: str, axis: str, key: str, controllers: list[str]) -> list[str]:
    """The controllers with the smallest mean of a metric in one cell.

    Parameters
    ----------
    cells : dict
        (noise, controller, axis) -> Cell or list of Cell.
    noise, axis : str
        The cell.
    key : {"rise_time", "overshoot", "settling_time"}
        The metric.
    controllers : list of str
        Those to compare; one without a value (or with an overshoot that never rose) loses.

    Returns
    -------
    list of str
        The winners (several on a tie); empty when none has a value.
    """
    means = {c: e.mean for c in controllers
             if (e := estimate(cells.get((noise, c, axis)), key)) is not None}
    if not means:
        return []
    best = min(means.values())
    return [c for c, v in means.items() if v == best]


def claim_cell(cells: Cells, noise: str, axis: str, key: str, controllers: list[str]
               ) -> str | None:
    """The claim in one (noise, axis) cell for one metric.

    Parameters
    ----------
    cells : dict
        (noise, controller, axis) -> Cell or list of Cell.
    noise, axis : str
        The cell.
    key : {"overshoot", "settling_time"}
        The metric.
    controllers : list of str
        The controllers that ran.

    Returns
    -------
    str or None
        '' where it holds, why not where it fails (a controller below, a tie, "not
        separable"), None where it cannot be checked (no backstepping, or no other).
    """
    others = [c for c in controllers if c != CLAIMED and (noise, c, axis) in cells]
    if (noise, CLAIMED, axis) not in cells or not others:
        return None
    ours = estimate(cells[(noise, CLAIMED, axis)], key)
    if ours is None:
        return f"{axis}: backstepping has none"
    unseparated = []
    for c in others:
        theirs = estimate(cells[(noise, c, axis)], key)
        if theirs is None:
            continue
        paired = paired_comparison(by_seed(cells[(noise, CLAIMED, axis)], key),
                                   by_seed(cells[(noise, c, axis)], key))
        if paired is not None:
            if paired.p >= SIGNIFICANCE:
                unseparated.append(f"{c} ({paired.text()})")
            elif paired.difference < 0:
                return f"{axis}: {c} lower ({paired.text()})"
            continue
        if ours.high < theirs.low:
            continue
        if theirs.high < ours.low:
            return f"{axis}: {c} {theirs.text()} < {ours.text()}"
        if ours.ci == theirs.ci == 0:
            return f"{axis}: tie with {c} ({fmt(ours.mean)})"
        unseparated.append(f"{c} {theirs.text()}")
    if unseparated:
        return f"{axis}: not separable, backstepping {ours.text()} vs {', '.join(unseparated)}"
    return ""


def claim_check(cells: Cells, noises: list[str], controllers: list[str],
                with_rule: bool = True) -> list[str]:
    """Backstepping's least overshoot and shortest settling time, checked over every cell.

    Parameters
    ----------
    cells : dict
        (noise, controller, axis) -> Cell or list of Cell (the seeds).
    noises, controllers : list of str
        What ran; ``none`` is no noise type and is left out.
    with_rule : bool, optional
        Put CLAIM_RULE first (False where it was stated already).

    Returns
    -------
    list of str
        Markdown lines: a verdict per color and metric ("k of n", with the failing cells),
        then the count per metric.
    """
    if CLAIMED not in controllers or len(controllers) < 2:
        return ["- needs backstepping and at least one other controller in the campaign"]
    colors = [n for n in noises if n != "none"]
    if not colors:
        return ["- needs a noise color (the claim is about noise types; `none` is not one)"]
    lines = [CLAIM_RULE, ""] if with_rule else []
    lines += ["| noise | " + " | ".join(name for _, name in CLAIM_METRICS) + " |",
             "|---" * (1 + len(CLAIM_METRICS)) + "|"]
    held = {key: 0 for key, _ in CLAIM_METRICS}
    total = {key: 0 for key, _ in CLAIM_METRICS}
    for noise in colors:
        verdicts = []
        for key, _ in CLAIM_METRICS:
            results = [r for r in (claim_cell(cells, noise, axis, key, controllers)
                                   for axis in AXES) if r is not None]
            fails = [r for r in results if r]
            held[key] += len(results) - len(fails)
            total[key] += len(results)
            verdict = f"{len(results) - len(fails)} of {len(results)}"
            verdicts.append(verdict + (f" (fails: {'; '.join(fails)})" if fails else ""))
        lines.append(f"| {noise} | " + " | ".join(verdicts) + " |")
    lines.append("")
    lines += [f"- {name}: holds in {held[key]} of {total[key]} cells" for key, name in CLAIM_METRICS]
    return lines
