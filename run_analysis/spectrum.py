"""Power spectral densities of recorded or generated signals (pure, no rclpy)."""

from __future__ import annotations

import numpy as np
from scipy.signal import welch



def psd(x: np.ndarray, sample_rate: float, segment: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD (frequencies in Hz, density in units^2/Hz)."""
    return welch(np.asarray(x, float), fs=sample_rate, nperseg=min(segment, len(x)))


def psd_slope(x: np.ndarray, sample_rate: float, band: tuple[float, float],
              segment: int = 4096) -> float:
    """Least-squares log-log slope of the Welch PSD over band (Hz); -alpha for 1/f^alpha."""
    f, pxx = psd(x, sample_rate, segment)
    keep = (f >= band[0]) & (f <= band[1])
    return float(np.polyfit(np.log10(f[keep]), np.log10(pxx[keep]), 1)[0])
