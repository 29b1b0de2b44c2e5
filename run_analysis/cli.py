"""python -m run_analysis {info,metrics,plot,report,export,bode,statistics} ...: inspect runs without
their processes, on any later day."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from quad_contract.runfolder import BAG_DIR, MANIFEST, SIGNALS_FILE, engine_of, run_folder
from quad_contract import arguments
from quad_contract.arguments import OneLineParser, error_text
from run_analysis.metrics import DEFAULT_BAND, band_from_percent, checked_window, percent_text


def add_band_option(parser) -> None:
    """Add the one ``--band`` option: in percent of the step, as people give it.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The (sub)command's parser; ``band_from_percent`` turns its value into a fraction.
    """
    parser.add_argument("--band", type=arguments.decimal, default=None, metavar="PERCENT",
                        help=f"settling band in percent of the step (default "
                             f"{percent_text(DEFAULT_BAND)})".replace("%", "%%"))  # % formats help


def add_window_option(parser) -> None:
    """Add the one ``--window`` option: s after each step that it is scored over.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The (sub)command's parser; without the option each run keeps its own window.
    """
    parser.add_argument("--window", type=arguments.decimal, default=None, metavar="S",
                        help="score each step over S s after it, or to the next step of its "
                             "axis (default: each run's own, its scenario's "
                             "metrics_recorder:metrics_window)")


def _refuse_dead_or_live_run(run: Path) -> None:
    """A manifest that still says running is a live run or a dead one: the run lock tells
    which (a run whose every process was SIGKILLed said running for ever)."""
    from quad_contract.runfolder import read_manifest, run_is_live

    try:
        status = read_manifest(run).get("status")
    except (OSError, ValueError, AttributeError):
        return
    if status != "running":
        return
    if run_is_live(run):
        raise ValueError(f"{run} is still running (a process holds its run lock); its bag is "
                         f"readable once it has ended")
    raise ValueError(f"{run} says running, but no process holds its run lock: the run died "
                     f"(killed?); python -m metrics_recorder recover {run} rebuilds its bag "
                     f"from the complete chunks")


def info(run: Path) -> str:
    """What a run folder holds, as ``python -m run_analysis info`` prints it.

    Parameters
    ----------
    run : path
        The run folder, or its bag folder.

    Returns
    -------
    str
        Its bag's topics, types and counts and its simulated duration (a simulated run's
        arrays instead), then its manifest.

    Raises
    ------
    ValueError
        A run that is still running or died running, or a damaged bag (one line).
    """
    run = run_folder(run)
    _refuse_dead_or_live_run(run)
    lines = []
    from run_analysis.columns import ARRAYS
    from run_analysis.reader import load_run, open_bag
    if (run / SIGNALS_FILE).is_file() and not (run / BAG_DIR).exists():  # simulate or batch
        data = load_run(run)
        lines.append(f"signals: {run / SIGNALS_FILE} (engine {engine_of(data.manifest)}: "
                     f"computed in one process, no bag)")
        lines.append(f"duration: {data.t[-1]:.3f} s simulated, {len(data.t)} control steps")
        lines += [f"  {name:24s} {getattr(data, name).shape}" for name in ARRAYS]
    else:
        with open_bag(run / BAG_DIR) as reader:
            lines.append(f"bag: {run / BAG_DIR}")
            lines.append(f"duration: {reader.duration * 1e-9:.3f} s simulated, "
                         f"{reader.message_count} messages")
            for c in sorted(reader.connections, key=lambda c: c.topic):
                lines.append(f"  {c.topic:24s} {c.msgtype:38s} {c.msgcount}")
    if (run / MANIFEST).exists():
        from quad_contract.runfolder import read_manifest
        lines.append("manifest:")
        lines.append(json.dumps(read_manifest(run), indent=2))
    return "\n".join(lines)


def _status_note(run: Path, manifest: dict) -> str:
    """A line for runs that did not finish, so nobody mistakes their metrics for a full run."""
    from quad_contract.runfolder import run_is_live
    status = manifest.get("status")
    if status == "finished":
        return ""
    if status == "running":   # a recovered bag of a run that died says running for ever
        state = "is live" if run_is_live(run) else "died (no process holds its run lock)"
        return (f"note: the run says running and {state}; metrics cover only what its bag "
                f"holds, not a run that ended")
    from quad_contract.status import end_reason
    why = end_reason(manifest)
    return (f"note: run {status}" + (f" ({why})" if why else "")
            + f"; metrics cover only what was recorded, to t = {manifest.get('ended_at_s')} s")


def bode(run: Path, out: Path | None = None, model: Path | None = None,
         segment: float | None = None, taper: str = "hann") -> list[str]:
    """``python -m run_analysis bode``: the estimate's table, figure and CSV.

    Parameters
    ----------
    run : path
        The run folder.
    out : path, optional
        The folder to write into (default RUN/bode).
    model : path, optional
        A model's curves (run_analysis.bode.read_model).
    segment : float, optional
        s per Welch segment.
    taper : str, optional
        Each segment's window, hann or boxcar (run_analysis.bode.estimate).

    Returns
    -------
    list of str
        The lines to print: the table, then the files written.

    Raises
    ------
    ValueError
        A run whose references never move (nothing to estimate), a bad model file.
    """
    from run_analysis import bode as core
    from run_analysis.reader import load_run

    if segment is not None and segment <= 0:
        raise ValueError(f"--segment {segment:g}: expected > 0 s")
    from run_analysis.metrics import reference_shape, scored_as_steps

    data = load_run(run)
    if scored_as_steps(data):
        raise ValueError(f"{run}: its references are {reference_shape(data)}; a frequency "
                         f"response needs one that sweeps frequencies, a chirp "
                         f"(scenarios/studies/frequency_sweep.yaml) or a multisine file")
    results = core.run_frequency_response(data, segment, taper)
    if not results:
        raise ValueError(f"{run}: no reference moves, nothing excites the loop: fly a chirp "
                         f"(scenarios/studies/frequency_sweep.yaml)")
    curves = core.read_model(model) if model else None
    out = out or run / "bode"
    out.mkdir(parents=True, exist_ok=True)
    (out / "bode.csv").write_text(core.responses_csv(results))
    paths = core.bode_figure(out / "bode", results, curves)
    return [core.summary_table(results), *map(str, paths), str(out / "bode.csv")]


def main(argv: list[str] | None = None) -> int:
    """``python -m run_analysis COMMAND ...``.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: the command line's).

    Returns
    -------
    int
        The exit code: 0, or 2 after a one-line error (bad input, a damaged bag).
    """
    parser = OneLineParser(prog="python -m run_analysis",
                                     description="Inspect recorded runs.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("info", help="topics, types, counts, duration and manifest of a run")
    p.add_argument("run", type=Path, help="run folder (or its bag folder)")
    p = sub.add_parser("metrics", help="step metrics of a run")
    p.add_argument("run", type=Path)
    add_band_option(p)
    add_window_option(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p = sub.add_parser("plot", help="figures of one run, or several overlaid (PNG and SVG)")
    p.add_argument("runs", type=Path, nargs="+", metavar="RUN")
    p.add_argument("--out", type=Path, help="figure folder (default: FIRST_RUN/plots)")
    p.add_argument("--psd", nargs="+", default=[], metavar="SIGNAL",
                   help="also draw the power spectral density of these recorded signals "
                        "(e.g. noise_u2_nm roll_rad rotor_1_rad_s; the names of "
                        "Run.to_dataframe's columns)")
    add_band_option(p)
    add_window_option(p)
    p = sub.add_parser("report", help="campaign report from the runs below a folder")
    p.add_argument("runs", type=Path)
    p.add_argument("--out", type=Path, help="report folder (default RUNS/report)")
    add_band_option(p)
    add_window_option(p)
    p = sub.add_parser("export", help="a run's signals as .csv, .parquet, .mat (MATLAB) or "
                                      ".ulg (PX4's ULog, for Flight Review)")
    p.add_argument("run", type=Path)
    p.add_argument("file", type=Path, help="the file to write; its suffix says the format")
    p = sub.add_parser("bode", help="closed-loop frequency response of a chirp or multisine "
                                    "run: figure, CSV, bandwidth and peaks")
    p.add_argument("run", type=Path)
    p.add_argument("--out", type=Path, help="folder for bode.png, .svg and .csv "
                                            "(default RUN/bode)")
    p.add_argument("--model", type=Path, help="a model's curves to draw beside the estimate "
                                              "(python -m quadsil linearize LAW --csv FILE)")
    p.add_argument("--segment", type=arguments.decimal, default=None, metavar="S",
                   help="s per Welch segment (default: a quarter of the span the reference "
                        "moves in; for a multisine, its period)")
    p.add_argument("--taper", choices=("hann", "boxcar"), default="hann",
                   help="each segment's window (boxcar for a multisine in whole periods)")
    p = sub.add_parser("statistics", help="Monte Carlo statistics of a run_campaign.py folder")
    p.add_argument("campaign", type=Path)
    p.add_argument("--bootstrap", action="store_true",
                   help="add each mean's 95 %% percentile bootstrap interval (10,000 "
                        "resamples, seeded)")
    add_band_option(p)
    add_window_option(p)
    args = parser.parse_args(argv)
    try:
        band = band_from_percent(args.band) if hasattr(args, "band") else DEFAULT_BAND
        window = checked_window(getattr(args, "window", None))
        if args.command == "info":
            print(info(args.run))
        elif args.command == "metrics":
            from run_analysis import metrics
            from run_analysis.reader import load_run
            run = load_run(run_folder(args.run))
            if metrics.scored_as_steps(run):
                rows, table = metrics.run_metrics(run, band=band, window=window), metrics.metrics_table
            else:
                rows, table = metrics.tracking_metrics(run), metrics.tracking_table
            note = _status_note(run_folder(args.run), run.manifest)
            if not metrics.scored_as_steps(run):
                note = "\n".join(filter(None, [note, (
                    f"references: {metrics.reference_shape(run)}, scored as tracking over "
                    f"the whole run (rise, overshoot and settling are a step's)")]))
            if args.json:   # the note on stderr: stdout stays JSON
                if note:
                    print(note, file=sys.stderr)
                print(json.dumps([r.as_dict() for r in rows], indent=2, allow_nan=False))
            else:
                from quad_contract.status import loops_line, timing_line
                after = [line for line in (timing_line(run.manifest.get("timing")),
                                           loops_line(run.manifest)) if line]
                print((note + "\n" if note else "") + table(rows)
                      + "".join("\n" + line for line in after))
        elif args.command == "export":
            from run_analysis.actuators import vehicle_of
            from run_analysis.exports import export
            from run_analysis.reader import load_run
            run_dir = run_folder(args.run)
            if args.file.is_dir():
                raise ValueError(f"{args.file} is a folder: give a file in it, e.g. "
                                 f"{args.file / 'run.csv'}")
            print(export(args.file, load_run(run_dir), vehicle_of(run_dir)))
        elif args.command == "bode":
            for line in bode(run_folder(args.run), args.out, args.model, args.segment,
                             args.taper):
                print(line)
        elif args.command == "statistics":
            from run_analysis.statistics import build_statistics_report
            print(build_statistics_report(args.campaign, band, window, args.bootstrap)[0])
        elif args.command == "plot":
            from run_analysis.plot import plot_runs
            run_dirs = [run_folder(r) for r in args.runs]
            for path in plot_runs(run_dirs, args.out or run_dirs[0] / "plots", band, args.psd,
                                  window):
                print(path)
        else:
            from run_analysis.report import build_report
            print(build_report(args.runs, args.out, band=band, window=window))
    except (OSError, ValueError, ImportError) as err:   # ImportError: an extra not installed
        print(f"error: {error_text(err)}", file=sys.stderr)
        return 2
    return 0
