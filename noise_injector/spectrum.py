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


def psd_curves(sample_time: float = 0.1, samples: int = 2**18, seed: int = 0,
               corner_hz: float = DEFAULT_CORNER_HZ) -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
    """color -> (f in Hz, Welch PSD in 1/Hz, alpha) of each color's unit-variance stream."""
    rate = 1.0 / sample_time
    out = {}
    for i, (color, alpha) in enumerate(COLOR_EXPONENTS.items()):
        stream = ColoredNoise(alpha, kernel_length(alpha, sample_time, corner_hz),
                              channel_rng(seed, i), damping(sample_time, corner_hz))
        f, pxx = psd(stream.take(samples), rate)
        out[color] = (f[1:], pxx[1:], alpha)  # f = 0 has no place on a log axis
    return out


def plot_psds(path: Path, sample_time: float = 0.1, samples: int = 2**18, seed: int = 0,
              corner_hz: float = DEFAULT_CORNER_HZ) -> list[Path]:
    """The paper's Fig. 1 as PATH (without its suffix) .png and .svg; returns both paths."""
    from metrics_recorder.figures import psd_figure  # the one figure module (the style)
    curves = psd_curves(sample_time, samples, seed, corner_hz)
    return psd_figure(Path(path).with_suffix(""), curves, sample_time, corner_hz)
