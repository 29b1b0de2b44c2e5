"""Spectral checks and the paper's Fig. 1 (PSDs of the five colors) (pure, no rclpy)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.signal import welch

from noise_injector.colored import COLOR_EXPONENTS, DEFAULT_CORNER_HZ, ColoredNoise, \
    channel_rng, damping, kernel_length


def psd(x: np.ndarray, sample_rate: float, segment: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD (frequencies in Hz, density in units^2/Hz)."""
    return welch(np.asarray(x, float), fs=sample_rate, nperseg=min(segment, len(x)))


def psd_slope(x: np.ndarray, sample_rate: float, band: tuple[float, float],
              segment: int = 4096) -> float:
    """Least-squares log-log slope of the Welch PSD over band (Hz); -alpha for 1/f^alpha."""
    f, pxx = psd(x, sample_rate, segment)
    keep = (f >= band[0]) & (f <= band[1])
    return float(np.polyfit(np.log10(f[keep]), np.log10(pxx[keep]), 1)[0])


def plot_psds(path: Path, sample_time: float = 0.1, samples: int = 2**18, seed: int = 0,
              corner_hz: float = DEFAULT_CORNER_HZ) -> Path:
    """Draw the five colors' PSDs on one log-log plot into a PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    rate = 1.0 / sample_time
    for i, (color, alpha) in enumerate(COLOR_EXPONENTS.items()):
        stream = ColoredNoise(alpha, kernel_length(alpha, sample_time, corner_hz),
                              channel_rng(seed, i), damping(sample_time, corner_hz))
        f, pxx = psd(stream.take(samples), rate)
        ax.loglog(f[1:], pxx[1:], color=color if color != "white" else "0.5",
                  label=f"{color} (1/f^{alpha:g})")
    ax.axvline(corner_hz, color="k", ls=":", lw=1, label=f"corner {corner_hz:g} Hz")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("PSD (unit variance$^2$ / Hz)")
    ax.set_title(f"Power spectral densities, Ts = {sample_time:g} s, equal variance")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
