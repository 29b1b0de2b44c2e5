"""Step-response metrics of recorded runs (pure, no rclpy).

``step_info`` follows MATLAB's stepinfo (and python-control's step_info) with yinit and
yfinal given: yinit is the response when the step is commanded, yfinal the commanded
reference (not the noisy last sample), S = yfinal - yinit.

Each step is scored over its window: from the step to ``window`` s after it
(the run's ``quad_contract.runfolder.METRICS_WINDOW``, the recorder's ``metrics_window``
parameter, 15 s by default), or to the next step of the same axis if that comes sooner,
or to the run's end. Under noise, the peak, overshoot and settling time depend on how
long a response is looked at: the same seed gave 0.89 % roll overshoot in a 6 s run and
3.61 % in a 20 s run, whose peak came 13.1 s after the step. Within the window, a run's
length changes nothing, provided it lasts the window.

* rise time: from the first crossing of yinit + 0.1 S to the first crossing of
  yinit + 0.9 S after it (limits configurable), linearly interpolated between samples;
* overshoot: 100 * (peak beyond yfinal) / |S|, 0 if the response never crosses yfinal,
  and none (NaN) if it never rose: a response that never reached 90 % has no overshoot;
* undershoot: 100 * (the largest excursion from yinit away from yfinal) / |S|;
* peak, peak time: the response's value (axis units) at its largest excursion from
  yinit, and when (s after the step); so an undershoot-free response's peak is its
  settling max, never above it;
* settling min, settling max: the least and largest y once the response has risen;
* settling time: from the step to the moment after which |y - yfinal| <= band * |S|
  until the end of the window, interpolated at the band edge, provided it stays in the
  band at least ``hold`` s (DEFAULT_HOLD) before the window ends: a response that
  enters the band in the window's last moments has not shown that it settled;
* steady-state error: mean of yfinal - y over the last 10 % of the window;
* RMS tracking error: over the window, against the reference;
* IAE, ISE, ITAE: the integrals over the window of |e|, e^2 and (t - t_step) |e|,
  e = reference - y (axis units times s, squared units times s, units times s^2),
  by the trapezoidal rule;
* control effort: RMS of the axis's command channel over the window (U1 in N for
  altitude, U2..U4 in N m for roll, pitch, yaw).

A metric that does not exist (never reaches 90 %, never settles) is NaN, shown "–".
"""

from __future__ import annotations

import math

from dataclasses import asdict, dataclass

import numpy as np

from quad_contract.references import REFERENCE_SHAPE, STEP_SHAPES, STEPS
from quad_contract.runfolder import DEFAULT_METRICS_WINDOW, METRICS_WINDOW

AXES = ("roll", "pitch", "yaw", "altitude")
AXIS_CHANNEL = {"altitude": 0, "roll": 1, "pitch": 2, "yaw": 3}
AXIS_UNITS = {"roll": "rad", "pitch": "rad", "yaw": "rad", "altitude": "m"}


@dataclass(frozen=True)
class StepMetrics:
    axis: str
    step_time: float          # s
    initial: float            # yinit
    final: float              # yfinal, the commanded reference
    rise_time: float          # s
    overshoot: float          # percent of |S|
    settling_time: float      # s after the step
    steady_state_error: float  # axis units
    rms_error: float          # axis units
    control_effort: float     # N or N m
    undershoot: float = math.nan    # percent of |S|
    peak: float = math.nan          # axis units, y at its largest excursion from yinit
    peak_time: float = math.nan     # s after the step
    settling_min: float = math.nan  # axis units, once risen
    settling_max: float = math.nan  # axis units, once risen
    window: float = math.nan        # s scored after the step (its window, or less)
    iae: float = math.nan           # axis units x s
    ise: float = math.nan           # squared axis units x s
    itae: float = math.nan          # axis units x s^2

    def as_dict(self) -> dict:
        """The row as JSON-ready values.

        Returns
        -------
        dict
            Every field; a metric that does not exist (NaN) is None (null).
        """
        return {k: None if isinstance(v, float) and math.isnan(v) else v
                for k, v in asdict(self).items()}


# The settling band is a fraction of the step everywhere inside (python-control's
# SettlingTimeThreshold too); people give it in percent, and band_from_percent converts
# at the edge: the CLIs' --band, the API's band=, a campaign spec's band:.
DEFAULT_BAND = 0.02  # the paper's 2 %
MAX_BAND = 0.5  # wider, and "settled" no longer means near the reference
MIN_BAND_PERCENT = 0.5  # below, a value is a fraction given where percent belongs (0.05)
DEFAULT_HOLD = 0.5  # s a response must stay in its band, at the least, to count as settled


def band_from_percent(percent: object, where: str = "--band") -> float:
    """The settling band as a fraction of the step, from percent: the one conversion, at the
    edge (the CLIs' --band, the API's band=, a campaign spec's band:).

    Parameters
    ----------
    percent : float or None
        The band in percent of the step, a finite number in [0.5, 50]; None gives
        DEFAULT_BAND. A smaller one is a fraction given where percent belongs (band=0.05
        made every settling time NaN).
    where : str, optional
        How the message names the value (``--band``, ``band=``, a spec's key).

    Returns
    -------
    float
        The band, a fraction (0.02 for 2 %).

    Raises
    ------
    ValueError
        One line, naming where, the value and the range.
    """
    if percent is None:
        return DEFAULT_BAND
    ok = (isinstance(percent, (int, float)) and not isinstance(percent, bool)
          and math.isfinite(percent) and 0 < percent <= 100 * MAX_BAND)
    if not ok:
        raise ValueError(f"{where} {percent!r}: expected a settling band in percent, a number "
                         f"> 0 and <= {100 * MAX_BAND:g} (the paper used 2 and 5)")
    if percent < MIN_BAND_PERCENT:
        raise ValueError(f"{where} {percent!r}: a settling band in percent, so this is "
                         f"{percent:g} %; for {100 * percent:g} % give {100 * percent:g} "
                         f"(bands of at least {MIN_BAND_PERCENT:g} % are taken)")
    return percent / 100


def checked_window(window: object, where: str = "--window") -> float | None:
    """A metrics window as given (s; None: each run's own), or ValueError in one line.

    Parameters
    ----------
    window : float or None
        s after each step; None leaves each run its own (its scenario's metrics_window).
    where : str, optional
        How the message names the value (``--window``, ``window=``).

    Returns
    -------
    float or None
        The window in s.
    """
    if window is None:
        return None
    if (isinstance(window, bool) or not isinstance(window, (int, float))
            or not math.isfinite(window) or window <= 0):
        raise ValueError(f"{where} {window!r}: expected seconds after each step (a number "
                         f"> 0), or none for each run's own ({DEFAULT_METRICS_WINDOW:g} s "
                         f"unless its scenario says)")
    return float(window)


def window_text(windows: set[float]) -> str:
    """The windows of a set of rows as a sentence's part.

    Parameters
    ----------
    windows : set of float
        s, the windows the rows were scored over (as asked: not cut by a step or an end).

    Returns
    -------
    str
        ``'15 s after the step, or to the next step of its axis'``, or the several.
    """
    each = " or ".join(f"{w:g}" for w in sorted(windows)) or f"{DEFAULT_METRICS_WINDOW:g}"
    return f"{each} s after the step, or to the next step of its axis"


def percent_text(band: float) -> str:
    """A band as people read it.

    Parameters
    ----------
    band : float
        A fraction of the step.

    Returns
    -------
    str
        ``'2 %'`` for 0.02.
    """
    return f"{100 * band:g} %"


def _first_crossing(t: np.ndarray, r: np.ndarray, level: float) -> float:
    """First time the normalised response r reaches level, interpolated; NaN if never."""
    above = np.flatnonzero(r >= level)
    if above.size == 0:
        return float("nan")
    i = int(above[0])
    if i == 0:
        return float(t[0])
    return float(np.interp(level, [r[i - 1], r[i]], [t[i - 1], t[i]]))


def rise_time(t: np.ndarray, r: np.ndarray, limits: tuple[float, float] = (0.1, 0.9)) -> float:
    """Time from the first crossing of the lower rise limit to the next of the upper one.

    Parameters
    ----------
    t : (K,) array
        Time, s.
    r : (K,) array
        The response normalised to the step, (y - yinit) / (yfinal - yinit).
    limits : (float, float), optional
        The rise limits, fractions of the step (10 % and 90 %).

    Returns
    -------
    float
        s, interpolated between samples; NaN if the response never reaches both.
    """
    low = _first_crossing(t, r, limits[0])
    if np.isnan(low):
        return float("nan")
    after = t >= low
    high = _first_crossing(t[after], r[after], limits[1])
    return high - low


def overshoot(r: np.ndarray) -> float:
    """How far the normalised response passes the step's end.

    Parameters
    ----------
    r : (K,) array
        The response normalised to the step.

    Returns
    -------
    float
        Percent of the step (0 if it never passes 1).
    """
    return float(max(0.0, np.max(r) - 1.0) * 100.0)


def settling_time(t: np.ndarray, r: np.ndarray, band: float, hold: float = 0.0) -> float:
    """Time after which the response stays in the band to the end of the step.

    Parameters
    ----------
    t : (K,) array
        Time, s, from the step.
    r : (K,) array
        The response normalised to the step.
    band : float
        Half-width of the band, a fraction of the step.
    hold : float, optional
        s it must stay in the band at the least before t[-1] to count as settled.

    Returns
    -------
    float
        s from t[0], interpolated at the band's edge; 0 if it never leaves the band; NaN if
        it ends outside, or inside for less than hold.
    """
    error = np.abs(r - 1.0)
    outside = np.flatnonzero(error > band)
    if outside.size == 0:
        return 0.0
    i = int(outside[-1])
    if i == len(r) - 1:
        return float("nan")
    crossing = float(np.interp(band, [error[i + 1], error[i]], [t[i + 1], t[i]]))
    if t[-1] - crossing < hold:
        return float("nan")
    return crossing - float(t[0])


STEP_INFO_KEYS = ("rise_time", "settling_time", "settling_min", "settling_max", "overshoot",
                  "undershoot", "peak", "peak_time")


def step_info(t: np.ndarray, y: np.ndarray, yinit: float, yfinal: float,
              band: float = DEFAULT_BAND, rise_limits: tuple[float, float] = (0.1, 0.9),
              hold: float = DEFAULT_HOLD) -> dict[str, float]:
    """The step-response characteristics of one step, from any arrays.

    Parameters
    ----------
    t : array_like
        Times of the samples, s, increasing; t[0] is the instant of the step.
    y : array_like
        The response at those times, in the axis's units (rad, m, ...).
    yinit : float
        The response when the step is commanded.
    yfinal : float
        The commanded value (the reference after the step), not the last sample.
    band : float, optional
        Settling band, a fraction of the step size |yfinal - yinit| (0.02 for 2 %).
    rise_limits : (float, float), optional
        Fractions of the step between which the rise time is measured (0.1, 0.9).
    hold : float, optional
        s the response must stay in the band, at the least, before t[-1] to count as
        settled (DEFAULT_HOLD); 0 accepts an entry at the last sample.

    Returns
    -------
    dict
        ``rise_time`` (s), ``settling_time`` (s after t[0]), ``settling_min`` and
        ``settling_max`` (axis units, once risen), ``overshoot`` and ``undershoot``
        (percent of the step), ``peak`` (y at its largest excursion from yinit, axis
        units) and ``peak_time`` (s after t[0]). A characteristic that does not exist (never rose,
        never settled, a zero step, a non-finite response) is NaN.

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 10001)
    >>> info = step_info(t, 1.0 - np.exp(-t), 0.0, 1.0)
    >>> round(info["rise_time"], 3), round(info["settling_time"], 3)
    (2.197, 3.912)
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    size = yfinal - yinit
    if size == 0 or not np.all(np.isfinite(y)) or y.size == 0:
        return dict.fromkeys(STEP_INFO_KEYS, float("nan"))
    r = (y - yinit) / size
    rise = rise_time(t, r, rise_limits)
    k = int(np.argmax(np.abs(y - yinit)))
    risen = t >= _first_crossing(t, r, rise_limits[1]) if np.isfinite(rise) else None
    return {"rise_time": rise,
            "settling_time": settling_time(t, r, band, hold),
            "settling_min": float(np.min(y[risen])) if risen is not None else float("nan"),
            "settling_max": float(np.max(y[risen])) if risen is not None else float("nan"),
            "overshoot": overshoot(r) if np.isfinite(rise) else float("nan"),
            "undershoot": float(max(0.0, -np.min(r)) * 100.0),
            "peak": float(y[k]),
            "peak_time": float(t[k] - t[0])}


def step_times(reference: np.ndarray) -> list[int]:
    """Where a piecewise-constant reference changes.

    Parameters
    ----------
    reference : (K,) array
        The reference of one degree of freedom.

    Returns
    -------
    list of int
        The indices of the first sample of each new value.
    """
    return [int(i) + 1 for i in np.flatnonzero(np.diff(reference) != 0)]


def axis_metrics(axis: str, t: np.ndarray, y: np.ndarray, reference: np.ndarray,
                 command: np.ndarray, band: float = DEFAULT_BAND,
                 rise_limits: tuple[float, float] = (0.1, 0.9),
                 window: float = DEFAULT_METRICS_WINDOW) -> list[StepMetrics]:
    """Metrics of every step of one degree of freedom.

    Parameters
    ----------
    axis : str
        roll, pitch, yaw or altitude (names the rows).
    t : array_like
        s, one per control step.
    y, reference : array_like
        The response and its piecewise-constant reference (rad or m).
    command : array_like
        That axis's command channel (N for altitude's U1, N m for the torques).
    band : float, optional
        Settling band, a fraction of each step (0.02).
    rise_limits : (float, float), optional
        Fractions of the step between which the rise time is measured.
    window : float, optional
        s after each step that it is scored over, at most (DEFAULT_METRICS_WINDOW).

    Returns
    -------
    list of StepMetrics
        One per step, each measured from its step over its window: ``window`` s, or to
        the next step or the end if sooner (the row's ``window`` says how long).
    """
    out = []
    starts = step_times(reference)
    for n, i in enumerate(starts):
        after = starts[n + 1] if n + 1 < len(starts) else len(t)
        end = min(after, window_end(t, i, window))
        seg = slice(i, end)
        yinit, yfinal = float(y[i]), float(reference[i])
        ts, error = t[seg] - t[i], reference[seg] - y[seg]
        info = step_info(ts, y[seg], yinit, yfinal, band, rise_limits)
        tail = slice(end - max(1, (end - i) // 10), end)
        out.append(StepMetrics(
            axis=axis, step_time=float(t[i]), initial=yinit, final=yfinal, **info,
            steady_state_error=float(np.mean(reference[tail] - y[tail])),
            rms_error=float(np.sqrt(np.mean(error ** 2))),
            control_effort=float(np.sqrt(np.mean(command[seg] ** 2))),
            window=float(ts[-1]), **integral_errors(ts, error)))
    return out


def window_end(t: np.ndarray, i: int, window: float) -> int:
    """Where a step's window ends.

    Parameters
    ----------
    t : (K,) array
        s, increasing.
    i : int
        The step's sample.
    window : float
        s after t[i].

    Returns
    -------
    int
        The index just past the samples within window s of t[i] (a sample a rounding
        error beyond counts as in: 10 ms steps do not add up exactly); len(t) at most.
    """
    return int(np.searchsorted(t, t[i] + window + 1e-9, side="right"))


def integral_errors(t: np.ndarray, error: np.ndarray) -> dict[str, float]:
    """IAE, ISE and ITAE of an error signal over its samples, by the trapezoidal rule.

    Parameters
    ----------
    t : (K,) array
        s from the step (t[0] = 0).
    error : (K,) array
        reference - response, in the axis's units.

    Returns
    -------
    dict
        ``iae`` (units x s), ``ise`` (units^2 x s), ``itae`` (units x s^2); NaN for a
        non-finite error.

    Examples
    --------
    >>> t = np.linspace(0.0, 50.0, 50001)
    >>> {k: round(v, 4) for k, v in integral_errors(t, np.exp(-t / 2.0)).items()}
    {'iae': 2.0, 'ise': 1.0, 'itae': 4.0}
    """
    if not np.all(np.isfinite(error)) or len(t) < 2:
        return dict.fromkeys(("iae", "ise", "itae"), float("nan"))
    magnitude = np.abs(error)
    return {"iae": float(np.trapezoid(magnitude, t)),
            "ise": float(np.trapezoid(error ** 2, t)),
            "itae": float(np.trapezoid((t - t[0]) * magnitude, t))}


def run_window(run) -> float:
    """The window a run's steps are scored over.

    Parameters
    ----------
    run : RunData
        A loaded run.

    Returns
    -------
    float
        s: its manifest's (the scenario's metrics_window), DEFAULT_METRICS_WINDOW for a
        run made before the manifest kept it.
    """
    return float(run.manifest.get(METRICS_WINDOW, DEFAULT_METRICS_WINDOW))


def run_metrics(run, band: float = DEFAULT_BAND, rise_limits: tuple[float, float] = (0.1, 0.9),
                window: float | None = None) -> list[StepMetrics]:
    """Metrics of every step on every degree of freedom of a loaded run.

    Parameters
    ----------
    run : RunData
        A run's signals (run_analysis.reader.load_run, or a Simulation's data).
    band, rise_limits
        As for ``axis_metrics``.
    window : float, optional
        s each step is scored over at most; the run's own (run_window) by default.

    Returns
    -------
    list of StepMetrics
        Roll, pitch, yaw, then altitude; in s, percent and the axis's units. None for
        a run whose references are not steps (a sine has no rise time): see
        ``tracking_metrics``.
    """
    window = run_window(run) if window is None else window
    out: list[StepMetrics] = []
    if not scored_as_steps(run):
        return out
    for axis in AXES:
        y, reference = run.axis(axis)
        out += axis_metrics(axis, run.t, y, reference, run.command[:, AXIS_CHANNEL[axis]],
                            band, rise_limits, window)
    return out


def reference_shape(run) -> str:
    """What a run's references are.

    Parameters
    ----------
    run : RunData
        A loaded run.

    Returns
    -------
    str
        Its manifest's ``reference_shape`` (quad_contract.references.REFERENCE_SHAPES);
        steps for a run made before the manifest kept it.
    """
    return str(run.manifest.get(REFERENCE_SHAPE, STEPS))


def scored_as_steps(run) -> bool:
    """Whether a run's references are steps, scored by rise, overshoot and settling.

    Parameters
    ----------
    run : RunData
        A loaded run.

    Returns
    -------
    bool
        True for the steps and staircase shapes; False for sine, chirp and file, which
        are scored as tracking only.
    """
    return reference_shape(run) in STEP_SHAPES


@dataclass(frozen=True)
class TrackingMetrics:
    axis: str
    start: float            # s, the first sample scored
    end: float              # s, the last
    rms_error: float        # axis units
    peak_error: float       # axis units, the largest |reference - y|
    peak_error_time: float  # s, when
    iae: float              # axis units x s
    ise: float              # squared axis units x s
    itae: float             # axis units x s^2, t from start
    control_effort: float   # N or N m, RMS of the axis's command channel

    def as_dict(self) -> dict:
        """The row as JSON-ready values.

        Returns
        -------
        dict
            Every field; None for a metric that does not exist.
        """
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}


def axis_tracking(axis: str, t: np.ndarray, y: np.ndarray, reference: np.ndarray,
                  command: np.ndarray) -> TrackingMetrics:
    """How closely one degree of freedom followed its reference over the samples given.

    Parameters
    ----------
    axis : str
        roll, pitch, yaw or altitude.
    t : (K,) array
        s, increasing.
    y, reference : (K,) array
        The response and its reference (rad or m), any shape of reference.
    command : (K,) array
        The axis's command channel (N or N m).

    Returns
    -------
    TrackingMetrics
        RMS and peak error, IAE, ISE and ITAE (e = reference - y, by the trapezoidal
        rule, ITAE's time from t[0]) and the RMS control effort.

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 1001)
    >>> m = axis_tracking("roll", t, np.zeros_like(t), np.full_like(t, 0.1), np.ones_like(t))
    >>> round(m.rms_error, 6), round(m.peak_error, 6), round(m.iae, 6), round(m.itae, 6)
    (0.1, 0.1, 0.1, 0.05)
    """
    error = np.asarray(reference, float) - np.asarray(y, float)
    k = int(np.argmax(np.abs(error))) if np.all(np.isfinite(error)) else 0
    return TrackingMetrics(
        axis=axis, start=float(t[0]), end=float(t[-1]),
        rms_error=float(np.sqrt(np.mean(error ** 2))),
        peak_error=float(np.abs(error[k])) if np.all(np.isfinite(error)) else math.nan,
        peak_error_time=float(t[k]), **integral_errors(t, error),
        control_effort=float(np.sqrt(np.mean(np.asarray(command, float) ** 2))))


def tracking_metrics(run, start: float = 0.0) -> list[TrackingMetrics]:
    """Tracking metrics of every axis of a run, from start to its end.

    Parameters
    ----------
    run : RunData
        A loaded run, of any reference shape.
    start : float, optional
        s: the first sample scored (0, the whole run).

    Returns
    -------
    list of TrackingMetrics
        Roll, pitch, yaw, then altitude.
    """
    i = int(np.searchsorted(run.t, start - 1e-9))
    seg = slice(i, len(run.t))
    return [axis_tracking(axis, run.t[seg], *(v[seg] for v in run.axis(axis)),
                          run.command[seg, AXIS_CHANNEL[axis]]) for axis in AXES]


def tracking_table(rows: list[TrackingMetrics]) -> str:
    """Tracking metrics as a Markdown table.

    Parameters
    ----------
    rows : list of TrackingMetrics
        One row per axis (tracking_metrics).

    Returns
    -------
    str
        The span scored, RMS and peak error, IAE, ISE, ITAE and control effort, each
        with its unit.
    """
    lines = ["| axis | from → to (s) | RMS error | peak error (at s) | IAE | ISE | ITAE "
             "| control effort |", "|" + "---|" * 8]
    for m in rows:
        unit = AXIS_UNITS[m.axis]
        lines.append(
            f"| {m.axis} | {m.start:g} → {m.end:g} | {m.rms_error:.2e} {unit} "
            f"| {m.peak_error:.2e} {unit} ({m.peak_error_time:g}) | {m.iae:.2e} {unit} s "
            f"| {m.ise:.2e} {unit}² s | {m.itae:.2e} {unit} s² "
            f"| {m.control_effort:.3g} {'N' if m.axis == 'altitude' else 'N m'} |")
    return "\n".join(lines)


def fmt(value: float, digits: int = 2) -> str:
    """A metric as the paper prints it.

    Parameters
    ----------
    value : float or None
        The metric.
    digits : int, optional
        Decimals.

    Returns
    -------
    str
        ``'–'`` when it does not exist (None, NaN, inf).
    """
    return "–" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def metrics_table(rows: list[StepMetrics]) -> str:
    """A run's metrics as a Markdown table.

    Parameters
    ----------
    rows : list of StepMetrics
        One row per step (run_metrics).

    Returns
    -------
    str
        Step time, from → to, the window scored (s after the step), rise, overshoot,
        settling, steady-state and RMS error, IAE and control effort, each with its unit;
        '–' for a metric that does not exist.
    """
    head = ("| axis | step at (s) | from → to | window (s) | rise time (s) | overshoot (%) "
            "| settling time (s) | steady-state error | RMS error | IAE | control effort |")
    lines = [head, "|" + "---|" * 11]
    for m in rows:
        unit = AXIS_UNITS[m.axis]
        lines.append(
            f"| {m.axis} | {m.step_time:g} | {m.initial:.3g} → {m.final:.3g} {unit} "
            f"| {fmt(m.window)} | {fmt(m.rise_time)} | {fmt(m.overshoot)} "
            f"| {fmt(m.settling_time)} | {m.steady_state_error:.2e} {unit} "
            f"| {m.rms_error:.2e} {unit} | {m.iae:.2e} {unit} s "
            f"| {m.control_effort:.3g} {'N' if m.axis == 'altitude' else 'N m'} |")
    return "\n".join(lines)
