"""Power spectral densities of recorded or generated signals (pure, no rclpy)."""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view


def psd(x: np.ndarray, sample_rate: float, segment: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """Welch power spectral density of a sampled signal: scipy.signal.welch's defaults.

    Periodic Hann segments overlapping by half, each less its mean, their periodograms
    averaged and folded to one side. Written with NumPy, because importing scipy.signal
    takes 1 to 4 s; tests/test_noise_core.py checks it against analytic spectra
    and against scipy.signal.welch.

    Parameters
    ----------
    x : array_like
        The samples, in the signal's units.
    sample_rate : float
        Samples per s (Hz).
    segment : int, optional
        Welch segment length, samples (at most len(x)).

    Returns
    -------
    f : ndarray
        Frequencies, Hz: segment // 2 + 1 of them, from 0 in steps of sample_rate / segment.
    pxx : ndarray
        Density, units^2 / Hz.
    """
    x = np.asarray(x, float)
    n = min(segment, len(x))
    segments = sliding_window_view(x, n)[::n - n // 2]
    window = np.hanning(n + 1)[:-1]  # periodic: the window that tiles at half overlap
    spectra = np.abs(np.fft.rfft((segments - segments.mean(axis=1, keepdims=True)) * window,
                                 axis=1)) ** 2
    pxx = spectra.mean(axis=0) / (sample_rate * np.sum(window ** 2))
    pxx[1:len(pxx) - (n % 2 == 0)] *= 2  # one side holds both; 0 and Nyquist have no twin
    return np.fft.rfftfreq(n, 1 / sample_rate), pxx


def psd_slope(x: np.ndarray, sample_rate: float, band: tuple[float, float],
              segment: int = 4096) -> float:
    """Least-squares log-log slope of the Welch PSD over a band: -alpha for 1/f^alpha.

    Parameters
    ----------
    x : array_like
        The samples.
    sample_rate : float
        Samples per s (Hz).
    band : (float, float)
        The frequencies, Hz, between which the slope is fitted.
    segment : int, optional
        Welch segment length, samples.

    Returns
    -------
    float
        The slope, decades of density per decade of frequency.
    """
    f, pxx = psd(x, sample_rate, segment)
    keep = (f >= band[0]) & (f <= band[1])
    return float(np.polyfit(np.log10(f[keep]), np.log10(pxx[keep]), 1)[0])
