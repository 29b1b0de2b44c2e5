"""Every figure quadsil draws, in the house style (figure_style): responses, commands,
noise PSDs, robustness.

The report, ``python -m run_analysis plot`` and ``python -m noise_injector psd`` all
draw here. Each figure is
written twice, as PNG (for the Markdown report) and SVG (for a paper). Pure: matplotlib's
Agg backend, no rclpy.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from run_analysis.metrics import AXES, StepMetrics, run_metrics, scored_as_steps
from run_analysis.figure_style import (  # noqa: F401  (figures.save is patched in tests)
    COMMANDS, CONTROLLER_LABELS, FORMATS, HATCHES, MAX_SERIES, NOISE_LINE_COLORS, QUANTITY,
    ZOOM_S, band_edges, legend_once, pyplot, save, series_styles)


def _first_step(rows: list[StepMetrics], axis: str) -> StepMetrics | None:
    return next((m for m in rows if m.axis == axis), None)


def tracking_figure(stem: Path, runs: dict[str, Any], band: float, caption: str,
                    zoom_s: float = ZOOM_S, window: float | None = None) -> list[Path]:
    """The four responses against their references (the paper's Figs. 6-10).

    Parameters
    ----------
    stem : path
        Written as STEM.png and STEM.svg.
    runs : dict
        label -> RunData (run_analysis.reader), or label -> a list of RunData: the seeds
        of one controller, drawn each faint, with their mean bold in the same colour.
    band : float
        The settling band, a fraction of the step (0.02 for 2 %), shaded around the
        reference; a dotted line marks a single run's settling time on each step.
    caption : str
        Goes under the panels (seed, noise level, band).
    zoom_s : float, optional
        s after each axis's first step in the right column (the left: the whole run).
    window : float, optional
        s each step is scored over (the settling marks); each run's own by default.

    Returns
    -------
    list of Path
        The files written.
    """
    plt = pyplot()
    fig, grid = plt.subplots(len(AXES), 2, figsize=(10, 10), width_ratios=(2.2, 1))
    seeds = {label: run if isinstance(run, list) else [run] for label, run in runs.items()}
    shown = {label: mean_run(each) for label, each in seeds.items()}
    every = {(label, n): run for label, each in seeds.items() for n, run in enumerate(each)}
    metrics = {label: run_metrics(run, band=band, window=window) for label, run in shown.items()}
    longest = max(shown, key=lambda name: len(shown[name].t))  # a diverged run stops early
    for row, axis in enumerate(AXES):
        _draw_responses(grid[row], axis, seeds, shown, metrics, shown[longest], band)
        step = _first_step(metrics[longest], axis)
        if step is not None:
            view = (step.step_time - 0.1 * zoom_s, step.step_time + zoom_s)
            zoom = grid[row, 1]
            zoom.set_xlim(*view)
            zoom.set_ylim(*_zoom_limits(every, axis, step, view, zoom))
            zoom.set_title(f"first {zoom_s:g} s after the step", loc="left")
            for mark in [m for m in zoom.lines if m.get_gid() == "settled mark"]:
                x = mark.get_xdata()[0]   # on the panel's edge, a mark read as its frame
                mark.set_visible(view[0] < x < view[1] - 0.02 * (view[1] - view[0]))
    for ax in grid[-1]:
        ax.set_xlabel("time t (s)")
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.08, top=0.92, wspace=0.24, hspace=0.3)
    legend_once(fig, grid.flat)
    fig.text(0.01, 0.005, caption, fontsize=8, va="bottom", wrap=True)
    return save(fig, stem)


def mean_run(runs: list[Any]) -> Any:
    """The seeds' mean response; one run is itself.

    Parameters
    ----------
    runs : list of RunData
        Runs of one set-up that differ in their seed.

    Returns
    -------
    RunData
        The longest seed with position and euler the mean over the seeds at each step; a
        seed that diverged counts while it lasted (NaN after, left out of the mean).
    """
    if len(runs) == 1:
        return runs[0]
    longest = max(runs, key=lambda run: len(run.t))

    def mean_of(name: str) -> np.ndarray:
        padded = np.full((len(runs), *getattr(longest, name).shape), np.nan)
        for k, run in enumerate(runs):
            padded[k, :len(run.t)] = getattr(run, name)
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a step where every seed ended
            return np.nanmean(padded, axis=0)

    return dataclasses.replace(longest, position=mean_of("position"), euler=mean_of("euler"))


def _draw_responses(row: Sequence[Any], axis: str, seeds: dict[str, list[Any]],
                    shown: dict[str, Any], metrics: dict[str, list[StepMetrics]],
                    longest: Any, band: float) -> None:
    """One axis in both panels of a row: band, reference, each response (and its seeds,
    faint), a single run's settling time."""
    _, reference = longest.axis(axis)
    low, high = band_edges(reference, band)
    for ax in row:
        # The band is 4 % of the step at 2 %: filled, and edged, so that it shows at full
        # scale too (a fill alone was a hairline there). A sine or a file has no steps,
        # so no band.
        if scored_as_steps(longest):
            ax.fill_between(longest.t, low, high, color="0.75", alpha=0.8, lw=0,
                            label=f"±{band * 100:g} % band")
            for edge in (low, high):
                ax.plot(longest.t, edge, color="0.35", lw=0.7, gid="band edge")
        ax.plot(longest.t, reference, "k--", lw=1, label="reference")
    styles = series_styles(list(shown))
    for k, (label, run) in enumerate(shown.items()):
        style = styles[label]
        several = len(seeds[label]) > 1
        if several:
            spread = _seed_spread(seeds[label], axis, run.t)
            for ax in row:   # the seeds' range, shaded: faint lines alone were lost
                ax.fill_between(run.t, *spread, color=style["color"], alpha=0.18, lw=0,
                                label=f"{label}, range of the seeds", gid="seed spread")
        for n, seed in enumerate(seeds[label] if several else []):
            for ax in row:
                ax.plot(seed.t, seed.axis(axis)[0], color=style["color"], lw=0.7, alpha=0.55,
                        label=f"{label}, each seed" if n == 0 else None)
        y, _ = run.axis(axis)
        step = _first_step(metrics[label], axis)
        name = f"{label}, mean of {len(seeds[label])} seeds" if several else label
        for ax in row:
            ax.plot(run.t, y, label=name, **style)
            if not several and step is not None and np.isfinite(step.settling_time):
                # A marker at the panel's top, each series a step lower: two runs that
                # settle at once were two lines on one another.
                ax.plot([step.step_time + step.settling_time], [0.97 - 0.07 * k], marker="v",
                        color=style["color"], ls="none", ms=6, transform=ax.get_xaxis_transform(),
                        label=f"{label} settled", gid="settled mark")
    for ax in row:
        ax.set_ylabel(QUANTITY[axis])


def _seed_spread(seeds: list[Any], axis: str, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The least and largest response of the seeds at each time of t (those that last)."""
    stacked = np.full((len(seeds), len(t)), np.nan)
    for i, seed in enumerate(seeds):
        y = seed.axis(axis)[0]
        stacked[i, :min(len(y), len(t))] = y[:len(t)]
    with np.errstate(all="ignore"):
        return np.nanmin(stacked, axis=0), np.nanmax(stacked, axis=0)


ZOOM_SPANS = 3.0   # steps beyond a step's ends the zoom shows at most (1.5 cut a 0.29 rad peak)


def _zoom_limits(runs: dict[str, Any], axis: str, step: StepMetrics,
                 window: tuple[float, float], ax: Any = None) -> tuple[float, float]:
    """y-limits that hold every response in the window, but at most ZOOM_SPANS steps
    beyond the step's ends, so a diverging run does not flatten the rise of the others;
    what that leaves out is said in the panel (ax)."""
    span = abs(step.final - step.initial) or 1.0
    low, high = min(step.initial, step.final), max(step.initial, step.final)
    for run in runs.values():
        y, _ = run.axis(axis)
        inside = y[(run.t >= window[0]) & (run.t <= window[1])]
        inside = inside[np.isfinite(inside)]
        if inside.size:
            low, high = min(low, inside.min()), max(high, inside.max())
    floor = min(step.initial, step.final) - ZOOM_SPANS * span
    ceiling = max(step.initial, step.final) + ZOOM_SPANS * span
    if ax is not None and (low < floor or high > ceiling):
        ax.text(0.99, 0.03, f"beyond the view: {low:.3g} to {high:.3g}", ha="right",
                va="bottom", fontsize=7, transform=ax.transAxes, color="#555555")
    low, high = max(low, floor), min(high, ceiling)
    margin = 0.05 * (high - low)
    return low - margin, high + margin


COMMAND_COLUMNS = 3   # runs whose command, applied and delivered U1-U4 are drawn


def commands_figure(stem: Path, runs: dict[str, Any], caption: str,
                    vehicles: dict[str, Any] | None = None) -> list[Path]:
    """U1-U4 of each run: what the controller commanded, what reached the plant (with the
    noise) and what its rotors delivered, against the torque limits.

    Parameters
    ----------
    stem : path
        Written as STEM.png and STEM.svg.
    runs : dict
        label -> RunData.
    caption : str
        Goes under the panels.
    vehicles : dict, optional
        label -> the plant's QuadParams (run_analysis.actuators.vehicle_of): draws what
        the rotors delivered (Eq. 12 of the recorded rotor speeds) and ±max_torque on
        U2..U4. Without it, command and applied only.

    Returns
    -------
    list of Path
        The files written.
    """
    from run_analysis.actuators import delivered_wrench

    plt = pyplot()
    # A column per run, up to COMMAND_COLUMNS (with three runs in one panel, nine lines hid
    # each other and the legend took a fifth of the figure); beyond, the commands alone.
    columns = len(runs) if len(runs) <= COMMAND_COLUMNS else 1
    fig, grid = plt.subplots(4, columns, figsize=(10 if columns == 1 else 4.2 * columns, 8),
                             sharex=True, squeeze=False)
    vehicles = vehicles or {}
    styles = series_styles(list(runs))
    for k, (label, run) in enumerate(runs.items()):
        column = grid[:, k if columns > 1 else 0]
        style, vehicle = styles[label], vehicles.get(label)
        delivered = None if vehicle is None else delivered_wrench(run.rotor_speeds, vehicle)
        alone = columns > 1 or len(runs) == 1   # this run's command, applied and delivered
        if alone:
            column[0].set_title(label, loc="left", color=style["color"])
        for channel, ax in enumerate(column):
            ax.plot(run.t, run.command[:, channel], lw=1.3,
                    label="command" if alone else f"{label} command", **style)
            if columns == 1 and len(runs) > 1:
                continue
            ax.plot(run.t, run.applied[:, channel], color="#444444", lw=0.7,
                    label="applied (command + noise)")
            if delivered is not None:
                ax.plot(run.t, delivered[:, channel], color="#000000", lw=0.9, ls=":",
                        label="delivered by the rotors")
    limits = sorted({v.max_torque for v in vehicles.values()})
    for channel, row in enumerate(grid):
        row[0].set_ylabel(COMMANDS[channel])
        for ax in row:
            for limit in limits if channel else []:
                for sign in (1, -1):
                    ax.axhline(sign * limit, color="#B00000", lw=0.8, ls="--",
                               label=f"limit ±{limit:g} N m")
    if len(runs) > COMMAND_COLUMNS:
        caption += (f" Commands only: {len(runs)} runs (the applied and delivered U1-U4 of "
                    f"up to {COMMAND_COLUMNS} runs are drawn, a column each).")
    for ax in grid[-1]:
        ax.set_xlabel("time t (s)")
    fig.subplots_adjust(left=0.1 if columns == 1 else 0.07, right=0.99, bottom=0.08, top=0.9,
                        hspace=0.15, wspace=0.25)
    legend_once(fig, grid.flat)
    fig.text(0.01, 0.005, caption, fontsize=8, va="bottom", wrap=True)
    return save(fig, stem)


def rotors_figure(stem: Path, runs: dict[str, Any], vehicles: dict[str, Any],
                  caption: str) -> list[Path]:
    """Each rotor's speed in a panel of its own, with 0 and max_rotor_speed.

    Parameters
    ----------
    stem : path
        Written as STEM.png and STEM.svg.
    runs : dict
        label -> RunData.
    vehicles : dict
        label -> its plant's QuadParams (max_rotor_speed, rad/s).
    caption : str
        Goes under the panels.

    Returns
    -------
    list of Path
        The PNG and SVG files written.
    """
    plt = pyplot()
    fig, grid = plt.subplots(4, 1, figsize=(10, 8), sharex=True)
    styles = series_styles(list(runs))
    for label, run in runs.items():
        for i, ax in enumerate(grid):
            ax.plot(run.t, run.rotor_speeds[:, i], label=label, **styles[label])
    for i, ax in enumerate(grid):
        ax.set_ylabel(f"rotor {i + 1} ω{i + 1} (rad/s)")
        speeds = np.concatenate([run.rotor_speeds[:, i] for run in runs.values()])
        limits = [(limit, f"limit {limit:g} rad/s", "--")
                  for limit in sorted({v.max_rotor_speed for v in vehicles.values()})]
        _limits_in_view(ax, speeds, [*limits, (0.0, "0 rad/s (a rotor cannot reverse)", ":")],
                        "rad/s")
    grid[-1].set_xlabel("time t (s)")
    fig.subplots_adjust(left=0.1, right=0.99, bottom=0.08, top=0.9, hspace=0.15)
    legend_once(fig, grid)
    fig.text(0.01, 0.005, caption, fontsize=8, va="bottom", wrap=True)
    return save(fig, stem)


def _limits_in_view(ax: Any, values: np.ndarray, limits: list[tuple[float, str, str]],
                    unit: str) -> None:
    """The y axis on the data, and each limit drawn where it falls in view or said in the
    panel where it does not: a 0-1000 rad/s axis flattened rotors near 225 rad/s."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return
    low, high = float(finite.min()), float(finite.max())
    pad = max(0.08 * (high - low), 1e-3 * max(abs(high), 1.0))
    view = (low - pad, high + pad)
    beyond = []
    for limit, label, style in limits:
        if view[0] - 2 * pad <= limit <= view[1] + 2 * pad:
            ax.axhline(limit, color="#B00000", lw=0.8, ls=style, label=label)
            view = (min(view[0], limit - pad), max(view[1], limit + pad))
        else:
            beyond.append(f"{limit:g} {unit} {'above' if limit > high else 'below'}, not reached")
    ax.set_ylim(*view)
    if beyond:
        ax.text(0.995, 0.96, "limits: " + "; ".join(beyond), transform=ax.transAxes,
                ha="right", va="top", fontsize=7, color="#B00000")


def percent_label(value: float) -> str:
    """A bar's percent, never rounded to a false 0: two significant digits below 1 %
    (0.05 % read '0.0'), one decimal above; '–' when it does not exist.

    Parameters
    ----------
    value : float
        Percent.

    Returns
    -------
    str
        ``'0.05'``, ``'0'`` (exactly none), ``'12.3'`` or ``'–'``.
    """
    if not np.isfinite(value):
        return "–"
    if value == 0:
        return "0"
    return f"{value:.2g}" if abs(value) < 1 else f"{value:.1f}"


SATURATION_NAMES = {"rotor_1": "rotor 1", "rotor_2": "rotor 2", "rotor_3": "rotor 3",
                    "rotor_4": "rotor 4", "u2": "U2 roll", "u3": "U3 pitch", "u4": "U4 yaw"}


def saturation_figure(stem: Path, fractions: dict[str, dict[str, float]], caption: str
                      ) -> list[Path]:
    """The share of the run each rotor sat at a limit and each torque was beyond its own.

    A group of bars per limit, a bar per run, each with its value in percent.

    Parameters
    ----------
    stem : path
        Written as STEM.png and STEM.svg.
    fractions : dict
        label -> run_analysis.actuators.saturation_fractions (fractions 0..1).
    caption : str
        Goes under the bars.

    Returns
    -------
    list of Path
        The PNG and SVG files written.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(10, 4))
    keys = list(SATURATION_NAMES)
    x = np.arange(len(keys))
    width = 0.8 / max(len(fractions), 1)
    styles = series_styles(list(fractions))
    for k, (label, values) in enumerate(fractions.items()):
        offset = x + (k - (len(fractions) - 1) / 2) * width
        percent = [100 * values.get(key, np.nan) for key in keys]
        ax.bar(offset, np.nan_to_num(percent, nan=0.0), width, label=label,
               color=styles[label]["color"], hatch=HATCHES[styles[label]["linestyle"]],
               edgecolor="white")
        for xi, value in zip(offset, percent):
            ax.text(xi, np.nan_to_num(value, nan=0.0), percent_label(value),
                    ha="center", va="bottom", fontsize=7)
    ax.set_xticks(x, [SATURATION_NAMES[key] for key in keys])
    ax.set_ylabel("time at the limit (%)")
    highest = max((100 * v for values in fractions.values() for v in values.values()
                   if np.isfinite(v)), default=0.0)
    ax.set_ylim(0, min(100.0, max(highest, 1.0)) * 1.15)  # a short saturation stays visible
    fig.subplots_adjust(left=0.08, right=0.99, bottom=0.22, top=0.82)
    legend_once(fig, [ax])
    fig.text(0.01, 0.005, caption + " Rotors: at 0 or at max_rotor_speed; torques: beyond "
             "±max_torque before the plant's limit.", fontsize=8, va="bottom", wrap=True)
    return save(fig, stem)


def differences_figure(stem: Path, rows: dict[str, list[StepMetrics] | list[list[StepMetrics]]],
                       caption: str) -> list[Path]:
    """Rise time, overshoot and settling time of each first step per axis, side by side,
    each bar with its value.

    Parameters
    ----------
    stem : path
        Written as STEM.png and STEM.svg.
    rows : dict
        label -> one run's metrics (run_metrics), or a list of them (its seeds): the bar is
        then the mean over the seeds where the metric exists, with its 95 % CI (Student t)
        as an error bar, and n under the value.
    caption : str
        Goes under the panels.

    Returns
    -------
    list of Path
        The files written.
    """
    from run_analysis.summary import summarize

    plt = pyplot()
    keys = (("rise_time", "rise time (s)"), ("overshoot", "overshoot (%)"),
            ("settling_time", "settling time (s)"))
    fig, grid = plt.subplots(1, 3, figsize=(11, 3.8))
    x = np.arange(len(AXES))
    width = 0.8 / max(1, len(rows))
    styles = series_styles(list(rows))
    for k, (label, steps) in enumerate(rows.items()):
        seeds = steps if steps and isinstance(steps[0], list) else [steps]
        color = styles[label]["color"]
        hatch = HATCHES[styles[label]["linestyle"]]
        where = x + (k - (len(rows) - 1) / 2) * width
        for ax, (key, _) in zip(grid, keys):
            cells = [summarize([getattr(_first_step(s, a), key, np.nan) for s in seeds])
                     for a in AXES]
            means = np.array([c["mean"] for c in cells])
            errors = np.array([c["ci95"] if c["n"] > 1 else 0.0 for c in cells])
            errors = np.nan_to_num(errors)
            below = np.minimum(errors, np.nan_to_num(means))  # cut at 0: none is negative
            ax.bar(where, np.nan_to_num(means, nan=0.0), width, color=color, label=label,
                   hatch=hatch, edgecolor="white", capsize=2, error_kw={"lw": 0.8},
                   yerr=np.vstack([below, errors]) if len(seeds) > 1 else None)
            for xi, mean, error, cell in zip(where, means, errors, cells):
                # The value on every bar, above its error bar; a metric that does not exist
                # is the word 'none' on the axis, grey and slanted: no bar, no height,
                # nothing to read as a value.
                if not np.isfinite(mean):
                    ax.text(xi, 0.02, "none", transform=ax.get_xaxis_transform(), rotation=90,
                            ha="center", va="bottom", fontsize=7, style="italic",
                            color="#777777", gid="no value")
                    continue
                text = f"{mean:.3g}" + (f" (n={cell['n']})" if len(seeds) > 1 else "")
                ax.annotate(text, (xi, mean + error), xytext=(0, 3), textcoords="offset points",
                            rotation=90, rotation_mode="anchor", ha="left", va="center",
                            fontsize=7, color=color, gid="bar value")
    for ax, (_, name) in zip(grid, keys):
        ax.set_xticks(x, AXES)
        ax.set_ylabel(name)
        ax.set_ylim(0, max(ax.get_ylim()[1], 1e-9) * 1.45)  # room for the values above the bars
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.2, top=0.83, wspace=0.3)
    legend_once(fig, grid)
    several = any(steps and isinstance(steps[0], list) for steps in rows.values())
    fig.text(0.01, 0.005, caption + "  'none': the metric does not exist (no bar)."
             + (" Bars of several seeds: their mean over the seeds where it exists (n), "
                "with its 95 % CI (Student t), cut at 0."
                if several else ""), fontsize=8, va="bottom", wrap=True)
    return save(fig, stem)


ATTITUDE = ("roll", "pitch", "yaw")   # the robustness figure's overshoot: like with like
DODGE = 0.035   # decades (log x) or parts of the x range (linear) between two lines' points


def robustness_figure(stem: Path, table: list[dict[str, Any]], x_key: str, x_label: str,
                      series_keys: Sequence[str] = ()) -> list[Path]:
    """Overshoot of the worst attitude axis and the settled fraction against a coordinate,
    a panel per color.

    A line per controller and per value of each of series_keys, its points set a little
    apart from the others' at each x (their error bars overlapped); error bars are the
    95 % CI of the mean over seeds, cut at 0 and flagged † above the point where they
    reach below; the settled fraction, pooled over the four axes, has its 95 % Wilson
    interval. A noise scale (a factor) is on a log axis, ticked ×0.5, ×1, ×2; any swept
    value is ticked where it was swept. The y-axes are shared along each row; one legend.

    Parameters
    ----------
    stem : path
        Written as STEM.png and STEM.svg.
    table : list of dict
        Rows of run_analysis.statistics.campaign_statistics.
    x_key : str
        The coordinate on the x-axis: ``scale`` or a swept NODE:NAME.
    x_label : str
        Its label, with its unit.
    series_keys : sequence of str, optional
        The other coordinates that vary: a line per value.

    Returns
    -------
    list of Path
        The PNG and SVG files written.
    """
    from run_analysis.summary import wilson_interval

    plt = pyplot()
    noises = sorted({r["noise"] for r in table})
    fig, grid = plt.subplots(2, len(noises), figsize=(3.6 * len(noises) + 0.6, 6.2),
                             squeeze=False, sharey="row", sharex=True)
    line_keys = ("controller", *series_keys)
    lines = sorted({tuple(r[k] for k in line_keys) for r in table})
    names = {line: CONTROLLER_LABELS.get(line[0], line[0])
             + "".join(f", {k} = {v}" for k, v in zip(series_keys, line[1:])) for line in lines}
    styles = series_styles(list(names.values()))
    values = sorted({r[x_key] for r in table}, key=str)
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    logarithmic = numeric and x_key == "scale" and min(values) > 0
    span = (max(values) - min(values)) if numeric and len(values) > 1 else 1.0
    for j, noise in enumerate(noises):
        for n, line in enumerate(lines):
            name, style = names[line], styles[names[line]]
            sel = [r for r in table if r["noise"] == noise
                   and tuple(r[key] for key in line_keys) == line]
            xs = sorted({r[x_key] for r in sel})
            shift = (n - (len(lines) - 1) / 2) * DODGE
            at = ([x * 10 ** shift for x in xs] if logarithmic else
                  [x + shift * span for x in xs] if numeric else xs)
            worst = [_worst_axis([r for r in sel if r[x_key] == x]) for x in xs]
            means = [w["overshoot_mean"] for w in worst]
            cis = [float(np.nan_to_num(w["overshoot_ci95"])) for w in worst]
            # Overshoot cannot be below 0: the interval is drawn down to 0 and flagged †
            # (it reached -400 % unflagged, Student t assuming a symmetric spread).
            below = [min(ci, m) if np.isfinite(m) else 0.0 for m, ci in zip(means, cis)]
            grid[0, j].errorbar(at, means, yerr=[below, cis], fmt="o", capsize=3,
                                label=name, **style)
            for x, m, ci in zip(at, means, cis):
                if np.isfinite(m) and m - ci < 0:
                    grid[0, j].annotate("†", (x, m + ci), xytext=(0, 2),
                                        textcoords="offset points", ha="center", va="bottom",
                                        color=style["color"])
            settled = [_pooled_settled([r for r in sel if r[x_key] == x], wilson_interval)
                       for x in xs]
            fraction = np.array([f for f, _, _ in settled])
            # Rounding can put a bound a hair past the fraction (0 of n): never a negative bar.
            below = np.maximum(fraction - [lo for _, lo, _ in settled], 0.0)
            above = np.maximum([hi for _, _, hi in settled] - fraction, 0.0)
            grid[1, j].errorbar(at, fraction, yerr=[below, above],
                                marker="o", capsize=3, label=name, **style)
        grid[0, j].set_title(f"{noise} noise")
        grid[1, j].set_xlabel(x_label)
        if logarithmic:
            grid[1, j].set_xscale("log")
            grid[1, j].set_xticks(values, [f"×{v:g}" for v in values])
            grid[1, j].minorticks_off()
        elif numeric:
            grid[1, j].set_xticks(sorted(values))  # at the swept values
    grid[0, 0].set_ylabel("overshoot of the worst attitude axis (%)\nmean ± 95 % CI over "
                          "seeds (†: cut at 0)")
    grid[1, 0].set_ylabel("fraction of runs settled, the 4\naxes pooled (95 % Wilson)")
    grid[1, 0].set_ylim(-0.05, 1.05)
    width = fig.get_size_inches()[0]
    fig.subplots_adjust(left=min(0.3, 0.9 / width), right=0.99, bottom=0.09, top=0.9,
                        wspace=0.08, hspace=0.15)  # the y-labels need 0.9 in whatever the width
    legend_once(fig, grid.flat)
    return save(fig, stem)


def _worst_axis(rows: list[dict[str, Any]]) -> dict[str, float]:
    """The attitude axis row with the largest mean overshoot (NaN when none has one):
    PID's altitude overshoot (86 %) was the 'worst axis' beside others' roll."""
    finite = [r for r in rows if r["axis"] in ATTITUDE and np.isfinite(r["overshoot_mean"])]
    if not finite:
        return {"overshoot_mean": np.nan, "overshoot_ci95": np.nan}
    return max(finite, key=lambda r: r["overshoot_mean"])


def _pooled_settled(rows: list[dict[str, Any]], wilson) -> tuple[float, float, float]:
    """The settled fraction of one point's axes pooled (runs x axes), and its 95 % Wilson
    interval: (fraction, low, high); NaN for none."""
    n = sum(int(r["runs"]) for r in rows)
    k = sum(round(r["settled_fraction"] * int(r["runs"])) for r in rows)
    if n == 0:
        return np.nan, np.nan, np.nan
    low, high = wilson(k, n)
    return k / n, low, high
