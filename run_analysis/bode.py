"""A run's closed-loop frequency response, estimated from its recording (pure).

``python -m run_analysis bode RUN`` for a chirp or multisine run (docs/scenarios.md):
per axis whose reference moves, the closed loop from the reference r to the response y
by the H1 estimate H = P_ry / P_rr (scipy.signal.csd and welch, Hann segments with half
overlap, the mean removed), and the coherence of r and y. Over the frequencies where the
coherence is at least ``MIN_COHERENCE`` and the reference has at least ``UNEXCITED`` of
its largest power (where the reference excited the loop and the loop answered it
linearly) it reads off:

* bandwidth: the first frequency at which |H| falls 3 dB below its value at the lowest
  trusted frequency, interpolated in dB (NaN if it never does within them);
* resonant peak: the largest |H| (dB) and its frequency;
* sensitivity peak Ms: the largest |1 - H| (dB), the error's response to the reference,
  and its frequency.

Only the span in which the reference moves is used, from its first change to its last.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

MIN_COHERENCE = 0.8
UNEXCITED = 1e-4   # of the reference's largest PSD: below it a frequency was not excited
SEGMENTS = 4   # Welch segments in the span, at least (then half overlap: 7 averages)


@dataclass(frozen=True)
class FrequencyResponse:
    axis: str
    frequency_hz: np.ndarray   # (F,)
    response: np.ndarray       # (F,) complex, y / r
    coherence: np.ndarray      # (F,) in [0, 1]
    bandwidth_hz: float
    peak_db: float
    peak_hz: float
    sensitivity_peak_db: float
    sensitivity_peak_hz: float

    @property
    def trusted(self) -> np.ndarray:
        """Which frequencies have coherence of at least MIN_COHERENCE (and are not 0 Hz)."""
        return (self.coherence >= MIN_COHERENCE) & (self.frequency_hz > 0)


def estimate(t: np.ndarray, reference: np.ndarray, response: np.ndarray,
             segment: int | None = None, taper: str = "hann"
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The H1 estimate of response / reference, and their coherence.

    Parameters
    ----------
    t : (K,) array
        s, evenly spaced.
    reference, response : (K,) array
        The input and the output, in their own units.
    segment : int, optional
        Samples per Welch segment (default: a quarter of the samples).
    taper : str, optional
        Each segment's window: ``hann`` (default), or ``boxcar`` for a periodic input
        (a multisine) with segments of whole periods, where Hann's main lobe would mix
        each harmonic with its neighbours.

    Returns
    -------
    frequency_hz, response, coherence : (F,) arrays
        Hz; the complex ratio (output units per input unit); in [0, 1], and 0 where the
        reference's PSD is under UNEXCITED of its largest (it did not excite it).
    """
    import scipy.signal

    fs = 1.0 / float(np.median(np.diff(t)))
    nperseg = int(segment or max(16, len(t) // SEGMENTS))
    options = {"fs": fs, "nperseg": nperseg, "detrend": "constant", "window": taper}
    f, p_rr = scipy.signal.welch(reference, **options)
    _, p_ry = scipy.signal.csd(reference, response, **options)
    _, coherence = scipy.signal.coherence(reference, response, **options)
    # A frequency the reference did not excite has no estimate to read, even where a
    # noiseless loop's coherence says 1 (its y is r's function at every frequency).
    coherence = np.where(p_rr >= UNEXCITED * np.max(p_rr), np.nan_to_num(coherence), 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return f, p_ry / p_rr, coherence


def read_off(axis: str, f: np.ndarray, h: np.ndarray, coherence: np.ndarray
             ) -> FrequencyResponse:
    """Bandwidth and peaks of an estimate over its trusted frequencies.

    Parameters
    ----------
    axis : str
        Names the result.
    f, h, coherence : (F,) arrays
        As ``estimate`` gives them.

    Returns
    -------
    FrequencyResponse
        NaN for what the trusted frequencies do not show (none trusted, no -3 dB fall).
    """
    out = FrequencyResponse(axis, f, h, coherence, *[math.nan] * 5)
    keep = out.trusted
    if not np.any(keep):
        return out
    fk, magnitude = f[keep], 20 * np.log10(np.abs(h[keep]))
    sensitivity = 20 * np.log10(np.abs(1.0 - h[keep]))
    below = np.flatnonzero(magnitude < magnitude[0] - 3.0)
    bandwidth = math.nan
    if len(below):
        i = int(below[0])
        level = magnitude[0] - 3.0
        bandwidth = float(np.interp(level, [magnitude[i], magnitude[i - 1]], [fk[i], fk[i - 1]]))
    peak, ms = int(np.argmax(magnitude)), int(np.argmax(sensitivity))
    return FrequencyResponse(axis, f, h, coherence, bandwidth, float(magnitude[peak]),
                             float(fk[peak]), float(sensitivity[ms]), float(fk[ms]))


def moving_span(reference: np.ndarray) -> slice:
    """Where a reference moves.

    Parameters
    ----------
    reference : (K,) array
        One axis's reference.

    Returns
    -------
    slice
        The samples from its first change to its last (all if it never moves).
    """
    changes = np.flatnonzero(np.diff(reference) != 0)
    return slice(int(changes[0]), int(changes[-1]) + 2) if len(changes) else slice(None)


def run_frequency_response(run, segment_s: float | None = None, taper: str = "hann"
                           ) -> list[FrequencyResponse]:
    """The closed loop's estimate on every axis whose reference moves.

    Parameters
    ----------
    run : RunData
        A loaded run (a chirp's or a multisine's is what excites it).
    segment_s : float, optional
        s per Welch segment (default: a quarter of the moving span).
    taper : str, optional
        As for ``estimate``.

    Returns
    -------
    list of FrequencyResponse
        Roll, pitch, yaw, altitude, those whose reference moves.
    """
    from run_analysis.metrics import AXES

    out = []
    for axis in AXES:
        y, r = run.axis(axis)
        if np.ptp(r) == 0:
            continue
        span = moving_span(r)
        t = run.t[span]
        segment = None if segment_s is None else round(segment_s / float(np.median(np.diff(t))))
        out.append(read_off(axis, *estimate(t, r[span], y[span], segment, taper)))
    return out


def read_model(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """A model's curves from CSV (axis, frequency_hz, magnitude_db, phase_deg), as
    ``python -m quadsil linearize LAW --csv`` writes them.

    Parameters
    ----------
    path : path
        The CSV file.

    Returns
    -------
    dict
        axis -> (Hz, dB, deg) arrays.
    """
    rows: dict[str, list[tuple[float, float, float]]] = {}
    lines = Path(path).read_text().splitlines()
    if not lines or lines[0].strip() != "axis,frequency_hz,magnitude_db,phase_deg":
        raise ValueError(f"{path}: expected the header axis,frequency_hz,magnitude_db,"
                         f"phase_deg (python -m quadsil linearize LAW --csv FILE)")
    for line in lines[1:]:
        axis, *values = line.split(",")
        rows.setdefault(axis, []).append(tuple(float(v) for v in values))  # type: ignore[arg-type]
    return {axis: tuple(np.array(column) for column in zip(*values))  # type: ignore[misc]
            for axis, values in rows.items()}


def responses_csv(results: list[FrequencyResponse]) -> str:
    """The estimates as CSV text.

    Parameters
    ----------
    results : list of FrequencyResponse
        As run_frequency_response gives them.

    Returns
    -------
    str
        axis, frequency_hz, magnitude_db, phase_deg, coherence, trusted (0/1): a row per
        frequency per axis.
    """
    lines = ["axis,frequency_hz,magnitude_db,phase_deg,coherence,trusted"]
    for r in results:
        with np.errstate(divide="ignore"):
            magnitude = 20 * np.log10(np.abs(r.response))
        phase = np.degrees(np.angle(r.response))
        for f, m, p, c, ok in zip(r.frequency_hz, magnitude, phase, r.coherence, r.trusted):
            lines.append(f"{r.axis},{f:.6g},{m:.6g},{p:.6g},{c:.4f},{int(ok)}")
    return "\n".join(lines) + "\n"


def summary_table(results: list[FrequencyResponse]) -> str:
    """Bandwidth and peaks per axis as a Markdown table.

    Parameters
    ----------
    results : list of FrequencyResponse
        As run_frequency_response gives them.

    Returns
    -------
    str
        A row per axis; '–' for what the trusted frequencies do not show.
    """
    def num(v: float, unit: str) -> str:
        return "–" if not math.isfinite(v) else f"{v:.3g} {unit}"
    lines = [f"| axis | trusted (coherence >= {MIN_COHERENCE:g}) | bandwidth (-3 dB) "
             "| resonant peak | at | sensitivity peak Ms | at |", "|" + "---|" * 7]
    for r in results:
        f = r.frequency_hz[r.trusted]
        band = f"{f[0]:.3g}–{f[-1]:.3g} Hz" if len(f) else "none"
        lines.append(f"| {r.axis} | {band} | {num(r.bandwidth_hz, 'Hz')} "
                     f"| {num(r.peak_db, 'dB')} | {num(r.peak_hz, 'Hz')} "
                     f"| {num(r.sensitivity_peak_db, 'dB')} | {num(r.sensitivity_peak_hz, 'Hz')} |")
    return "\n".join(lines)


def bode_figure(stem: Path, results: list[FrequencyResponse],
                model: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None,
                caption: str = "") -> list[Path]:
    """Magnitude, phase and coherence per axis, the model's curve beside the estimate.

    Parameters
    ----------
    stem : path
        Written as STEM.png and STEM.svg.
    results : list of FrequencyResponse
        The estimates (the trusted frequencies drawn solid, the rest faint).
    model : dict, optional
        axis -> (Hz, dB, deg), as read_model gives it.
    caption : str, optional
        Goes under the panels.

    Returns
    -------
    list of Path
        The PNG and SVG files written.
    """
    from run_analysis.figure_style import pyplot, save

    plt = pyplot()
    fig, grid = plt.subplots(3, len(results), figsize=(4.2 * len(results) + 1, 7.5),
                             sharex="col", squeeze=False,
                             gridspec_kw={"height_ratios": [3, 3, 1.4]})
    for column, r in zip(grid.T, results):
        keep = r.frequency_hz > 0
        f, h, ok = r.frequency_hz[keep], r.response[keep], r.trusted[keep]
        magnitude = 20 * np.log10(np.abs(h))
        phase = np.degrees(np.angle(h))
        for ax, values in ((column[0], magnitude), (column[1], phase)):
            ax.semilogx(f, np.where(ok, np.nan, values), color="0.75", lw=0.8)
            ax.semilogx(f, np.where(ok, values, np.nan), color="C0", lw=1.4, label="estimate")
        if model and r.axis in model:
            mf, mdb, mdeg = model[r.axis]
            column[0].semilogx(mf, mdb, "--", color="C3", lw=1.2, label="linearised model")
            column[1].semilogx(mf, mdeg, "--", color="C3", lw=1.2)
        if math.isfinite(r.bandwidth_hz):
            column[0].axvline(r.bandwidth_hz, color="0.4", lw=0.8, ls=":")
        column[2].semilogx(f, r.coherence[keep], color="C2", lw=1.0)
        column[2].axhline(MIN_COHERENCE, color="0.5", lw=0.8, ls=":")
        column[0].set_title(r.axis)
        column[2].set_ylim(0, 1.05)
        column[2].set_xlabel("frequency f (Hz)")
    grid[0, 0].set_ylabel("|T| (dB)")
    grid[1, 0].set_ylabel("phase (deg)")
    grid[2, 0].set_ylabel("coherence")
    grid[0, 0].legend(loc="lower left", fontsize=8)
    fig.text(0.01, 0.005, caption or "Closed loop from the reference to the response, H1 "
             "estimate; faint where the coherence is under "
             f"{MIN_COHERENCE:g} or the reference did not excite it; dotted: the -3 dB "
             "bandwidth.", fontsize=8, va="bottom",
             wrap=True)
    fig.subplots_adjust(left=0.08, right=0.99, bottom=0.12, top=0.94, hspace=0.1, wspace=0.25)
    return save(fig, stem)
