"""Noise through the real graph: what the bag holds is what the generator claims."""

import numpy as np
import pytest

from helpers.cli import finished_run
from run_analysis.reader import load_run, messages
from quad_controllers.backstepping import Backstepping
from quad_controllers.base import measurement_from_odometry
from quad_contract.vehicle import QuadParams
from quad_contract.references import Reference
from quad_contract import topics
from quad_contract.params import resolve
from noise_injector.colored import HeldNoise, rms_from_power
from run_analysis.spectrum import psd_slope

pytestmark = pytest.mark.graph  # starts ROS processes or the CLI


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
    # The bag holds the generator's stream itself, whose slope test_noise_core checks on
    # 2^19 samples to 0.02; 40 s here are 4000 samples, over which the slope's estimate
    # spreads by 0.07 (30 seeds' standard deviation), hence 0.2: about three of them.
    expected = HeldNoise("pink", ts, [rms_from_power(p, ts) for p in (0.01, 1e-6, 1e-6, 1e-6)],
                         seed=0)
    assert np.array_equal(run.noise, np.array([expected.at(round(t * 1e9)) for t in run.t]))
    rate = 1 / ts
    for channel in range(4):
        slope = psd_slope(run.noise[:, channel], rate, band=(1.0, rate / 8), segment=512)
        assert slope == pytest.approx(-1.0, abs=0.2), channel
    white_like = np.diff(run.noise[:, 0])  # differencing pink gives a rising spectrum
    assert psd_slope(white_like, rate, band=(1.0, rate / 8), segment=512) > 0.5


def measured_states(run_dir):
    """A sensor run's bag: stamp -> the controller's Measurement, and stamp -> what
    /quad/state_noise recorded, by name."""
    measured, recorded = {}, {}
    for topic, t_ns, msg in messages(run_dir / "bag", [topics.STATE_MEASURED,
                                                       topics.STATE_NOISE]):
        if topic == topics.STATE_NOISE:
            recorded[t_ns] = dict(zip(msg.name, msg.position))
        else:
            p, q, v, w = (msg.pose.pose.position, msg.pose.pose.orientation,
                          msg.twist.twist.linear, msg.twist.twist.angular)
            measured[t_ns] = measurement_from_odometry(
                t_ns * 1e-9, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w), (v.x, v.y, v.z),
                (w.x, w.y, w.z))
    return measured, recorded


def test_sensor_injection_feeds_the_controller_the_noisy_state(runs_dir):
    run_dir = finished_run(runs_dir, "sensor", "white", "backstepping", "--duration", "2",
                           "-p", "noise_injector:injection=both")
    run = load_run(run_dir)
    measured, recorded = measured_states(run_dir)
    stamps = [round(t * 1e9) for t in run.t]
    sensor = np.array([[recorded[t][n] for n in topics.SENSOR_NOISE_NAMES] for t in stamps])
    assert np.any(sensor != 0.0) and np.any(run.noise != 0.0)
    m_euler = np.array([measured[t].euler for t in stamps])
    m_z = np.array([measured[t].position[2] for t in stamps])
    assert m_euler == pytest.approx(run.euler + sensor[:, :3], abs=1e-9)
    assert m_z == pytest.approx(run.position[:, 2] + sensor[:, 3], abs=1e-12)

    law = Backstepping(resolve(Backstepping.PARAMS, {}), QuadParams())
    replay = np.array([law.compute(measured[t], Reference(*ref))
                       for t, ref in zip(stamps, run.reference)])
    assert replay == pytest.approx(run.command, rel=1e-9, abs=1e-9)


def test_sensor_errors_reach_the_controller_and_are_recorded(runs_dir):
    """Bias, delay and quantisation on the measured state (issue 43): the state the
    controller is given at t is the true state of t - delay, plus noise and bias, rounded;
    /quad/state_noise keeps what it is off by."""
    run_dir = finished_run(runs_dir, "sensor_errors", "white", "backstepping", "--duration", "2",
                           "-p", "noise_injector:injection=sensor",
                           "-p", "noise_injector:sensor_bias=[0.01,0.0,0.0,0.05]",
                           "-p", "noise_injector:sensor_delay=0.02",
                           "-p", "noise_injector:sensor_quantum=[0.0,0.0,0.0,0.01]")
    run = load_run(run_dir)
    measured, recorded = measured_states(run_dir)
    stamps = [round(t * 1e9) for t in run.t]
    noise = np.array([[recorded[t][n] for n in ("roll", "pitch", "yaw", "z")] for t in stamps])
    delayed = np.maximum(np.arange(len(stamps)) - 2, 0)       # 0.02 s: two control periods
    roll = np.array([measured[t].euler[0] for t in stamps])
    assert roll == pytest.approx(run.euler[delayed, 0] + noise[:, 0] + 0.01, abs=1e-9)
    z = np.array([measured[t].position[2] for t in stamps])
    assert z == pytest.approx(np.round((run.position[delayed, 2] + noise[:, 3] + 0.05) / 0.01)
                              * 0.01, abs=1e-9)
    assert np.all(np.abs(z / 0.01 - np.round(z / 0.01)) < 1e-6)   # on the quantum's grid
    error = np.array([recorded[t]["z_error"] for t in stamps])
    assert error == pytest.approx(z - run.position[:, 2], abs=1e-9)
