"""The statistics a reviewer asks for, each against scipy.stats: medians and quartiles,
Wilson intervals, the bootstrap, and the paired comparison of two laws on common seeds."""

import math

import numpy as np
import pytest
import scipy.stats

from run_analysis.summary import bootstrap_ci, summarize, wilson_interval

VALUES = [0.52, 0.61, 0.47, 0.90, 0.55, 0.58, 1.40, 0.49, 0.53, 0.60]


def test_the_median_and_quartiles_are_numpy_s_and_scipy_s():
    s = summarize([*VALUES, math.nan, None])   # a seed without the metric is left out
    assert s["n"] == len(VALUES)
    assert s["median"] == pytest.approx(float(np.median(VALUES)))
    assert s["q3"] - s["q1"] == pytest.approx(scipy.stats.iqr(VALUES))
    assert (s["q1"], s["q3"]) == pytest.approx(tuple(scipy.stats.scoreatpercentile(VALUES, [25, 75])))
    empty = summarize([])
    assert math.isnan(empty["median"]) and math.isnan(empty["q1"])


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (7, 10), (10, 10), (1, 3), (45, 50)])
def test_the_wilson_interval_is_scipy_s(k, n):
    expected = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson_interval(k, n) == pytest.approx((expected.low, expected.high), abs=1e-12)


def test_a_wilson_interval_of_no_runs_is_none_and_never_leaves_0_to_1():
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    low, high = wilson_interval(0, 5)
    assert low == 0.0 and 0 < high < 1            # not empty at 0 of 5, as Wald's would be
    for n in range(1, 60):                       # exactly 0 and 1 at the ends (was 3e-17)
        assert wilson_interval(0, n)[0] == 0.0 and wilson_interval(n, n)[1] == 1.0


def test_the_bootstrap_interval_agrees_with_scipy_s_percentile_bootstrap():
    low, high = bootstrap_ci(VALUES)
    theirs = scipy.stats.bootstrap((np.array(VALUES),), np.mean, n_resamples=20_000,
                                   method="percentile", random_state=1).confidence_interval
    spread = float(np.std(VALUES, ddof=1) / math.sqrt(len(VALUES)))
    # Two random resamplings: the same interval to a tenth of the mean's standard error.
    assert low == pytest.approx(theirs.low, abs=0.1 * spread)
    assert high == pytest.approx(theirs.high, abs=0.1 * spread)
    assert bootstrap_ci(VALUES) == (low, high)      # seeded: a report is the same twice
    assert min(VALUES) <= low < high <= max(VALUES)
    assert all(math.isnan(v) for v in bootstrap_ci([1.0]))


def test_a_paired_t_test_of_few_seeds_is_scipy_s():
    from run_analysis.summary import paired_comparison
    ours = {0: 1.0, 1: 1.4, 2: 0.9, 3: 1.2, 4: math.nan}
    theirs = {0: 1.5, 1: 1.6, 2: 1.6, 3: 1.3, 4: 2.0, 5: 9.0}   # seeds 4, 5: not both
    result = paired_comparison(ours, theirs)
    a, b = [ours[k] for k in range(4)], [theirs[k] for k in range(4)]
    expected = scipy.stats.ttest_rel(b, a)
    d = np.subtract(b, a)
    assert result.test == "paired t" and result.n == 4
    assert result.p == pytest.approx(expected.pvalue, rel=1e-10)
    assert result.difference == pytest.approx(d.mean())
    assert result.effect == pytest.approx(d.mean() / d.std(ddof=1)) and result.effect_name == "d_z"
    ci = expected.confidence_interval(0.95)
    assert result.ci95 == pytest.approx((ci.high - ci.low) / 2, rel=1e-10)
    assert paired_comparison({0: 1.0}, {0: 2.0}) is None   # one common seed: no test


def test_from_six_seeds_on_the_signed_rank_test_compares_with_its_effect_size():
    from run_analysis.summary import WILCOXON_MIN_PAIRS, paired_comparison
    assert WILCOXON_MIN_PAIRS == 6   # 2 / 2^5 = 0.0625: five pairs cannot reach p < 0.05
    ours = dict(enumerate([1.0] * 6))
    theirs = dict(enumerate([2.0, 3.0, -2.0, 5.0, 6.0, 7.0]))   # differences 1, 2, -3, 4, 5, 6
    result = paired_comparison(ours, theirs)
    assert result.test == "Wilcoxon signed-rank" and result.n == 6
    d = [theirs[k] - ours[k] for k in range(6)]
    assert result.p == pytest.approx(scipy.stats.wilcoxon(d).pvalue)
    assert result.effect == pytest.approx((18 - 3) / 21) and result.effect_name == "r"
    better = paired_comparison(ours, dict(enumerate([1.5, 2.0, 2.5, 3.0, 3.5, 4.0])))
    assert better.p == pytest.approx(2 / 2**6) and better.effect == 1.0   # exact: all six above
