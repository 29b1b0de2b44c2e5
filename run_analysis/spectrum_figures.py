"""The spectra's figures, in the house style (figure_style): a run's signals' PSDs
(``python -m run_analysis plot --psd``) and the five colors' (``python -m quadsil psd``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from run_analysis.figure_style import NOISE_LINE_COLORS, legend_once, pyplot, save, series_styles


def signals_psd_figure(stem: Path, curves: dict[str, tuple[np.ndarray, np.ndarray, str]],
                       caption: str) -> list[Path]:
    """The Welch PSD of named signals on log-log axes, a panel per unit.

    Parameters
    ----------
    stem : path
        Written as STEM.png and STEM.svg.
    curves : dict
        label -> (f in Hz, PSD in unit²/Hz, the unit), as run_analysis.plot.signal_psds
        gives them. N m, rad and rad/s shared one 'unit²/Hz' axis over 20 decades: each
        unit has a panel of its own, labelled in it.
    caption : str
        Goes under the panels.

    Returns
    -------
    list of Path
        The PNG and SVG files written.
    """
    plt = pyplot()
    units = list(dict.fromkeys(unit for _, _, unit in curves.values()))
    fig, grid = plt.subplots(len(units), 1, figsize=(10, 1.2 + 3.0 * len(units)), sharex=True,
                             squeeze=False)
    styles = series_styles(list(curves))
    for ax, unit in zip(grid[:, 0], units):
        for label, (f, pxx, its_unit) in curves.items():
            if its_unit == unit:
                keep = f > 0  # log axes: the mean's bin is left out
                ax.loglog(f[keep], pxx[keep], label=label, **styles[label])
        ax.set_ylabel(f"PSD ({unit})² / Hz")
        ax.grid(True, which="major", alpha=0.3)
    grid[-1, 0].set_xlabel("frequency f (Hz)")
    fig.subplots_adjust(left=0.1, right=0.99, bottom=0.12 if len(units) > 1 else 0.18,
                        top=0.88, hspace=0.12)
    legend_once(fig, grid[:, 0])
    fig.text(0.01, 0.005, caption + " A response's spectrum is of its error to the reference "
             "from the first step on; runs whose curves are the same (one seed's noise) are "
             "drawn once, 'A = B'.", fontsize=8, va="bottom", wrap=True)
    return save(fig, stem)


def slope_label(alpha: float) -> str:
    """How a PSD proportional to 1/f^alpha is read.

    Parameters
    ----------
    alpha : float
        The exponent: 0 white, 1 pink, 2 brown, -1 blue, -2 purple.

    Returns
    -------
    str
        ``flat``, ``1/f``, ``1/f²``, ``f``, ``f²`` (``1/f^a`` for another alpha).
    """
    power = {1.0: "", 2.0: "²"}.get(abs(alpha), f"^{abs(alpha):g}")
    if alpha == 0:
        return "flat"
    return f"1/f{power}" if alpha > 0 else f"f{power}"


def psd_figure(stem: Path, curves: dict[str, tuple[np.ndarray, np.ndarray, float]],
               sample_time: float, corner_hz: float) -> list[Path]:
    """The colors' PSDs on one log-log plot (the paper's Fig. 1).

    Each curve has a dashed line of its ideal slope; the legend sits outside the axes.

    Parameters
    ----------
    stem : path
        Written as STEM.png and STEM.svg.
    curves : dict
        color -> (f in Hz, PSD in 1/Hz of unit-variance noise, alpha).
    sample_time : float
        The hold's sample time, s: the ideal lines stop at its Nyquist frequency.
    corner_hz : float
        The band limit, Hz, marked with a dotted line.

    Returns
    -------
    list of Path
        The PNG and SVG files written.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 4.8))
    for color, (f, pxx, alpha) in curves.items():
        shade = NOISE_LINE_COLORS.get(color, "k")
        ax.loglog(f, pxx, color=shade, label=f"{color} ({slope_label(alpha)})")
        anchor = len(f) // 4  # above the corner, below the hold's first null
        ideal = pxx[anchor] * (f / f[anchor]) ** -alpha
        keep = (f > corner_hz) & (f < 0.5 / sample_time)
        ax.loglog(f[keep], ideal[keep], color=shade, ls="--", lw=0.9)
    ax.plot([], [], "k--", lw=0.9, label="ideal slope")
    ax.axvline(corner_hz, color="k", ls=":", lw=1, label=f"corner {corner_hz:g} Hz")
    ax.set_xlabel("frequency f (Hz)")
    ax.set_ylabel("PSD of unit-variance noise (1/Hz)")
    ax.set_title(f"Power spectral densities, Ts = {sample_time:g} s, equal variance")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.subplots_adjust(left=0.09, right=0.76, bottom=0.11, top=0.93)
    return save(fig, stem)
