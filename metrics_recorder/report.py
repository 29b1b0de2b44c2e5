"""Campaign report from run folders alone: tables, paper comparison, claim check, figures.

Everything is recomputed from the bags, so `python -m metrics_recorder report DIR`
regenerates the report of old runs at any time. The paper's published values
(Tables 5-9, transcribed from the paper into paper_tables.csv beside this file) are
shown next to ours and never feed into our numbers.
"""

from __future__ import annotations

import csv
import math
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from metrics_recorder.bag import MANIFEST, read_manifest
from metrics_recorder.metrics import AXES, DEFAULT_BAND, StepMetrics, fmt, run_metrics
from metrics_recorder.reader import RunData, load_run
from noise_injector.colored import COLOR_EXPONENTS
from quad_controllers.laws import LAWS
from quadsil.contract.threads import fork_is_safe

PAPER_TABLES = Path(__file__).with_name("paper_tables.csv")
NOISES = tuple(COLOR_EXPONENTS)   # the paper's five colors, in its order
CONTROLLERS = tuple(LAWS)         # the paper's three laws, in its order
LABELS = {"pid": "PID", "lyapunov": "Lyapunov-based", "backstepping": "backstepping"}
AXIS_LABELS = {"roll": "Roll angle", "pitch": "Pitch angle", "yaw": "Yaw angle",
               "altitude": "Altitude"}
METRICS = (("rise_time", "Rise time (s)"), ("overshoot", "Overshoot (%)"),
           ("settling_time", "Settling time (s)"))
PAPER_TABLE_NUMBER = {"white": 5, "pink": 6, "brown": 7, "blue": 8, "purple": 9}


@dataclass
class Cell:
    """First-step metrics of one (noise, controller, axis)."""

    rise_time: float
    overshoot: float
    settling_time: float


def paper_values() -> dict[tuple[str, str, str], Cell]:
    out = {}
    with open(PAPER_TABLES, newline="") as f:
        for row in csv.DictReader(f):
            num = [float(row[k]) if row[k] else math.nan
                   for k in ("rise_time_s", "overshoot_pct", "settling_time_s")]
            out[(row["noise"], row["controller"], row["axis"])] = Cell(*num)
    return out


def find_runs(root: Path) -> dict[tuple[str, str], Path]:
    """Finished runs below root, by (noise, controller); the newest wins a tie."""
    found: dict[tuple[str, str], Path] = {}
    for manifest_path in sorted(Path(root).rglob(MANIFEST)):
        m = read_manifest(manifest_path.parent)
        if m.get("status") == "finished":
            found[(m["noise"], m["controller"])] = manifest_path.parent
    return found


def first_steps(rows: list[StepMetrics]) -> dict[str, Cell]:
    out = {}
    for m in rows:
        out.setdefault(m.axis, Cell(m.rise_time, m.overshoot, m.settling_time))
    return out


def _label(controller: str, axis: str) -> str:
    return f"{AXIS_LABELS[axis]} {LABELS[controller]}"


def noise_table(cells: dict, noise: str, controllers: list[str]) -> str:
    lines = ["| Controller | " + " | ".join(h for _, h in METRICS) + " |", "|---" * 4 + "|"]
    for axis in AXES:
        for c in controllers:
            cell = cells.get((noise, c, axis))
            if cell is not None:
                lines.append(f"| {_label(c, axis)} | " + " | ".join(
                    fmt(getattr(cell, k)) for k, _ in METRICS) + " |")
    return "\n".join(lines)


def _delta(ours: float, paper: float) -> str:
    if not (np.isfinite(ours) and np.isfinite(paper)):
        return "" if np.isfinite(ours) == np.isfinite(paper) else "differs"
    return f"{ours - paper:+.2f}"


def comparison_table(cells: dict, paper: dict, noise: str, controllers: list[str]) -> str:
    head = "| Controller | " + " | ".join(f"{h} ours | paper | Δ" for _, h in METRICS) + " |"
    lines = [head, "|---" * 10 + "|"]
    for axis in AXES:
        for c in controllers:
            ours = cells.get((noise, c, axis))
            theirs = paper.get((noise, c, axis))
            if ours is None:
                continue
            parts = []
            for key, _ in METRICS:
                o = getattr(ours, key)
                p = getattr(theirs, key) if theirs else math.nan
                parts.append(f"{fmt(o)} | {fmt(p)} | {_delta(o, p)}")
            lines.append(f"| {_label(c, axis)} | " + " | ".join(parts) + " |")
    return "\n".join(lines)


CLAIMED = "backstepping"
CLAIM_METRICS = (("overshoot", "least overshoot"), ("settling_time", "shortest settling time"))
CLAIM_RULE = (
    "Checked per (noise color, axis) cell on the first step of each axis, for each metric "
    "on its own. It holds in a cell when backstepping's value exists and is strictly "
    "smaller than every other controller's; a tie does not count for backstepping. A "
    "controller with no value (it never settled; for overshoot, it never reached 90 % "
    "of its step, so its 0 % overshoot is no achievement) cannot win and counts as worse. "
    "Every cell where backstepping and another controller ran is in the count, so both "
    "metrics have the same denominator. `none` is not a noise type and is left out.")


def _claim_value(cell: Cell | None, key: str) -> float:
    """The metric as the claim compares it: nan when there is none, or when it does not count."""
    if cell is None:
        return math.nan
    if key == "overshoot" and not math.isfinite(cell.rise_time):
        return math.nan  # never rose: no overshoot to be proud of
    return getattr(cell, key)


def winners(cells: dict, noise: str, axis: str, key: str, controllers: list[str]) -> list[str]:
    """Controllers with the smallest metric; no value, or an overshoot that never rose, loses."""
    values = {c: _claim_value(cells.get((noise, c, axis)), key) for c in controllers}
    finite = {c: v for c, v in values.items() if math.isfinite(v)}
    if not finite:
        return []
    best = min(finite.values())
    return [c for c, v in finite.items() if v == best]


def claim_cell(cells: dict, noise: str, axis: str, key: str, controllers: list[str]
               ) -> str | None:
    """'' where the claim holds, why not where it fails, None where it cannot be checked."""
    others = [c for c in controllers if c != CLAIMED and (noise, c, axis) in cells]
    if (noise, CLAIMED, axis) not in cells or not others:
        return None
    ours = _claim_value(cells[(noise, CLAIMED, axis)], key)
    if not math.isfinite(ours):
        return f"{axis}: backstepping has none"
    for c in others:
        theirs = _claim_value(cells[(noise, c, axis)], key)
        if math.isfinite(theirs) and theirs < ours:
            return f"{axis}: {c} {fmt(theirs)} < {fmt(ours)}"
        if theirs == ours:
            return f"{axis}: tie with {c} ({fmt(ours)})"
    return ""


def claim_check(cells: dict, noises: list[str], controllers: list[str]) -> list[str]:
    """Backstepping's least overshoot and shortest settling time: a verdict per color and metric."""
    if CLAIMED not in controllers or len(controllers) < 2:
        return ["- needs backstepping and at least one other controller in the campaign"]
    colors = [n for n in noises if n != "none"]
    if not colors:
        return ["- needs a noise color (the claim is about noise types; `none` is not one)"]
    lines = [CLAIM_RULE, "", "| noise | " + " | ".join(name for _, name in CLAIM_METRICS) + " |",
             "|---" * (1 + len(CLAIM_METRICS)) + "|"]
    held = {key: 0 for key, _ in CLAIM_METRICS}
    total = {key: 0 for key, _ in CLAIM_METRICS}
    for noise in colors:
        verdicts = []
        for key, _ in CLAIM_METRICS:
            results = [r for r in (claim_cell(cells, noise, axis, key, controllers)
                                   for axis in AXES) if r is not None]
            fails = [r for r in results if r]
            held[key] += len(results) - len(fails)
            total[key] += len(results)
            verdict = f"{len(results) - len(fails)} of {len(results)}"
            verdicts.append(verdict + (f" (fails: {'; '.join(fails)})" if fails else ""))
        lines.append(f"| {noise} | " + " | ".join(verdicts) + " |")
    lines.append("")
    lines += [f"- {name}: holds in {held[key]} of {total[key]} cells" for key, name in CLAIM_METRICS]
    return lines


def write_csv(path: Path, cells: dict, paper: dict, noise: str, controllers: list[str]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["noise", "controller", "axis", "rise_time_s", "overshoot_pct",
                    "settling_time_s", "paper_rise_time_s", "paper_overshoot_pct",
                    "paper_settling_time_s"])
        for axis in AXES:
            for c in controllers:
                ours = cells.get((noise, c, axis))
                if ours is None:
                    continue
                theirs = paper.get((noise, c, axis), Cell(math.nan, math.nan, math.nan))
                w.writerow([noise, c, axis] + [
                    "" if not np.isfinite(v) else f"{v:.6g}"
                    for v in (ours.rise_time, ours.overshoot, ours.settling_time,
                              theirs.rise_time, theirs.overshoot, theirs.settling_time)])


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def figure(path: Path, runs: dict[str, RunData], noise: str) -> None:
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for ax, axis, tag in zip(axes.flat, AXES, "abcd"):
        reference_drawn = False
        for controller, run in runs.items():
            y, ref = run.axis(axis)
            if not reference_drawn:
                ax.plot(run.t, ref, "k--", lw=1, label="reference")
                reference_drawn = True
            ax.plot(run.t, y, lw=1.2, label=LABELS[controller])
        ax.set_title(f"({tag}) {AXIS_LABELS[axis].lower()} under {noise} noise")
        ax.set_ylabel("m" if axis == "altitude" else "rad")
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    axes[0, 0].legend(loc="lower right", fontsize=8)
    # Fixed margins: tight_layout measured every label and cost half of the figure's time.
    fig.subplots_adjust(left=0.07, right=0.985, bottom=0.075, top=0.955, wspace=0.2, hspace=0.2)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _noise_figure_and_cells(job: tuple[str, dict[str, Path], Path, float]
                            ) -> dict[tuple[str, str, str], Cell]:
    """Load one noise's runs, draw its figure, return its first-step cells."""
    noise, run_dirs, out, band = job
    runs = {controller: load_run(run_dir) for controller, run_dir in run_dirs.items()}
    figure(out / f"{noise}.png", runs, noise)
    return {(noise, controller, axis): cell for controller, run in runs.items()
            for axis, cell in first_steps(run_metrics(run, band=band)).items()}


def _map(function: Callable, jobs: list) -> list:
    """function over jobs, on every core when this process may fork (the report is CPU-bound)."""
    workers = min(len(jobs), os.cpu_count() or 1)
    if workers < 2 or not fork_is_safe():
        return [function(job) for job in jobs]
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:
        return list(pool.map(function, jobs))


def build_report(root: Path, out: Path | None = None, band: float = DEFAULT_BAND) -> Path:
    """Write the report folder for the finished runs below root; returns report.md."""
    root = Path(root)
    out = Path(out) if out else root / "report"
    out.mkdir(parents=True, exist_ok=True)
    found = find_runs(root)
    if not found:
        raise FileNotFoundError(f"no finished runs below {root}")
    paper = paper_values()
    noises = [n for n in NOISES if any(k[0] == n for k in found)] + sorted(
        {k[0] for k in found} - set(NOISES))
    controllers = [c for c in CONTROLLERS if any(k[1] == c for k in found)]
    cells: dict[tuple[str, str, str], Cell] = {}
    jobs = [(noise, {c: found[(noise, c)] for c in controllers if (noise, c) in found}, out,
             band) for noise in noises]
    _pyplot()  # imported once, before the figures are drawn in forked workers
    for noise_cells in _map(_noise_figure_and_cells, jobs):
        cells.update(noise_cells)

    sections = []
    for noise in noises:
        write_csv(out / f"{noise}.csv", cells, paper, noise, controllers)
        table = noise_table(cells, noise, controllers)
        (out / f"{noise}.md").write_text(table + "\n")
        number = PAPER_TABLE_NUMBER.get(noise)
        side = (comparison_table(cells, paper, noise, controllers) if number else
                "(no table in the paper for this noise)")
        best = []
        for key, name in METRICS:
            picks = ", ".join(
                f"{axis}: {'/'.join(LABELS[c] for c in winners(cells, noise, axis, key, controllers)) or '–'}"
                for axis in AXES)
            best.append(f"- {name}: {picks}")
        sections.append("\n".join([
            f"## {noise} noise", "", f"![{noise}]({noise}.png)", "",
            f"Our numbers ([{noise}.md]({noise}.md), [{noise}.csv]({noise}.csv)):", "", table, "",
            f"Side by side with the paper's Table {number}:" if number else "", "", side, "",
            "Smallest value per axis (ours):", *best, ""]))
    manifests = [read_manifest(d) for d in found.values()]
    seeds = sorted({m.get("seed") for m in manifests})
    commits = sorted({m.get("git_commit", "unknown") for m in manifests})
    text = "\n".join([
        "# quadsil campaign report", "",
        f"Runs: {len(found)} finished below `{root}`; seeds {seeds}; code {', '.join(commits)}.",
        f"Metrics of the first step of each axis, stepinfo semantics; settling band "
        f"±{band * 100:g} % of the step (the paper uses 2 % in Sections 5.1-5.3 and 5 % in "
        "5.4-5.5). '–' means the metric does not exist (never reached 90 %, never settled).",
        "The paper's values are its published Tables 5-9, shown for comparison only.", "",
        "## The paper's claim, checked on our numbers", "",
        "\"backstepping has the least overshoot and the shortest settling time under all "
        "noise types\":", "", *claim_check(cells, noises, controllers), "",
        "The same check on the paper's own tables:", "",
        *claim_check({k: v for k, v in paper.items() if k[0] in noises}, noises,
                     controllers), "",
        *sections])
    (out / "report.md").write_text(text + "\n")
    return out / "report.md"
