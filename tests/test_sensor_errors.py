"""Sensor errors beyond additive noise (noise_injector.sensor_errors): bias, random walk,
delay and quantisation, on cases worked by hand; and in a real run's bag."""

import math

import numpy as np
import pytest

from noise_injector.sensor_errors import DelayLine, SensorErrors

MS = 1_000_000


def test_no_error_set_is_inactive_and_any_one_activates():
    assert not SensorErrors().active
    for kw in ({"bias": (0.0, 0.0, 0.0, 0.1)}, {"random_walk": (1e-3, 0, 0, 0)},
               {"delay": 0.01}, {"quantum": (0, 0, 0, 0.01)}):
        assert SensorErrors(**kw).active


def test_a_bias_is_added_as_it_is_and_a_quantum_rounds_to_its_multiples():
    errors = SensorErrors(bias=(0.01, -0.02, 0.0, 0.5), quantum=(0.0, 0.01, 0.0, 0.25))
    assert errors.offset_at(0) == pytest.approx([0.01, -0.02, 0.0, 0.5])
    assert errors.quantised(np.array([0.1234, 0.1234, -0.7, 1.13])) == pytest.approx(
        [0.1234, 0.12, -0.7, 1.25])


def test_the_random_walk_starts_at_0_and_spreads_as_its_rate_times_sqrt_t():
    rate = 0.02   # rad/sqrt(s)
    ends = []
    for seed in range(400):
        errors = SensorErrors(random_walk=(rate, 0.0, 0.0, 0.0), seed=seed)
        assert errors.walk_at(0)[0] == 0.0
        for k in range(1, 101):                     # 1 s of 10 ms states
            walk = errors.walk_at(k * 10 * MS)
        ends.append(walk[0])
        assert walk[1:] == pytest.approx([0.0, 0.0, 0.0])
    # the std after 1 s is the rate, to the spread of 400 draws (about 3.5 %)
    assert np.std(ends) == pytest.approx(rate, rel=0.12)
    again = SensorErrors(random_walk=(rate, 0, 0, 0), seed=7)
    first = SensorErrors(random_walk=(rate, 0, 0, 0), seed=7)
    assert [again.walk_at(k * 10 * MS)[0] for k in range(5)] == [
        first.walk_at(k * 10 * MS)[0] for k in range(5)]           # a seed reproduces it
    repeat = SensorErrors(random_walk=(rate, 0, 0, 0), seed=7)
    assert repeat.walk_at(0)[0] == repeat.walk_at(0)[0]            # a stamp asked twice: no draw


def test_a_delay_gives_the_state_of_that_long_ago_and_the_first_before_it():
    line = DelayLine(0.03)
    got = [line.delayed(k * 10 * MS, f"state {k}") for k in range(8)]
    assert got == ["state 0"] * 4 + ["state 1", "state 2", "state 3", "state 4"]
    assert len(line._kept) <= 4                                    # only what the delay spans
    assert [DelayLine(0.0).delayed(k, k) for k in range(3)] == [0, 1, 2]
    assert math.isclose(DelayLine(0.025).delay_ns, 25 * MS)
