"""Power spectral densities of recorded or generated signals (pure, no rclpy)."""

from __future__ import annotations

import numpy as np


def psd(x: np.ndarray, sample_rate: float, segment: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """Welch power spectral density of a sampled signal.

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
        Frequencies, Hz.
    pxx : ndarray
        Density, units^2 / Hz.
    """
    # Imported here: scipy.signal takes 1 to 4 s to import, and plot needs it for --psd only.
    from scipy.signal import welch

    return welch(np.asarray(x, float), fs=sample_rate, nperseg=min(segment, len(x)))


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
