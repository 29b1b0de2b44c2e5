"""Statistics of a Monte Carlo campaign over seeds, from its bags alone (pure, no rclpy).

Per (controller, noise, scale, injection, axis): mean, standard deviation (n - 1) and a
95 % confidence interval of the mean (Student t) of each metric over the runs where it
exists; the fraction of runs that settled (settling time exists), diverged or failed;
and the run with the worst overshoot, to open its bag.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from quad_contract.runfolder import (BAG_DIR, DEFAULT_METRICS_WINDOW, ENGINE_GRAPH, METRICS_WINDOW,
                                     engine_of, read_manifest)
from run_analysis.runs import campaign_runs
from run_analysis.metrics import AXES, fmt, run_metrics, tracking_metrics, window_text
from run_analysis.reader import load_run
from run_analysis.summary import (CROSSES_ZERO_NOTE, ENGINE_NOTES, LOWER_BOUNDS, bootstrap_ci,
                                  interval_text, one_engine, summarize, wilson_interval)

STEP_METRIC_KEYS = ("rise_time", "overshoot", "settling_time", "steady_state_error")
STEP_KEYS = STEP_METRIC_KEYS[:3]  # the paper's three
# Over the whole run, whatever the references (tracking_metrics): what a wind or a
# trajectory is scored by, and the steps' runs have them too.
TRACKING_KEYS = ("rms_error", "peak_error")
# A record's metrics: the first step's, and the whole run's tracking as run_rms_error ...
RECORD_KEYS = STEP_METRIC_KEYS + tuple(f"run_{k}" for k in TRACKING_KEYS)
GROUP = ("controller", "noise", "scale", "injection")


def coordinates(manifest: dict[str, Any], folder: str) -> tuple[float, str]:
    """A campaign run's noise scale and injection.

    Parameters
    ----------
    manifest : dict
        The run's manifest: its tags hold them.
    folder : str
        The run folder's name: a run recorded before runs were tagged has them only there,
        CONTROLLER_NOISE_xS_INJ_seedN.

    Returns
    -------
    scale : float
        Times the scenario's noise RMS.
    injection : str
        ``actuator``, ``sensor`` or ``both``.

    Raises
    ------
    ValueError
        A run that no campaign made (one line).
    """
    tags = manifest.get("tags") or {}
    if "scale" in tags and "injection" in tags:
        return float(tags["scale"]), str(tags["injection"])
    try:
        scale, injection = folder.split("_x")[1].split("_")[:2]
        return float(scale), injection
    except (IndexError, ValueError):
        raise ValueError(f"{folder}: not a campaign's run (no scale and injection in its tags "
                         f"or its name); statistics reads a folder that run_campaign.py "
                         f"made") from None


def swept_point(manifest: dict[str, Any]) -> dict[str, Any]:
    """A campaign run's swept coordinates.

    Parameters
    ----------
    manifest : dict
        The run's manifest: its NODE:NAME tags.

    Returns
    -------
    dict
        NODE:NAME -> value, sorted; a list as JSON text, so that runs can be grouped by it.
    """
    return {k: json.dumps(v) if isinstance(v, list) else v
            for k, v in sorted((manifest.get("tags") or {}).items()) if ":" in k}


def _swept_keys(records: list[dict[str, Any]]) -> list[str]:
    return sorted({k for r in records for k in r if ":" in k})


def _run_records(run_dir: Path, band: float, window: float | None) -> list[dict[str, Any]]:
    """One record per axis of a run folder: its campaign coordinates, status and metrics."""
    m = read_manifest(run_dir)
    try:
        scale, injection = coordinates(m, Path(run_dir).name)
    except ValueError as err:
        raise ValueError(f"{Path(run_dir).parent}/{err}") from None
    base = {"controller": m.get("controller"), "noise": m.get("noise"), "scale": scale,
            "injection": injection, **swept_point(m), "seed": m.get("seed"),
            "status": m.get("status"), "engine": engine_of(m), "run_dir": str(run_dir),
            METRICS_WINDOW: m.get(METRICS_WINDOW, DEFAULT_METRICS_WINDOW) if window is None
            else window}
    if m.get("status") not in ("finished", "diverged"):
        return [{**base, "axis": axis, **{k: math.nan for k in RECORD_KEYS}} for axis in AXES]
    firsts = {}
    run = load_run(run_dir)
    for row in run_metrics(run, band=band, window=window):
        firsts.setdefault(row.axis, row)
    tracking = {row.axis: row for row in tracking_metrics(run)}
    return [{**base, "axis": axis,
             **{k: getattr(firsts[axis], k) if axis in firsts else math.nan
                for k in STEP_METRIC_KEYS},
             **{f"run_{k}": getattr(tracking[axis], k) for k in TRACKING_KEYS}}
            for axis in AXES]


def campaign_statistics(records: list[dict[str, Any]], bootstrap: bool = False
                        ) -> list[dict[str, Any]]:
    """The statistics of a campaign's runs over their seeds.

    Parameters
    ----------
    records : list of dict
        One per (run, axis): its coordinates, engine, status and first-step metrics.
    bootstrap : bool, optional
        Add each metric's 95 % percentile bootstrap interval of the mean (summary.bootstrap_ci).

    Returns
    -------
    list of dict
        A row per (controller, noise, scale, injection, swept values..., axis): runs,
        engine, for each metric its n, mean, std (n - 1), ci95 (Student t), median, q1 and
        q3 over the runs where it exists (s, %, s, rad or m), and with bootstrap its
        percentile bootstrap interval (boot_low, boot_high); the settled, diverged and failed
        fractions (0..1), the first two with their 95 % Wilson interval (settled_low,
        settled_high, ...); and the run with the worst overshoot.
    """
    group = GROUP + tuple(_swept_keys(records))
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in records:
        groups[tuple(r.get(k) for k in group) + (r["axis"],)].append(r)
    out = []
    for key in sorted(groups, key=lambda k: (*k[:-1], AXES.index(k[-1]))):
        rows = groups[key]
        n = len(rows)
        entry = dict(zip(group + ("axis",), key))
        entry["runs"] = n
        entry["engine"] = rows[0]["engine"]  # one per table: _collect_records refuses a mix
        for metric in RECORD_KEYS:
            values = [r.get(metric, math.nan) for r in rows]
            for stat, value in summarize(values).items():
                entry[f"{metric}_{stat}"] = value
            if bootstrap:
                entry[f"{metric}_boot_low"], entry[f"{metric}_boot_high"] = bootstrap_ci(values)
        counts = {"settled": sum(np.isfinite(r["settling_time"]) for r in rows),
                  "diverged": sum(r["status"] == "diverged" for r in rows),
                  "failed": sum(r["status"] not in ("finished", "diverged") for r in rows)}
        for name, k in counts.items():
            entry[f"{name}_fraction"] = k / n
            if name != "failed":   # a fraction of the vehicle's behaviour: its 95 % Wilson interval
                entry[f"{name}_low"], entry[f"{name}_high"] = wilson_interval(int(k), n)
        finite = [r for r in rows if np.isfinite(r["overshoot"])]
        entry["worst_overshoot_run"] = max(finite, key=lambda r: r["overshoot"])["run_dir"] \
            if finite else ""
        out.append(entry)
    return out


def _write_statistics(out: Path, table: list[dict[str, Any]]) -> None:
    with open(out / "statistics.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(table[0]))
        writer.writeheader()
        for row in table:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) and np.isfinite(v) else
                                 "" if isinstance(v, float) else v) for k, v in row.items()})


def _pm(row: dict, metric: str, digits: int = 2) -> str:
    """A cell: mean ± CI (cut at the metric's bound), n of the runs, then median [IQR]."""
    text = interval_text({k: row[f"{metric}_{k}"] for k in ("n", "mean", "ci95")},
                         lower_bound=LOWER_BOUNDS.get(metric), digits=digits, of=row["runs"])
    if row[f"{metric}_n"] > 1:
        text += (f"<br>median {fmt(row[f'{metric}_median'], digits)} "
                 f"[{fmt(row[f'{metric}_q1'], digits)}, {fmt(row[f'{metric}_q3'], digits)}]")
    if f"{metric}_boot_low" in row and row[f"{metric}_n"] > 1:
        text += (f"<br>bootstrap {fmt(row[f'{metric}_boot_low'], digits)} to "
                 f"{fmt(row[f'{metric}_boot_high'], digits)}")
    return text


def _fraction(row: dict, name: str) -> str:
    """A fraction of the runs with its 95 % Wilson interval: ``70 % (40-89 %)``."""
    return (f"{row[f'{name}_fraction']:.0%} ({row[f'{name}_low']:.0%}-"
            f"{row[f'{name}_high']:.0%})")


def _run_link(run_dir: str, engine: str, out: Path) -> str:
    """A link to a run's bag (its folder, for a simulated run, which has none)."""
    if not run_dir:
        return "–"
    folder = Path(os.path.relpath(run_dir, out)).as_posix()
    return f"[bag]({folder}/{BAG_DIR})" if engine == ENGINE_GRAPH else f"[run]({folder})"


def _section_keys(table: list[dict[str, Any]]) -> tuple[str, ...]:
    """What a section of statistics.md holds fixed: noise, scale, injection, swept values."""
    return ("noise", "scale", "injection", *_swept_keys(table))


def _section_title(section: dict[str, Any]) -> str:
    swept = "".join(f", {k} = {v}" for k, v in section.items() if ":" in k)
    return (f"{section['noise']} noise, scale {section['scale']:g}, "
            f"{section['injection']} injection{swept}")


def _markdown(table: list[dict[str, Any]], out: Path) -> str:
    """The tables, a section per (noise, scale, injection, swept values); links relative to out."""
    lines = []
    keys = _section_keys(table)
    for values in sorted({tuple(r[k] for k in keys) for r in table}):
        section = dict(zip(keys, values))
        lines += [f"### {_section_title(section)}", "",
                  "| Controller | Rise time (s) | Overshoot (%) | Settling time (s) | "
                  "Steady-state error (rad, m) | RMS error, whole run (rad, m) | runs settled "
                  "| diverged | failed | worst overshoot |", "|---" * 10 + "|"]
        for axis in AXES:
            for r in table:
                if r["axis"] != axis or any(r[k] != v for k, v in section.items()):
                    continue
                worst = r["worst_overshoot_run"]
                link = _run_link(worst, r["engine"], out)
                lines.append(f"| {axis} {r['controller']} | {_pm(r, 'rise_time')} | "
                             f"{_pm(r, 'overshoot')} | {_pm(r, 'settling_time')} | "
                             f"{_pm(r, 'steady_state_error', digits=3)} | "
                             f"{_pm(r, 'run_rms_error', digits=3)} | "
                             f"{_fraction(r, 'settled')} | {_fraction(r, 'diverged')} | "
                             f"{r['failed_fraction']:.0%} | {link} |")
        lines.append("")
    return "\n".join(lines)


def _claim_sections(records: list[dict[str, Any]]) -> list[str]:
    """The paper's claim over the seeds, per (scale, injection): paired on common seeds."""
    from run_analysis.claim import CLAIM_RULE, Cell, claim_check
    lines = [CLAIM_RULE, ""]
    keys = ("scale", "injection", *_swept_keys(records))
    for values in sorted({tuple(r[k] for k in keys) for r in records}):
        where = dict(zip(keys, values))
        cells: dict[tuple[str, str, str], list] = {}
        for r in records:
            if all(r[k] == v for k, v in where.items()):
                cells.setdefault((r["noise"], r["controller"], r["axis"]), []).append(
                    Cell(*(r[k] for k in STEP_KEYS), seed=r["seed"]))
        noises = sorted({key[0] for key in cells})
        controllers = sorted({key[1] for key in cells})
        swept = "".join(f", {k} = {v}" for k, v in where.items() if ":" in k)
        lines += [f"### Scale {where['scale']:g}, {where['injection']} injection{swept}", "",
                  *claim_check(cells, noises, controllers, with_rule=False), ""]
    return lines


def _collect_records(root: Path, band: float, window: float | None) -> list[dict[str, Any]]:
    """The records of every run in ROOT/runs; FileNotFoundError when there is none."""
    runs = Path(root) / "runs"
    folders = campaign_runs(root)
    if not folders:
        raise FileNotFoundError(f"no runs below {runs}")
    one_engine((engine_of(read_manifest(d)) for d in folders), runs)  # before any is read
    return [record for run_dir in folders for record in _run_records(run_dir, band, window)]


X_LABELS = {"scale": "noise scale (x default RMS)"}


def x_label(key: str, root: Path) -> str:
    """The x-axis label of a robustness figure.

    Parameters
    ----------
    key : str
        ``scale`` or a swept NODE:NAME.
    root : path
        The campaign folder: the unit comes from its runs' manifests (tag_units, from the
        node's parameter spec).

    Returns
    -------
    str
        ``noise scale (x default RMS)``, ``NODE:NAME (unit)``, or the key without a unit.
    """
    if key in X_LABELS:
        return X_LABELS[key]
    for run_dir in campaign_runs(root):
        try:
            unit = (read_manifest(run_dir).get("tag_units") or {}).get(key)
        except (OSError, ValueError):
            continue
        if unit:
            return f"{key} ({unit})"
    return key


def build_statistics_report(root: Path, band: float, window: float | None = None,
                            bootstrap: bool = False) -> tuple[Path, list[dict[str, Any]]]:
    """Write a campaign's statistics report, from its runs alone.

    Parameters
    ----------
    root : path
        The campaign folder (its runs in ROOT/runs).
    band : float
        The settling band, a fraction of the step (a spec's ``band:`` is in percent).
    window : float, optional
        s each step is scored over; each run's own (its scenario's) by default.
    bootstrap : bool, optional
        Add each mean's 95 % percentile bootstrap interval (10,000 resamples, seeded).

    Returns
    -------
    path : Path
        ROOT/report/statistics.md; beside it statistics.csv and robustness_*.png and .svg.
    table : list of dict
        The rows it shows (``campaign_statistics``).

    Raises
    ------
    FileNotFoundError
        No run below ROOT/runs.
    ValueError
        Runs of two engines, or a folder no campaign made (one line; nothing written).
    """
    root = Path(root)
    out = root / "report"
    records = _collect_records(root, band, window)  # before anything is written: it may refuse
    engine = records[0]["engine"]  # the one engine: _collect_records refuses a mix
    out.mkdir(parents=True, exist_ok=True)
    table = campaign_statistics(records, bootstrap)
    _write_statistics(out, table)
    from run_analysis.figures import robustness_figure
    drawn = []
    swept = _swept_keys(table)
    xs = [k for k in ("scale", *swept) if len({r[k] for r in table}) > 1] or ["scale"]
    for injection in sorted({r["injection"] for r in table}):
        rows = [r for r in table if r["injection"] == injection]
        for x in xs:
            stem = f"robustness_{injection}" + ("" if x == "scale" else
                                                "_" + x.replace(":", ".").replace("/", "_"))
            others = [k for k in ("scale", *swept) if k != x and len({r[k] for r in rows}) > 1]
            robustness_figure(out / stem, rows, x, f"{x_label(x, root)}, {injection} noise",
                              others)
            drawn.append(f"![robustness against {x}, {injection}]({stem}.png) ([SVG]({stem}.svg))")
    text = "\n".join([
        "# Robustness campaign", "",
        ENGINE_NOTES[engine], "",
        f"{len({r['run_dir'] for r in records})} runs below `{root / 'runs'}`; metrics of the "
        f"first step per axis, scored over "
        f"{window_text({r[METRICS_WINDOW] for r in records})}, settling band "
        f"±{band * 100:g} %; mean ± 95 % CI of the mean over "
        "the seeds where the metric exists (n, shown for every cell), Student t; below it "
        "the median and the interquartile range [first, third quartile]"
        f"{', and the 95 % percentile bootstrap interval of the mean' if bootstrap else ''}. "
        "'runs settled' is the fraction of the runs that settled on that axis, 'diverged' "
        "that diverged, each with its 95 % Wilson interval; 'worst overshoot' "
        f"opens the {'bag' if engine == ENGINE_GRAPH else 'folder'} of the run with the largest "
        "overshoot on it.", CROSSES_ZERO_NOTE, "",
        *drawn, "", _markdown(table, out),
        "All numbers: [statistics.csv](statistics.csv).", "",
        "## The paper's claim over the seeds", "",
        "\"backstepping has the least overshoot and the shortest settling time under all "
        f"noise types\", at ±{band * 100:g} %. A run that failed or diverged has no metrics.",
        "", *_claim_sections(records)])
    (out / "statistics.md").write_text(text + "\n")
    return out / "statistics.md", table
