"""The house style of every figure: colours, line styles, the legend and the files.

``figures`` draws each figure in it; a label, a colour or a file format is changed here.
Pure: matplotlib's Agg backend, no rclpy.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from run_analysis.metrics import step_times

FORMATS = ("png", "svg")
QUANTITY = {"roll": "roll φ (rad)", "pitch": "pitch θ (rad)", "yaw": "yaw ψ (rad)",
            "altitude": "altitude z (m)"}
COMMANDS = ("U1 thrust (N)", "U2 roll torque (N m)", "U3 pitch torque (N m)",
            "U4 yaw torque (N m)")
# Okabe-Ito: told apart by colour-blind readers, and each dark enough on white.
SERIES = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
# The noise colours as the eye expects them, each dark enough to read on white paper.
NOISE_LINE_COLORS = {"white": "#7f7f7f", "pink": "#d6589f", "brown": "#8c510a", "blue": "#2166ac",
                "purple": "#762a83"}
STYLE = {"font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "legend.fontsize": 8,
         "xtick.labelsize": 8, "ytick.labelsize": 8, "lines.linewidth": 1.2,
         "axes.grid": True, "grid.alpha": 0.3, "svg.fonttype": "none", "savefig.dpi": 130}
ZOOM_S = 3.0  # s after the first step in the zoomed column: long enough to see every rise


# One colour per built-in controller in every figure and report, whichever others are
# drawn beside it (it was the k-th series' colour: green in one report, orange in another).
CONTROLLER_COLORS = {"pid": SERIES[0], "lyapunov": SERIES[1], "backstepping": SERIES[2]}
# How figures and the report name a controller (a plug-in law or external: its own name).
CONTROLLER_LABELS = {"pid": "PID", "lyapunov": "Lyapunov-based", "backstepping": "backstepping",
                     "betaflight": "Betaflight 4.6"}
# The rest (a plug-in law, a flight stack, an external controller) take colours no built-in
# one has: a plug-in law was drawn in Lyapunov's orange.
OTHER_COLORS = tuple(c for c in SERIES if c not in CONTROLLER_COLORS.values())


LINE_STYLES = ("-", "--", "-.", ":")
HATCHES = {"-": "", "--": "//", "-.": "..", ":": "xx"}  # a bar's twin of each line style


def series_style(k: int, label: str = "") -> dict[str, str]:
    """Colour and line style of one series drawn alone.

    Parameters
    ----------
    k : int
        Its place among the series.
    label : str, optional
        Its label: a built-in controller named in it (as a word) gives its own colour,
        else the k-th of the others' (OTHER_COLORS); then again dashed, dash-dotted. For
        several series drawn together, ``series_styles``.

    Returns
    -------
    dict
        ``color`` and ``linestyle``, as matplotlib takes them.
    """
    return {"color": _color(k, label), "linestyle": LINE_STYLES[k // len(SERIES) % 3]}


def series_styles(labels: Sequence[str]) -> dict[str, dict[str, str]]:
    """Colour and line style of each series drawn together, each told apart.

    A built-in controller keeps its own colour (CONTROLLER_COLORS) in every figure; the
    others take, in their order, colours no built-in one has (OTHER_COLORS). Series that
    share a colour (two runs of one controller) differ in line style: solid, dashed,
    dash-dotted, dotted, in their order.

    Parameters
    ----------
    labels : sequence of str
        The series' labels, in drawing order.

    Returns
    -------
    dict of str to dict
        label -> ``color`` and ``linestyle``.
    """
    out: dict[str, dict[str, str]] = {}
    others = 0
    for label in labels:
        color = _built_in_color(label)
        if color is None:
            color, others = OTHER_COLORS[others % len(OTHER_COLORS)], others + 1
        same = sum(style["color"] == color for style in out.values())
        out[label] = {"color": color, "linestyle": LINE_STYLES[same % len(LINE_STYLES)]}
    return out


def _color(k: int, label: str) -> str:
    return _built_in_color(label) or OTHER_COLORS[k % len(OTHER_COLORS)]


def _built_in_color(label: str) -> str | None:
    """A built-in controller's colour when the label names one as a word (its own name or
    its report label, PID, Lyapunov, backstepping), else None."""
    words = re.split(r"[\s/,()\-]+", label)   # "Lyapunov-based (diverged)" names lyapunov
    return next((CONTROLLER_COLORS[w.lower()] for w in words if w.lower() in CONTROLLER_COLORS),
                None)


def pyplot():
    """matplotlib.pyplot on the file-only Agg backend, with the house style."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update(STYLE)
    return plt


def save(fig: Any, stem: Path) -> list[Path]:
    """Write a figure as STEM.png and STEM.svg, and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure; saved with a tight bounding box, so nothing outside it is cut off.
        The box is measured once, at the PNG's resolution, for both files: matplotlib's
        ``bbox_inches="tight"`` drew the figure once more per file to measure it, a third
        of a report's time (the PNG is the same byte for byte; ``test_figure_style.py``).
    stem : path
        The files' path without the suffix.

    Returns
    -------
    list of Path
        The PNG and SVG files written.
    """
    plt = pyplot()
    paths = [Path(f"{stem}.{ext}") for ext in FORMATS]
    fig.set_dpi(plt.rcParams["savefig.dpi"])   # STYLE's: a number, the PNG's
    box = fig.get_tightbbox(fig.canvas.get_renderer()).padded(plt.rcParams["savefig.pad_inches"])
    for path in paths:
        fig.savefig(path, bbox_inches=box)
    plt.close(fig)
    return paths


def band_edges(reference: np.ndarray, band: float) -> tuple[np.ndarray, np.ndarray]:
    """The settling band around each step's reference: reference ± band |step|.

    Parameters
    ----------
    reference : (K,) array
        The reference, rad or m, one value per control step.
    band : float
        A fraction of the step (0.02 for 2 %).

    Returns
    -------
    low, high : (K,) ndarray
        The band's edges; NaN before the first step, so nothing is drawn where no step has
        been commanded.
    """
    reference = np.asarray(reference, float)
    half = np.full(reference.shape, np.nan)
    starts = step_times(reference)
    for n, i in enumerate(starts):
        end = starts[n + 1] if n + 1 < len(starts) else len(reference)
        half[i:end] = band * abs(reference[i] - reference[i - 1])
    return reference - half, reference + half


MAX_LEGEND_COLUMNS = 6
LEGEND_GAP_PX = 4   # between the legend and the panels' top, at 100 dpi
# Runs one figure tells apart: the others' 4 colours, each in 4 line styles (a built-in
# controller's runs: its colour in 4).
MAX_SERIES = len(OTHER_COLORS) * len(LINE_STYLES)


def legend_once(fig: Any, axes: Sequence[Any]) -> Any:
    """One legend for the figure, above the panels, with every label drawn in any panel.

    As many columns as fit the figure's width (at most MAX_LEGEND_COLUMNS): six columns
    of four overlaid runs run past both edges. Up to MAX_SERIES runs can be told apart
    (colour and line style).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    axes : sequence of matplotlib.axes.Axes
        Its panels, whose labels the legend gathers (each once).

    Returns
    -------
    matplotlib.legend.Legend
        The legend.
    """
    axes = list(axes)   # a grid's .flat is read twice
    seen: dict[str, Any] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(label, handle)
    renderer = fig.canvas.get_renderer()
    # Just above the panels' top (their titles included), growing upward: however many
    # rows, it covers no panel, and it sits on them (anchored at the figure's top edge it
    # floated 60 to 80 px above them); save's tight bounding box takes it in.
    top = max(ax.get_tightbbox(renderer).y1 for ax in axes)
    anchor = (top + LEGEND_GAP_PX * fig.dpi / 100) / fig.bbox.height
    for ncol in range(min(len(seen), MAX_LEGEND_COLUMNS), 0, -1):
        legend = fig.legend(list(seen.values()), list(seen), loc="lower center", ncol=ncol,
                            frameon=False, bbox_to_anchor=(0.5, anchor), borderaxespad=0.0)
        if ncol == 1 or legend.get_window_extent(renderer).width <= 0.98 * fig.bbox.width:
            return legend
        legend.remove()
    return None
