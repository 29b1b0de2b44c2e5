"""Noise through the real graph: what the bag holds is what the generator claims."""

import numpy as np
import pytest

from conftest import finished_run
from metrics_recorder.reader import load_run
from noise_injector.colored import HeldNoise, rms_from_power
from noise_injector.spectrum import psd_slope


def test_pink_run_holds_the_injected_noise_for_exactly_ts(runs_dir):
    run = load_run(finished_run(runs_dir, "pink", "pink", "backstepping", "--duration", "3"))
    assert np.array_equal(run.applied, run.command + run.noise)
    whole = (len(run.t) // 10) * 10  # 10 control steps per 0.1 s noise sample
    held = run.noise[:whole].reshape(-1, 10, 4)
    assert np.all(held == held[:, :1, :])           # constant within each 0.1 s sample
    assert np.all(np.diff(held[:, 0, 0]) != 0)      # and a new value at every sample
    expected = HeldNoise("pink", 0.1, [rms_from_power(p, 0.1) for p in (0.01, 1e-6, 1e-6, 1e-6)],
                         seed=0)
    assert run.noise == pytest.approx(np.array([expected.at(round(t * 1e9)) for t in run.t]))


def test_pink_noise_read_back_from_the_bag_has_slope_minus_one(runs_dir):
    ts = 0.01
    run = load_run(finished_run(runs_dir, "pink_long", "pink", "backstepping",
                                "--duration", "40", "-p", f"noise_injector:sample_time={ts}"))
    rate = 1 / ts
    for channel in range(4):
        slope = psd_slope(run.noise[:, channel], rate, band=(1.0, rate / 8), segment=512)
        assert slope == pytest.approx(-1.0, abs=0.2), channel
    white_like = np.diff(run.noise[:, 0])  # differencing pink gives a rising spectrum
    assert psd_slope(white_like, rate, band=(1.0, rate / 8), segment=512) > 0.5
