"""Campaign report from run folders alone: tables, paper comparison, claim check, figures.

Everything is recomputed from the bags, so `python -m run_analysis report DIR`
regenerates the report of old runs at any time. The paper's published values
(Tables 5-9, transcribed from the paper into paper_tables.csv beside this file) are
shown next to ours and never feed into our numbers.

A report covers runs of one set-up. Runs may differ in their noise color, their
controller, their seed and their noise level (ours or the paper's as printed, each its
own section); any other parameter that differs between them stops the report, naming it.
"""

from __future__ import annotations

import csv
import functools
import re
import math
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable


from run_analysis import figures
from run_analysis.figure_style import CONTROLLER_LABELS
from run_analysis.runs import OURS, FoundRun, check_one_setup, find_runs
from quad_contract.references import (CHIRP, FILE, MULTISINE, REFERENCE_PARAMS,
                                      REFERENCE_SHAPE, SINE, STAIRCASE, STEPS)
from quad_contract.runfolder import DISTURBANCES, engine_of
from run_analysis.claim import Cell, Cells, claim_check, samples, winners
from run_analysis.metrics import (AXES, AXIS_UNITS, DEFAULT_BAND, DEFAULT_HOLD, StepMetrics, fmt,
                                  run_metrics, run_window, window_text)
from run_analysis.html_report import write_html
from run_analysis.reader import load_run
from run_analysis.summary import ENGINE_NOTES, LOWER_BOUNDS, interval_text, one_engine, summarize
from quad_contract.paper import PAPER_LAWS, PAPER_NOISES
from quad_contract.threads import fork_is_safe

PAPER_TABLES = Path(__file__).with_name("paper_tables.csv")
PROSE = Path(__file__).with_name("report_prose.md")
AXIS_LABELS = {"roll": "Roll angle", "pitch": "Pitch angle", "yaw": "Yaw angle",
               "altitude": "Altitude"}
METRICS = (("rise_time", "Rise time (s)"), ("overshoot", "Overshoot (%)"),
           ("settling_time", "Settling time (s)"))
PAPER_TABLE_NUMBER = {"white": 5, "pink": 6, "brown": 7, "blue": 8, "purple": 9}
# The band each table was measured at: 2 % in Sections 5.1-5.3, 5 % in 5.4-5.5 (the
# paper's text under Tables 5, 7, 8 and 9 says so).
PAPER_BAND = {"white": 0.02, "pink": 0.02, "brown": 0.02, "blue": 0.05, "purple": 0.05}
PAPER_POWER = 0.01  # "0.01 power", on every channel of the controller output
LEVELS = {OURS: "Our noise levels (docs/noise.md)",
          "as_printed": "The paper's noise as printed: power 0.01 on every channel"}


@functools.cache
def _prose() -> dict[str, str]:
    """The pieces of report_prose.md by marker, each joined into one line."""
    pieces: dict[str, list[str]] = {}
    name = None
    for line in PROSE.read_text().splitlines():
        marker = re.fullmatch(r"<!-- (\w+) -->", line.strip())
        if marker:
            name = marker.group(1)
            pieces[name] = []
        elif name and line.strip():
            pieces[name].append(line.strip())
    return {key: " ".join(lines) for key, lines in pieces.items()}


def say(piece: str, **values: Any) -> str:
    """A piece of the report's fixed prose (report_prose.md), filled in.

    Parameters
    ----------
    piece : str
        The piece's marker in report_prose.md.
    **values : Any
        What its {name} fields stand for.

    Returns
    -------
    str
        One line of Markdown.
    """
    return _prose()[piece].format(**values)


def _paper_values() -> dict[tuple[str, str, str], Cell]:
    out = {}
    with open(PAPER_TABLES, newline="") as f:
        for row in csv.DictReader(f):
            num = [float(row[k]) if row[k] else math.nan
                   for k in ("rise_time_s", "overshoot_pct", "settling_time_s")]
            out[(row["noise"], row["controller"], row["axis"])] = Cell(*num)
    return out


def first_steps(rows: list[StepMetrics], seed: int | None = None) -> dict[str, Cell]:
    """Each axis's first step, as the paper's tables take it.

    Parameters
    ----------
    rows : list of StepMetrics
        A run's metrics (run_metrics), in step order.
    seed : int, optional
        The run's seed, which pairs it with other laws' runs of that seed.

    Returns
    -------
    dict of str to Cell
        axis -> rise time (s), overshoot (%), settling time (s) of its first step.
    """
    out = {}
    for m in rows:
        out.setdefault(m.axis, Cell(m.rise_time, m.overshoot, m.settling_time, seed))
    return out


def _file_stem(noise: str, level: str) -> str:
    """A noise's files in the report: brown.png for our level, brown_as_printed.png else."""
    return noise if level == OURS else f"{noise}_{level}"


def label(controller: str) -> str:
    """How the report names a controller.

    Parameters
    ----------
    controller : str
        A scenario's name, a plug-in law or ``external``.

    Returns
    -------
    str
        The paper's name (``PID``, ``Lyapunov``, ``Backstepping``), else the name itself.
    """
    return CONTROLLER_LABELS.get(controller, controller)  # a plug-in law or external: its own


def _row_label(controller: str, axis: str, note: str = "") -> str:
    return f"{AXIS_LABELS[axis]} {label(controller)}" + (f" ({note})" if note else "")


def _cell_text(cell: Cell | list[Cell] | None, key: str) -> str:
    """One seed: the value. Several: mean ± 95 % CI (n seeds where the metric exists)."""
    values = [getattr(c, key) for c in samples(cell)]
    if len(values) == 1:
        return fmt(values[0])
    s = summarize(values)
    return interval_text(s, lower_bound=LOWER_BOUNDS.get(key), of=len(values))


def _noise_table(cells: Cells, noise: str, controllers: list[str],
                notes: dict[tuple[str, str], str] | None = None) -> str:
    lines = ["| Controller | " + " | ".join(h for _, h in METRICS) + " |", "|---" * 4 + "|"]
    for axis in AXES:
        for c in controllers:
            cell = cells.get((noise, c, axis))
            if cell is not None:
                note = (notes or {}).get((noise, c), "")
                lines.append(f"| {_row_label(c, axis, note)} | " + " | ".join(
                    _cell_text(cell, k) for k, _ in METRICS) + " |")
    return "\n".join(lines)


def _mean(cell: Cell | list[Cell] | None, key: str) -> float:
    return summarize([getattr(c, key) for c in samples(cell)])["mean"]


def _delta(ours: float, paper: float) -> str:
    if not (math.isfinite(ours) and math.isfinite(paper)):
        return "" if math.isfinite(ours) == math.isfinite(paper) else "differs"
    return f"{ours - paper:+.2f}"


def _comparison_table(cells: Cells, paper: dict, noise: str, controllers: list[str],
                     notes: dict[tuple[str, str], str] | None = None) -> str:
    head = "| Controller | " + " | ".join(f"{h} ours | paper | Δ" for _, h in METRICS) + " |"
    lines = [head, "|---" * 10 + "|"]
    for axis in AXES:
        for c in controllers:
            ours = cells.get((noise, c, axis))
            if ours is None:
                continue
            theirs = paper.get((noise, c, axis))
            parts = []
            for key, _ in METRICS:
                o = _mean(ours, key)
                p = getattr(theirs, key) if theirs else math.nan
                parts.append(f"{_cell_text(ours, key)} | {fmt(p)} | {_delta(o, p)}")
            note = (notes or {}).get((noise, c), "")
            lines.append(f"| {_row_label(c, axis, note)} | " + " | ".join(parts) + " |")
    return "\n".join(lines)


def _write_csv(path: Path, cells: Cells, at_paper_band: Cells, paper: dict, noise: str,
              controllers: list[str]) -> None:
    """Means over the seeds (one seed: its values), at the report's and the paper's band."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["noise", "controller", "axis", "seeds", "rise_time_s", "overshoot_pct",
                    "settling_time_s", "settling_time_at_paper_band_s", "paper_rise_time_s",
                    "paper_overshoot_pct", "paper_settling_time_s"])
        for axis in AXES:
            for c in controllers:
                ours = cells.get((noise, c, axis))
                if ours is None:
                    continue
                theirs = paper.get((noise, c, axis), Cell(math.nan, math.nan, math.nan))
                values = [_mean(ours, k) for k, _ in METRICS] + [
                    _mean(at_paper_band.get((noise, c, axis)), "settling_time"),
                    theirs.rise_time, theirs.overshoot, theirs.settling_time]
                w.writerow([noise, c, axis, len(samples(ours))] + [
                    f"{v:.6g}" if math.isfinite(v) else "" for v in values])


@dataclass(frozen=True)
class NoiseJob:
    """One (level, noise): its runs by controller (seed order), where to draw, at which bands."""

    level: str
    noise: str
    runs: dict[str, list[FoundRun]]
    out: Path
    band: float
    window: float | None = None   # s each step is scored over; each run's own if None


def caption(runs: list[FoundRun], noise: str, level: str, band: float) -> str:
    """The caption under a noise's figure.

    Parameters
    ----------
    runs : list of FoundRun
        The runs drawn (their seeds are named).
    noise, level : str
        The noise color and level.
    band : float
        The settling band, a fraction of the step.

    Returns
    -------
    str
        Noise power and hold, level, seeds, band, clock and code commit.
    """
    run = runs[0]
    power = run.setup.get("noise_injector:power")
    ts = run.setup.get("noise_injector:sample_time")
    noise_text = ("no noise" if noise == "none" else
                  f"{noise} noise, power P = {power} on U1..U4 (N² s, (N m)² s), held "
                  f"Ts = {ts} s")
    level_text = LEVELS.get(level, level)
    seeds = sorted({r.seed for r in runs})
    seed_text = (f"seed {seeds[0]}" if len(seeds) == 1 else
                 f"seeds {', '.join(map(str, seeds))}: each faint, their range shaded, their "
                 f"mean bold (the tables average each seed's metrics, which is not the "
                 f"metrics of this mean curve: a mean of responses peaks lower than its "
                 f"seeds do)")
    return (f"{noise_text}; {level_text[0].lower() + level_text[1:]}; {seed_text}; settling band "
            f"±{band * 100:g} % of the step; {run.manifest.get('clock_mode', 'lockstep')}, "
            f"code {str(run.manifest.get('git_commit', 'unknown'))[:12]}.")


NONE = Cell(math.nan, math.nan, math.nan)


def _draw_and_measure(job: NoiseJob) -> tuple[Cells, Cells, dict[tuple[str, str], str]]:
    """Draw one (level, noise)'s figure (each controller's first seed); return its cells at
    the report's band and at the paper's band for that table, and a note per controller
    whose runs diverged (their metrics do not exist)."""
    at_band: Cells = {}
    at_paper: Cells = {}
    notes = {}
    paper_band = PAPER_BAND.get(job.noise, job.band)
    shown = {}  # label -> every seed's RunData: the figure draws each, and their mean
    for controller, runs in job.runs.items():
        diverged = [r for r in runs if r.diverged]
        name = label(controller) + ("" if not diverged else " (diverged)" if len(runs) == 1
                                    else f" ({len(diverged)} of {len(runs)} seeds diverged)")
        for run in runs:
            data = load_run(run.run_dir)
            shown.setdefault(name, []).append(data)
            for cells, band in ((at_band, job.band), (at_paper, paper_band)):
                seed = run.manifest.get("seed")
                firsts = {} if run.diverged else first_steps(run_metrics(data, band=band,
                                                                           window=job.window), seed)
                for axis in AXES:
                    cells.setdefault((job.noise, controller, axis), []).append(
                        firsts.get(axis, replace(NONE, seed=seed)))
        if diverged:
            notes[(job.noise, controller)] = (
                f"diverged at t = {diverged[0].manifest.get('ended_at_s', math.nan):.2f} s"
                if len(runs) == 1 else f"diverged in {len(diverged)} of {len(runs)} seeds")
    every = [run for runs in job.runs.values() for run in runs]
    figures.tracking_figure(job.out / _file_stem(job.noise, job.level), shown, job.band,
                            caption(every, job.noise, job.level, job.band))
    return at_band, at_paper, notes


def _map(function: Callable, jobs: list) -> list:
    """function over jobs, on every core when this process may fork (the report is CPU-bound)."""
    workers = min(len(jobs), os.cpu_count() or 1)
    if workers < 2 or not fork_is_safe():
        return [function(job) for job in jobs]
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:
        return list(pool.map(function, jobs))


def _ordered(names: set[str], known: tuple[str, ...]) -> list[str]:
    """The paper's names in its order, then any others (plug-in laws, none) sorted."""
    return [n for n in known if n in names] + sorted(names - set(known))


def disclosures(runs: list[FoundRun], level: str, band: float) -> list[str]:
    """Where this set-up differs from the paper's, from the runs' own parameters.

    Parameters
    ----------
    runs : list of FoundRun
        The runs of one noise level.
    level : str
        The level (``ours`` or ``as_printed``).
    band : float
        The report's settling band, a fraction of the step.

    Returns
    -------
    list of str
        Markdown lines: the noise level, the steps, the band, the PID altitude gains, the
        duration and clock, and any flight stack's rows.
    """
    setup = runs[0].setup
    noisy = [r for r in runs if r.key[1] != "none"]
    power = noisy[0].setup.get("noise_injector:power") if noisy else None
    lines = [say("differs"), ""]
    if power:
        torque = max(power[1:])
        ratio = PAPER_POWER / torque if torque else math.inf
        lines.append(say("noise_as_paper", power=power) if all(p == PAPER_POWER for p in power)
                     else say("noise_ours", power=power, ratio=f"{ratio:,.0f}"))
    lines += [_references_line(runs[0]), _disturbances_line(runs[0]),
              say("band", band=f"{band * 100:g}"),
              say("pid_altitude"),
              say("duration", duration=setup.get("/**:duration"),
                  period=setup.get("/**:control_period"), clock=setup.get("/**:clock_mode"))]
    return lines + flight_stack_disclosures(runs) + [""]


def flight_stack_disclosures(runs: list[FoundRun]) -> list[str]:
    """What a flight stack's rows are, from the manifests.

    Parameters
    ----------
    runs : list of FoundRun
        The report's runs.

    Returns
    -------
    list of str
        Markdown lines: a firmware, who closed each loop and whether its runs were in
        lockstep, or a PX4 offboard node and its mode; empty without a flight stack.
    """
    out = []
    for controller in sorted({r.key[2] for r in runs if r.manifest.get("flight_stack")}):
        stack = next(r.manifest["flight_stack"] for r in runs if r.key[2] == controller)
        if "offboard_node" in stack:
            out.append(say("px4", label=label(controller), node=stack["offboard_node"],
                           mode=stack.get("offboard_mode")))
            continue
        loops = "; ".join(f"{axis}: {how}" for axis, how in stack.get("axis_loops", {}).items())
        clocks = {r.manifest["flight_stack"].get("clock", "wallclock") for r in runs
                  if r.key[2] == controller}
        clock = say("firmware_lockstep" if clocks == {"lockstep"} else "firmware_wallclock")
        out.append(say("firmware", label=label(controller), loops=loops, clock=" " + clock))
    return out


def _references_line(run: FoundRun) -> str:
    """The set-up's line on the references: the paper's steps, or what replaced them."""
    setup = run.setup
    shape = run.manifest.get(REFERENCE_SHAPE, STEPS)
    if shape == STEPS:
        steps = ", ".join(
            f"{axis} {_step(setup.get(f'quad_plant:reference_{axis}'))} {AXIS_UNITS[axis]}"
            for axis in AXES)
        return say("steps", times=setup.get("quad_plant:reference_times"), steps=steps)
    defaults = {p.name: p.default for p in REFERENCE_PARAMS}

    def value(name: str) -> Any:
        return setup.get(f"quad_plant:{name}", defaults[name])
    detail = {
        SINE: lambda: f"{value('reference_frequency'):g} Hz",
        CHIRP: lambda: "{0:g} to {1:g} Hz over ".format(*value("reference_chirp_frequencies"))
        + f"{value('reference_chirp_time'):g} s",
        MULTISINE: lambda: "harmonics of 1/{0:g} s within ".format(value("reference_multisine_period"))
        + "{0:g} to {1:g} Hz".format(*value("reference_multisine_band")),
        STAIRCASE: lambda: f"{value('reference_stair_count')} stair(s) every "
                           f"{value('reference_stair_period'):g} s",
        FILE: lambda: f"the trajectory in {value('reference_file')}"}[shape]()
    if shape != FILE:
        detail += (f" from t = {value('reference_start'):g} s, amplitude "
                   f"{value('reference_amplitude')} about {value('reference_offset')} "
                   f"(roll, pitch, yaw rad; altitude m)")
    return say("references_stairs" if shape == STAIRCASE else "references", shape=shape,
               detail=detail)


def _disturbances_line(run: FoundRun) -> str:
    """The set-up's line on the disturbances the plant applied (the manifest's)."""
    settings = run.manifest.get(DISTURBANCES) or {}
    if not settings:
        return say("no_disturbances")
    what = "; ".join(f"{name} {value}" for name, value in settings.items())
    return say("disturbances", what=what)


def _step(values: list | None) -> str:
    return "?" if not values else " → ".join(f"{v:g}" for v in values)


def _level_section(level: str, runs: list[FoundRun], at_band: Cells, at_paper: Cells,
                  notes: dict[tuple[str, str], str], out: Path, band: float, paper: dict
                  ) -> list[str]:
    noises = _ordered({r.key[1] for r in runs}, PAPER_NOISES)
    controllers = _ordered({r.key[2] for r in runs}, PAPER_LAWS)
    seeds = sorted({r.seed for r in runs})
    lines = [f"## {LEVELS.get(level, level)}", "",
             f"{len(runs)} runs; seeds {seeds}; controllers "
             f"{', '.join(label(c) for c in controllers)}.", "", *disclosures(runs, level, band),
             "### The paper's claim, checked on our numbers", "", say("claim"), "",
             *claim_check(at_paper, noises, controllers), ""]
    if level == OURS:
        lines += ["The same check on the paper's own tables:", "",
                  *claim_check({k: v for k, v in paper.items() if k[0] in noises}, noises,
                               controllers, with_rule=False), ""]
    for noise in noises:
        name = _file_stem(noise, level)
        _write_csv(out / f"{name}.csv", at_band, at_paper, paper, noise, controllers)
        table = _noise_table(at_band, noise, controllers, notes)
        (out / f"{name}.md").write_text(table + "\n")
        number = PAPER_TABLE_NUMBER.get(noise)
        best = [f"- {title}: " + ", ".join(
            f"{axis}: {'/'.join(label(c) for c in winners(at_band, noise, axis, key, controllers)) or '–'}"
            for axis in AXES) for key, title in METRICS]
        lines += [f"### {noise} noise", "", f"![{noise}]({name}.png) ([SVG]({name}.svg))", "",
                  f"Ours, settling band ±{band * 100:g} % ([{name}.md]({name}.md), "
                  f"[{name}.csv]({name}.csv)):", "", table, ""]
        if number:
            lines += [f"Side by side with the paper's Table {number}, at its settling band "
                      f"±{PAPER_BAND[noise] * 100:g} %:", "",
                      _comparison_table(at_paper, paper, noise, controllers, notes), ""]
        else:
            lines += ["(no table in the paper for this noise)", ""]
        lines += [f"Smallest value per axis (ours, ±{band * 100:g} %):", *best, ""]
    return lines


def build_report(root: Path, out: Path | None = None, band: float = DEFAULT_BAND,
                 window: float | None = None) -> Path:
    """Write the report folder for the finished runs below a folder.

    Parameters
    ----------
    root : path
        Searched for runs at any depth (``find_runs``).
    out : path, optional
        The report folder (default ROOT/report).
    band : float, optional
        The settling band, a fraction of the step (0.02); the side-by-side tables use the
        paper's own band per table.
    window : float, optional
        s each step is scored over; each run's own (its scenario's) by default.

    Returns
    -------
    Path
        OUT/report.md; beside it report.html (the same in one file, its figures
        embedded), and a table, a CSV and a figure per noise color.

    Raises
    ------
    FileNotFoundError
        No finished or diverged run below root.
    ValueError
        Runs of two engines, or of more than one set-up (one line, naming the parameters).
    """
    root = Path(root)
    out = Path(out) if out else root / "report"
    runs, skipped = find_runs(root)
    if not runs:
        raise FileNotFoundError(f"no finished or diverged runs below {root}")
    engine = one_engine((engine_of(r.manifest) for r in runs), root)
    check_one_setup(runs, root)
    out.mkdir(parents=True, exist_ok=True)
    paper = _paper_values()
    levels = _ordered({r.key[0] for r in runs}, tuple(LEVELS))
    jobs = []
    for level in levels:
        for noise in sorted({r.key[1] for r in runs if r.key[0] == level}):
            here = [r for r in runs if r.key[:2] == (level, noise)]
            by_controller = {c: [r for r in here if r.key[2] == c]
                             for c in _ordered({r.key[2] for r in here}, PAPER_LAWS)}
            jobs.append(NoiseJob(level, noise, by_controller, out, band, window))
    figures.pyplot()  # imported once, before the figures are drawn in forked workers
    at_band: dict[str, Cells] = {level: {} for level in levels}
    at_paper: dict[str, Cells] = {level: {} for level in levels}
    notes: dict[str, dict[tuple[str, str], str]] = {level: {} for level in levels}
    for job, (cells, paper_cells, job_notes) in zip(jobs, _map(_draw_and_measure, jobs)):
        at_band[job.level].update(cells)
        at_paper[job.level].update(paper_cells)
        notes[job.level].update(job_notes)
    commits = sorted({str(r.manifest.get("git_commit", "unknown")) for r in runs})
    not_finished = ", ".join(f"{n} {status}" for status, n in
                             sorted(skipped.items(), key=lambda item: str(item[0])))
    left_out = f"; left out: {not_finished}" if skipped else ""
    text = ["# quadsil campaign report", "",
            say("header_runs", count=len(runs), root=root, diverged=sum(r.diverged for r in runs),
                left_out=left_out, commits=", ".join(commits)), ENGINE_NOTES[engine],
            say("header_metrics", hold=f"{DEFAULT_HOLD:g}", window=window_text(
                {window} if window is not None else {run_window(r) for r in runs})),
            say("header_paper"), ""]
    if OURS in levels and "as_printed" not in levels:
        text += [say("header_no_as_printed"), ""]
    for level in levels:
        text += _level_section(level, [r for r in runs if r.key[0] == level], at_band[level],
                              at_paper[level], notes[level], out, band, paper)
    (out / "report.md").write_text("\n".join(text) + "\n")
    write_html(out / "report.md")   # the same, one file with its figures, to send
    return out / "report.md"
