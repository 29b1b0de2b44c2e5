"""run_analysis.bode: a known linear system's response recovered from a chirp, and a
simulated chirp run's estimate beside the law's linearised model."""

import math
import subprocess
import sys

import numpy as np
import pytest
import scipy.signal

import quadsil
from quad_contract.references import Chirp, Multisine
from quadsil.linearize import linearize
from run_analysis.bode import estimate, read_off, run_frequency_response

FS = 100.0
# A second-order low-pass: 2 Hz, damping 0.3, discretised by the bilinear transform.
WN, ZETA = 2 * math.pi * 2.0, 0.3
B, A = scipy.signal.bilinear([WN ** 2], [1.0, 2 * ZETA * WN, WN ** 2], fs=FS)


def chirp_through_the_system(seconds=80.0):
    t = np.arange(0, round(seconds * FS) + 1) / FS
    r = Chirp([0, 0, 0, 0], [1, 0, 0, 0], 0.0, [0.1, 20.0], seconds).values(t)[:, 0]
    return t, r, scipy.signal.lfilter(B, A, r)


def true_response(f):
    _, h = scipy.signal.freqz(B, A, worN=f, fs=FS)
    return h


def test_a_chirp_through_a_known_system_recovers_its_magnitude_and_phase():
    t, r, y = chirp_through_the_system()
    f, h, coherence = estimate(t, r, y)
    band = (f >= 0.3) & (f <= 15.0)
    assert np.all(coherence[band] > 0.95)
    truth = true_response(f[band])
    db = 20 * np.log10(np.abs(h[band]) / np.abs(truth))
    phase = np.degrees(np.angle(h[band] / truth))
    assert np.max(np.abs(db)) < 0.5 and np.max(np.abs(phase)) < 3.0


def test_a_multisine_through_the_system_gives_its_response_at_every_harmonic():
    """Periodic, so Welch segments of one period see each harmonic on a bin of its own."""
    ms = Multisine([0, 0, 0, 0], [1, 0, 0, 0], 0.0, [0.2, 10.0], 10.0)
    t = np.arange(0, 60 * 100 + 1) / FS
    r = ms.values(t)[:, 0]
    y = scipy.signal.lfilter(B, A, r)
    # From a period on (the start's transient left out), boxcar segments of a period.
    f, h, coherence = estimate(t[1000:], r[1000:], y[1000:], segment=1000, taper="boxcar")
    on = np.isin(np.round(f, 6), np.round(ms.frequencies(), 6))
    assert np.count_nonzero(on) == len(ms.frequencies())
    truth = true_response(f[on])
    assert np.max(np.abs(20 * np.log10(np.abs(h[on] / truth)))) < 0.1
    assert np.max(np.abs(np.degrees(np.angle(h[on] / truth)))) < 1.0
    assert np.all(coherence[on] > 0.99)


def test_the_bandwidth_and_the_peaks_are_read_off_where_the_system_has_them():
    t, r, y = chirp_through_the_system()
    result = read_off("roll", *estimate(t, r, y))
    dense = np.linspace(0.05, 20.0, 40000)
    magnitude = 20 * np.log10(np.abs(true_response(dense)))
    start = 20 * np.log10(np.abs(true_response([result.frequency_hz[result.trusted][0]])))[0]
    bandwidth = dense[np.flatnonzero(magnitude < start - 3.0)[0]]
    assert result.bandwidth_hz == pytest.approx(bandwidth, rel=0.03)
    resonance = 2.0 * math.sqrt(1 - 2 * ZETA ** 2)       # Hz, where |H| peaks
    assert result.peak_hz == pytest.approx(resonance, abs=0.1)
    assert result.peak_db == pytest.approx(np.max(magnitude), abs=0.5)
    ms = 20 * np.log10(np.max(np.abs(1 - true_response(dense))))
    assert result.sensitivity_peak_db == pytest.approx(ms, abs=0.5)


def test_a_simulated_chirp_run_s_estimate_lies_on_its_law_s_linearised_model():
    """Two computations of one loop: the nonlinear run's estimate and the model."""
    sim = quadsil.simulate("none", "pid", duration=42.0, params={
        "quad_plant:reference_shape": "chirp", "quad_plant:reference_start": 2.0,
        "quad_plant:reference_amplitude": [0.02, 0.0, 0.0, 0.0],
        "quad_plant:reference_chirp_frequencies": [0.1, 10.0],
        "quad_plant:reference_chirp_time": 40.0})
    (roll,) = run_frequency_response(sim.data)
    keep = roll.trusted & (roll.frequency_hz >= 0.5) & (roll.frequency_hz <= 8.0)
    assert np.count_nonzero(keep) > 40
    model = linearize("pid")["roll"]
    f = roll.frequency_hz[keep]
    t_model = np.interp(f, model["frequency_hz"], model["closed_loop"].real) + 1j * np.interp(
        f, model["frequency_hz"], model["closed_loop"].imag)
    assert np.max(np.abs(20 * np.log10(np.abs(roll.response[keep] / t_model)))) < 1.0
    assert np.max(np.abs(np.degrees(np.angle(roll.response[keep] / t_model)))) < 5.0


@pytest.mark.graph
def test_bode_of_a_chirp_run_writes_its_figure_and_csv_and_refuses_a_step_run(tmp_path):
    from helpers.cli import run_cli

    out = tmp_path / "chirp"
    result = run_cli("none", "backstepping", "--duration", "8", "--out", str(out),
                     "-p", "quad_plant:reference_shape=chirp",
                     "-p", "quad_plant:reference_chirp_time=6.0",
                     "-p", "quad_plant:reference_chirp_frequencies=[0.5,10.0]")
    assert result.returncode == 0, result.stderr
    bode = subprocess.run([sys.executable, "-m", "quadsil", "bode", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert bode.returncode == 0, bode.stderr
    assert "| roll |" in bode.stdout and "model: backstepping linearised" in bode.stdout
    rows = (out / "bode" / "bode.csv").read_text().splitlines()
    assert rows[0] == "axis,frequency_hz,magnitude_db,phase_deg,coherence,trusted"
    assert {row.split(",")[0] for row in rows[1:]} == {"roll"}
    assert (out / "bode" / "bode.png").stat().st_size > 0
    steps = tmp_path / "steps"
    assert run_cli("none", "pid", "--duration", "2", "--out", str(steps)).returncode == 0
    refused = subprocess.run([sys.executable, "-m", "run_analysis", "bode", str(steps)],
                             capture_output=True, text=True, timeout=60)
    assert refused.returncode == 2 and "its references are steps" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1
