"""Step metrics on analytic responses with known answers."""

import math

import numpy as np
import pytest

from run_analysis import metrics

T = np.arange(0.0, 20.0, 0.001)


def test_first_order_rise_time_is_tau_ln9_and_no_overshoot():
    tau = 0.7
    y = 1.0 - np.exp(-T / tau)
    info = metrics.step_info(T, y, 0.0, 1.0)
    assert info["rise_time"] == pytest.approx(tau * math.log(9), rel=1e-4)
    assert info["overshoot"] == 0.0
    assert info["settling_time"] == pytest.approx(tau * math.log(50), rel=1e-4)


def _second_order(zeta, wn, t):
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    return 1 - np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / math.sqrt(1 - zeta**2)


@pytest.mark.parametrize("zeta", [0.2, 0.5, 0.7])
def test_underdamped_second_order_overshoot(zeta):
    y = _second_order(zeta, 3.0, T)
    info = metrics.step_info(T, y, 0.0, 1.0)
    assert info["overshoot"] == pytest.approx(
        100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=1e-4)
    ts = info["settling_time"]
    after = T >= ts + 1e-3
    assert np.all(np.abs(y[after] - 1.0) <= 0.02)
    assert abs(y[np.searchsorted(T, ts) - 2] - 1.0) > 0.0199


def test_five_percent_band_settles_earlier_than_two_percent():
    y = _second_order(0.3, 2.0, T)
    assert (metrics.step_info(T, y, 0.0, 1.0, band=0.05)["settling_time"]
            < metrics.step_info(T, y, 0.0, 1.0, band=0.02)["settling_time"])


def test_response_that_never_settles_or_rises_is_nan():
    y = 1.0 + 0.1 * np.sin(5 * T)  # keeps oscillating beyond the band
    assert math.isnan(metrics.step_info(T, y, 0.0, 1.0)["settling_time"])
    slow = 0.5 * (1 - np.exp(-T))  # tops out at 50 %
    info = metrics.step_info(T, slow, 0.0, 1.0)
    assert math.isnan(info["rise_time"]) and math.isnan(info["settling_time"])
    assert metrics.fmt(info["rise_time"]) == "–"


def test_negative_step_is_measured_like_a_positive_one():
    tau = 0.4
    y = 2.0 - 3.0 * (1 - np.exp(-T / tau))  # 2 -> -1
    info = metrics.step_info(T, y, 2.0, -1.0)
    assert info["rise_time"] == pytest.approx(tau * math.log(9), rel=1e-4)
    undershoot = 2.0 - 3.0 * _second_order(0.5, 3.0, T)
    assert metrics.step_info(T, undershoot, 2.0, -1.0)["overshoot"] == pytest.approx(
        100 * math.exp(-0.5 * math.pi / math.sqrt(0.75)), rel=1e-4)


def test_noisy_signal_that_reenters_the_band_late_settles_late():
    y = 1.0 - np.exp(-T / 0.2)
    y[(T > 12.0) & (T < 12.5)] += 0.05  # a late excursion beyond 2 %
    info = metrics.step_info(T, y, 0.0, 1.0)
    assert info["settling_time"] == pytest.approx(12.5, abs=2e-3)


def test_yfinal_is_the_reference_not_the_last_sample():
    y = 1.0 - np.exp(-T / 0.5)
    y[-1] = 1.5  # a noisy last sample must not move the target
    info = metrics.step_info(T, y, 0.0, 1.0)
    assert info["rise_time"] == pytest.approx(0.5 * math.log(9), rel=1e-4)


def test_axis_metrics_finds_every_step_and_measures_from_it():
    t = np.arange(0.0, 10.0, 0.01)
    reference = np.where(t < 1.0, 0.0, np.where(t < 6.0, 1.0, 0.5))
    tau = 0.3
    y = np.zeros_like(t)
    for i in range(1, len(t)):  # exact first-order discretisation
        y[i] = reference[i - 1] + (y[i - 1] - reference[i - 1]) * math.exp(-0.01 / tau)
    rows = metrics.axis_metrics("roll", t, y, reference, np.zeros_like(t))
    assert [r.step_time for r in rows] == pytest.approx([1.0, 6.0])
    assert rows[1].final == 0.5 and rows[1].initial == pytest.approx(1.0, abs=1e-6)
    for r in rows:
        assert r.rise_time == pytest.approx(tau * math.log(9), abs=0.011)
        assert abs(r.steady_state_error) < 1e-3


def test_a_settling_band_is_checked_and_nan_metrics_are_null():
    import math

    from run_analysis.metrics import DEFAULT_BAND, StepMetrics, band_from_percent
    assert band_from_percent(5) == 0.05 and band_from_percent(None) == DEFAULT_BAND == 0.02
    for bad in (0, -1.0, math.nan, math.inf, 50.5, "2", True):
        with pytest.raises(ValueError, match="expected a settling band"):
            band_from_percent(bad)
    # A fraction where percent belongs made every settling time NaN, silently (issue 26).
    with pytest.raises(ValueError, match=r"band 0.05: a settling band in percent, so this is "
                                         r"0.05 %; for 5 % give 5"):
        band_from_percent(0.05, "band")
    row = StepMetrics(*(["roll", 1.0, 0.0, 0.1, math.nan, 1.2, math.nan, 0.0, 0.01, 0.02]))
    assert row.as_dict()["rise_time"] is None


def test_the_full_stepinfo_of_a_second_order_response():
    """python-control's and MATLAB's step_info: peak, peak time, settling min and max."""
    zeta, wn = 0.5, 3.0
    y = _second_order(zeta, wn, T)
    info = metrics.step_info(T, y, 0.0, 1.0)
    overshoot = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert info["peak"] == pytest.approx(1 + overshoot, rel=1e-6)
    assert info["peak_time"] == pytest.approx(math.pi / (wn * math.sqrt(1 - zeta**2)), abs=2e-3)
    assert info["settling_max"] == pytest.approx(1 + overshoot, rel=1e-6)
    first_trough = 1 - overshoot**2  # the second extremum, after the rise
    assert info["settling_min"] == pytest.approx(min(first_trough, 0.9), abs=2e-3)
    assert info["undershoot"] == pytest.approx(0.0, abs=1e-9)


def test_undershoot_of_a_response_that_first_goes_the_wrong_way():
    y = 1 - np.exp(-T) - 2 * T * np.exp(-2 * T)  # a zero in the right half plane: dips first
    info = metrics.step_info(T, y, 0.0, 1.0)
    assert info["undershoot"] == pytest.approx(-100 * y.min(), rel=1e-6) and y.min() < 0


def test_a_response_that_never_rose_has_no_overshoot():
    """It showed 0.00 in every table, where the header says such a metric is '–' (issue 26)."""
    info = metrics.step_info(T, 0.5 * (1 - np.exp(-T)), 0.0, 1.0)
    assert math.isnan(info["overshoot"]) and metrics.fmt(info["overshoot"]) == "–"
    assert math.isnan(info["settling_min"]) and math.isnan(info["settling_max"])


def test_a_response_that_enters_the_band_at_the_very_end_has_not_settled():
    """It counted as settled at 18.9 s of a 20 s run (issue 26): now it must stay in the
    band DEFAULT_HOLD s before the segment ends."""
    t = np.arange(0.0, 19.0, 0.001)
    y = np.where(t < 18.9, 0.5, 1.0)
    assert math.isnan(metrics.step_info(t, y, 0.0, 1.0)["settling_time"])
    assert metrics.step_info(t, y, 0.0, 1.0, hold=0.0)["settling_time"] == pytest.approx(
        18.9, abs=2e-3)
    early = np.where(t < 10.0, 0.5, 1.0)
    assert metrics.step_info(t, early, 0.0, 1.0)["settling_time"] == pytest.approx(10.0, abs=2e-3)
