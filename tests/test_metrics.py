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


# --- the window each step is scored over (issue 44) ---

def test_a_peak_is_the_response_s_value_never_above_its_settling_max():
    # Measured from yinit, an altitude step from -0.03 m read 'peak 1.0156 m' beside
    # settling_max 0.986 m.
    y = -0.03 + 1.03 * (1.0 - np.exp(-T / 0.4))
    info = metrics.step_info(T, y, -0.03, 1.0)
    assert info["peak"] == pytest.approx(y.max()) == pytest.approx(info["settling_max"])
    assert info["peak"] <= info["settling_max"]


def test_the_integral_errors_of_a_first_order_response_over_a_window():
    tau, window = 0.7, 3.0
    t = np.arange(0.0, 10.0, 0.001)
    reference = np.where(t < 1.0, 0.0, 1.0)
    y = np.where(t < 1.0, 0.0, 1.0 - np.exp(-(t - 1.0) / tau))
    [row] = metrics.axis_metrics("roll", t, y, reference, np.zeros_like(t), window=window)
    decay = math.exp(-window / tau)
    assert row.window == pytest.approx(window)
    assert row.iae == pytest.approx(tau * (1 - decay), rel=1e-6)
    assert row.ise == pytest.approx(tau / 2 * (1 - decay**2), rel=1e-6)
    assert row.itae == pytest.approx(tau**2 * (1 - decay * (1 + window / tau)), rel=1e-6)
    assert row.rms_error == pytest.approx(math.sqrt(row.ise / window), rel=1e-3)


def noisy_step(length: float, seed: int = 3) -> tuple[np.ndarray, ...]:
    """An underdamped step at t = 1 s under a random walk, length s long; the same
    samples for every length (the first ones of one draw)."""
    t = np.arange(0.0, 40.0, 0.01)
    walk = np.cumsum(np.random.default_rng(seed).normal(0.0, 0.0005, t.size))
    reference = np.where(t < 1.0, 0.0, 0.1)
    y = np.where(t < 1.0, 0.0, 0.1 * _second_order(0.6, 4.0, np.maximum(t - 1.0, 0.0))) + walk
    keep = t <= length
    return t[keep], y[keep], reference[keep], np.zeros(keep.sum())


def test_one_signal_cut_at_two_lengths_gives_the_same_metrics():
    # The same seed gave 0.89 % overshoot in a 6 s run and 3.61 % in a 20 s one.
    short, long = (metrics.axis_metrics("roll", *noisy_step(length), window=8.0)
                   for length in (12.0, 35.0))
    assert [r.as_dict() for r in short] == [r.as_dict() for r in long]
    assert short[0].window == pytest.approx(8.0)
    # Without a window, the 35 s run's late excursions change what it scores.
    everything = metrics.axis_metrics("roll", *noisy_step(35.0), window=1e6)
    assert everything[0].window == pytest.approx(34.0)
    assert (everything[0].peak, everything[0].iae) != (long[0].peak, long[0].iae)


def test_a_window_ends_at_the_next_step_or_at_the_run_s_end():
    t = np.arange(0.0, 10.0, 0.01)
    reference = np.where(t < 1.0, 0.0, np.where(t < 4.0, 1.0, 0.5))
    first, second = metrics.axis_metrics("roll", t, reference, reference, np.zeros_like(t),
                                         window=5.0)
    assert first.window == pytest.approx(2.99)       # the next step came at 4 s
    assert second.window == pytest.approx(5.0)
    [cut] = metrics.axis_metrics("roll", t[:350], reference[:350], reference[:350],
                                 np.zeros(350), window=5.0)
    assert cut.window == pytest.approx(2.49)          # the run ended at 3.49 s


def test_a_run_is_scored_over_its_own_window_unless_told_otherwise():
    from types import SimpleNamespace
    from quad_contract.runfolder import DEFAULT_METRICS_WINDOW, METRICS_WINDOW
    t, y, reference, _ = noisy_step(30.0)
    run = SimpleNamespace(t=t, manifest={METRICS_WINDOW: 4.0},
                          command=np.zeros((t.size, 4)),
                          axis=lambda name: (y, reference) if name == "roll"
                          else (np.zeros_like(t), np.zeros_like(t)))
    [row] = metrics.run_metrics(run)
    assert row.window == pytest.approx(4.0)
    assert metrics.run_metrics(run, window=6.0)[0].window == pytest.approx(6.0)
    run.manifest = {}   # a run made before the manifest kept its window
    assert metrics.run_metrics(run)[0].window == pytest.approx(DEFAULT_METRICS_WINDOW)
