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
import json
import math
import multiprocessing
import os
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import yaml

from run_analysis import figures
from quad_contract.runfolder import MANIFEST, engine_of, read_manifest
from run_analysis.claim import Cell, Cells, claim_check, samples, winners
from run_analysis.metrics import (AXES, AXIS_UNITS, DEFAULT_BAND, DEFAULT_HOLD, StepMetrics, fmt,
                                  run_metrics)
from run_analysis.reader import load_run
from run_analysis.summary import ENGINE_NOTES, interval_text, one_engine, summarize
from quad_contract import topics
from quad_contract.paper import PAPER_LAWS, PAPER_NOISES
from quad_contract.threads import fork_is_safe

PAPER_TABLES = Path(__file__).with_name("paper_tables.csv")
LABELS = {"pid": "PID", "lyapunov": "Lyapunov-based", "backstepping": "backstepping",
          "betaflight": "Betaflight 4.6"}
AXIS_LABELS = {"roll": "Roll angle", "pitch": "Pitch angle", "yaw": "Yaw angle",
               "altitude": "Altitude"}
METRICS = (("rise_time", "Rise time (s)"), ("overshoot", "Overshoot (%)"),
           ("settling_time", "Settling time (s)"))
PAPER_TABLE_NUMBER = {"white": 5, "pink": 6, "brown": 7, "blue": 8, "purple": 9}
# The band each table was measured at: 2 % in Sections 5.1-5.3, 5 % in 5.4-5.5 (the
# paper's text under Tables 5, 7, 8 and 9 says so).
PAPER_BAND = {"white": 0.02, "pink": 0.02, "brown": 0.02, "blue": 0.05, "purple": 0.05}
PAPER_POWER = 0.01  # "0.01 power", on every channel of the controller output
OURS = topics.OUR_NOISE_LEVEL
LEVELS = {OURS: "Our noise levels (docs/noise.md)",
          "as_printed": "The paper's noise as printed: power 0.01 on every channel"}
# Parameters the orchestrator sets per run (where the run's files go), not its set-up.
RUN_BOOKKEEPING = {f"{topics.CONTROLLER_NODE}:{stack.run_dir_param}"
                   for stack in topics.FLIGHT_STACKS.values()}
# Parameters that may differ between the runs of one report, and why.
VARYING = {"noise_injector:seed", "noise_injector:color"}


def _paper_values() -> dict[tuple[str, str, str], Cell]:
    out = {}
    with open(PAPER_TABLES, newline="") as f:
        for row in csv.DictReader(f):
            num = [float(row[k]) if row[k] else math.nan
                   for k in ("rise_time_s", "overshoot_pct", "settling_time_s")]
            out[(row["noise"], row["controller"], row["axis"])] = Cell(*num)
    return out


@dataclass(frozen=True)
class FoundRun:
    """A finished or diverged run the report covers, with its parameters (setup_of)."""

    run_dir: Path
    manifest: dict[str, Any]
    setup: dict[str, Any]

    @property
    def key(self) -> tuple[str, str, str]:
        """(noise level, noise, controller)."""
        m = self.manifest
        return str((m.get("tags") or {}).get(topics.NOISE_LEVEL_TAG, OURS)), m["noise"], m["controller"]

    @property
    def seed(self) -> int:
        """The run's noise seed (its manifest's)."""
        return self.manifest.get("seed")

    @property
    def diverged(self) -> bool:
        """Whether the plant ended the run diverged (a result: its metrics do not exist)."""
        return self.manifest.get("status") == "diverged"


REPORTED = ("finished", "diverged")  # a diverged run is a result: its metrics do not exist


def find_runs(root: Path) -> tuple[list[FoundRun], Counter]:
    """The runs a report is made of.

    Parameters
    ----------
    root : path
        Searched for run folders (their manifest.json) at any depth.

    Returns
    -------
    runs : list of FoundRun
        The finished and diverged runs, in (level, noise, controller, seed) order; where the
        same run was made twice (every parameter equal), the newest by its start time.
    skipped : collections.Counter
        The others, by status (``unreadable (FOLDER)`` for a manifest that cannot be read).
    """
    newest: dict[tuple, FoundRun] = {}
    skipped: Counter = Counter()
    for manifest_path in Path(root).rglob(MANIFEST):
        try:
            manifest = read_manifest(manifest_path.parent)
            status = manifest.get("status")
            setup = setup_of(manifest_path.parent) if status in REPORTED else {}
            run = FoundRun(manifest_path.parent, manifest, setup)
            key = run.key if status in REPORTED else ()   # KeyError: no noise or controller
        except (OSError, ValueError, yaml.YAMLError, AttributeError, KeyError, TypeError):
            # one unreadable run (a folder for its manifest, a list in it, a manifest of
            # {"status": "finished"} alone) is named, not fatal
            skipped[f"unreadable ({manifest_path.parent})"] += 1
            continue
        if status not in REPORTED:
            skipped[str(status)] += 1
            continue
        # The same run twice (every parameter equal): the newest counts. Runs that differ
        # in anything are all kept, for check_one_setup to name the difference.
        slot = key + (run.seed, json.dumps(run.setup, sort_keys=True))
        if slot not in newest or _started(run) > _started(newest[slot]):
            newest[slot] = run
    return sorted(newest.values(), key=lambda r: (r.key, r.seed)), skipped


def _started(run: FoundRun) -> str:
    return run.manifest.get("started_at", "")  # ISO 8601 in UTC: sorts as it reads


def setup_of(run_dir: Path) -> dict[str, Any]:
    """A run's parameters as NODE:NAME -> value.

    Parameters
    ----------
    run_dir : path
        The run folder; its params.yaml is read.

    Returns
    -------
    dict
        Every node's parameters but the recorder's own bookkeeping (and a flight stack's run
        folder).
    """
    params = yaml.safe_load((Path(run_dir) / "params.yaml").read_text()) or {}
    return {key: value for node, section in params.items() if node != "metrics_recorder"
            for name, value in (section.get("ros__parameters") or {}).items()
            if (key := f"{node}:{name}") not in RUN_BOOKKEEPING}


def setup_differences(runs: list[FoundRun]) -> list[str]:
    """The parameters that differ where they must not, within one report.

    The controller's parameters are compared between runs of the same controller, the
    noise's between runs of the same level that have noise, the rest between all runs.

    Parameters
    ----------
    runs : list of FoundRun
        The report's runs.

    Returns
    -------
    list of str
        ``NODE:NAME (VALUE in RUN, VALUE in RUN)`` for each; empty for one set-up.
    """

    def group(run: FoundRun, key: str) -> tuple:
        level, noise, controller = run.key
        if key.startswith("controller:"):
            return ("controller", controller)
        if key.startswith("noise_injector:"):
            return ("noise", level, noise == "none")
        return ("all",)

    seen: dict[tuple, tuple[Any, Path]] = {}
    found: dict[str, str] = {}
    for run in runs:
        for key, value in run.setup.items():
            if key in VARYING or key in found:
                continue
            slot = (key, *group(run, key))
            first = seen.setdefault(slot, (value, run.run_dir))
            if first[0] != value:
                found[key] = (f"{key} ({first[0]!r} in {first[1].name}, {value!r} in "
                              f"{run.run_dir.name})")
    return list(found.values())


def check_one_setup(runs: list[FoundRun], root: Path) -> None:
    """Refuse runs of more than one set-up.

    Parameters
    ----------
    runs : list of FoundRun
        The report's runs.
    root : path
        Their folder, for the message.

    Raises
    ------
    ValueError
        One line naming up to four differing parameters, with two of their values.
    """
    differences = setup_differences(runs)
    if differences:
        raise ValueError(
            f"the runs below {root} are not of one set-up; they differ in "
            + "; ".join(differences[:4]) + (f" and {len(differences) - 4} more"
                                             if len(differences) > 4 else "")
            + ". Report each set-up from a folder of its own (for a run_campaign.py folder: "
            "python -m run_analysis statistics FOLDER)")


def first_steps(rows: list[StepMetrics]) -> dict[str, Cell]:
    """Each axis's first step, as the paper's tables take it.

    Parameters
    ----------
    rows : list of StepMetrics
        A run's metrics (run_metrics), in step order.

    Returns
    -------
    dict of str to Cell
        axis -> rise time (s), overshoot (%), settling time (s) of its first step.
    """
    out = {}
    for m in rows:
        out.setdefault(m.axis, Cell(m.rise_time, m.overshoot, m.settling_time))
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
    return LABELS.get(controller, controller)  # a plug-in law or external: its own name


def _row_label(controller: str, axis: str, note: str = "") -> str:
    return f"{AXIS_LABELS[axis]} {label(controller)}" + (f" ({note})" if note else "")


def _cell_text(cell: Cell | list[Cell] | None, key: str) -> str:
    """One seed: the value. Several: mean ± 95 % CI (n seeds where the metric exists)."""
    values = [getattr(c, key) for c in samples(cell)]
    if len(values) == 1:
        return fmt(values[0])
    s = summarize(values)
    return interval_text(s, bounded_below=key == "overshoot")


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
                 f"seeds {', '.join(map(str, seeds))}: each faint, their mean bold")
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
                firsts = {} if run.diverged else first_steps(run_metrics(data, band=band))
                for axis in AXES:
                    cells.setdefault((job.noise, controller, axis), []).append(
                        firsts.get(axis, NONE))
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
    lines = ["Where this set-up differs from the paper's:", ""]
    if power:
        torque = max(power[1:])
        ratio = PAPER_POWER / torque if torque else math.inf
        lines.append(
            f"- **Noise level:** P = {power} on U1..U4. The paper adds 0.01 on every channel; "
            + ("that is what these runs use." if all(p == PAPER_POWER for p in power) else
               f"our torque noise has {ratio:,.0f} times less power, because at 0.01 the "
               "torque noise (RMS 0.32 N m) is twice the 0.15 N m the actuators can give "
               "and every controller would sit in saturation (docs/noise.md)."))
    times = setup.get("quad_plant:reference_times")
    steps = ", ".join(
        f"{axis} {_step(setup.get(f'quad_plant:reference_{axis}'))} {AXIS_UNITS[axis]}"
        for axis in AXES)
    lines += [
        f"- **Steps:** at t = {times} s: {steps}, from rest. The paper does not print its "
        "step sizes; rise and settling times of a saturating loop depend on them.",
        f"- **Settling band:** our own tables use ±{band * 100:g} %. Each side-by-side "
        "table uses the paper's band for that table: 2 % for Tables 5-7, 5 % for Tables 8-9.",
        "- **PID altitude gains** are Table 2's as printed. Through Eq. 24 they give a "
        "third-order loop that is only just stable (about 86 % overshoot and a slow "
        "oscillation); we run them as printed and do not retune (docs/controllers.md).",
        f"- **Duration:** {setup.get('/**:duration')} s simulated, control period "
        f"{setup.get('/**:control_period')} s, clock {setup.get('/**:clock_mode')}."]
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
            out.append(f"- **{label(controller)}** is a PX4 offboard node "
                       f"({stack['offboard_node']}, mode {stack.get('offboard_mode')}) behind "
                       f"the PX4 adapter (docs/flight_stacks.md, \"PX4\"): it follows its "
                       f"own setpoints, not the paper's references, and there is no PX4 "
                       f"estimator or inner loop.")
            continue
        loops = "; ".join(f"{axis}: {how}" for axis, how in stack.get("axis_loops", {}).items())
        clocks = {r.manifest["flight_stack"].get("clock", "wallclock") for r in runs
                  if r.key[2] == controller}
        clock = (" It flew in lockstep with the plant (its lockstep build): a seed gives the "
                 "same numbers on any machine." if clocks == {"lockstep"} else
                 " Its runs on the wall clock are not reproducible: the same scenario gives "
                 "different numbers from run to run.")
        out.append(f"- **{label(controller)}** is a flight firmware behind a bridge "
                   f"(docs/flight_stacks.md). Loops: {loops}.{clock}")
    return out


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
             "### The paper's claim, checked on our numbers", "",
             "\"backstepping has the least overshoot and the shortest settling time under "
             "all noise types\", at the paper's band for each table:", "",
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


def build_report(root: Path, out: Path | None = None, band: float = DEFAULT_BAND) -> Path:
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

    Returns
    -------
    Path
        OUT/report.md; beside it a table, a CSV and a figure per noise color.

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
            jobs.append(NoiseJob(level, noise, by_controller, out, band))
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
    text = [
        "# quadsil campaign report", "",
        f"Runs: {len(runs)} below `{root}`, {sum(r.diverged for r in runs)} of them diverged"
        + (f"; left out: {not_finished}" if skipped else "")
        + f"; code {', '.join(commits)}.", ENGINE_NOTES[engine],
        "Metrics of the first step of each axis, stepinfo semantics. '–' means the metric "
        "does not exist (never reached 90 %: no rise time and no overshoot; never settled: "
        f"settled means inside the band to the end, at least {DEFAULT_HOLD:g} s of it). With "
        "several seeds a value is "
        "the mean ± the 95 % CI of the mean (Student t) over the seeds where the metric "
        "exists, n of them.",
        "The paper's values are its published Tables 5-9, shown for comparison only; "
        "nothing of ours is tuned toward them.", ""]
    if OURS in levels and "as_printed" not in levels:
        text += ["The paper's noise as printed (0.01 on every channel, torques included) is "
                 "not among these runs; `python run_scenario.py all all --noise-level both` "
                 "adds it as a second comparison.", ""]
    for level in levels:
        text += _level_section(level, [r for r in runs if r.key[0] == level], at_band[level],
                              at_paper[level], notes[level], out, band, paper)
    (out / "report.md").write_text("\n".join(text) + "\n")
    return out / "report.md"
