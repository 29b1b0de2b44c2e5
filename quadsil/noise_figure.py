"""The paper's Fig. 1: the PSDs of the five noise colors, as the noise injector makes them.

    python -m quadsil psd [--out noise_psd.png] [--sample-time 0.1] [--seed 0]

On top of both the noise generator (noise_injector.colored) and the figures
(run_analysis), so neither imports the other.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from noise_injector.colored import (COLOR_EXPONENTS, DEFAULT_CORNER_HZ, ColoredNoise, channel_rng,
                                    damping, kernel_length)
from run_analysis.spectrum import psd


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
    from run_analysis.spectrum_figures import psd_figure
    curves = psd_curves(sample_time, samples, seed, corner_hz)
    return psd_figure(Path(path).with_suffix(""), curves, sample_time, corner_hz)


def main(argv: list[str]) -> int:
    """python -m quadsil psd: the figure, its folder made as ``plot`` makes its own; a bad
    value or a folder that cannot be made is one line and exit 2."""
    from quad_contract.arguments import OneLineParser, decimal, error_text, integer
    parser = OneLineParser(prog="python -m quadsil psd",
                           description="Draw the five noise PSDs on one log-log plot.")
    parser.add_argument("--out", type=Path, default=Path("noise_psd.png"),
                        help="figure file; an .svg beside it too (default noise_psd.png; its "
                             "folder is made)")
    parser.add_argument("--sample-time", type=decimal, default=0.1, help="Ts in s (default 0.1)")
    parser.add_argument("--seed", type=integer, default=0)
    args = parser.parse_args(argv)
    if not 0 < args.sample_time < float("inf"):
        parser.error(f"--sample-time {args.sample_time:g}: expected seconds > 0")
    try:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        paths = plot_psds(args.out, args.sample_time, seed=args.seed)
    except OSError as err:
        print(f"error: {error_text(err)}", file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0
