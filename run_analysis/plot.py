"""`python -m run_analysis plot RUN [RUN ...]`: look at one run, or overlay several.

Draws, with the report's figure code (run_analysis.figures), the views a flight log
viewer gives: the four responses against their references; U1-U4 as commanded, as
applied (with the noise) and as the rotors delivered them, against the torque limits;
the rotor speeds against theirs; the share of the run each rotor and torque sat at its
limit; with several runs their first-step metrics side by side (runs that differ in
their seed only as one: each seed faint and their mean; bars of mean and 95 % CI); and with ``--psd NAME``
the spectrum of any recorded signal (run_analysis.columns). Each figure as PNG and SVG.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable

import numpy as np

from quad_contract.runfolder import MANIFEST
from run_analysis import actuators, columns, figures, spectrum, spectrum_figures
from quad_contract.references import REFERENCE_SHAPE, STEP_SHAPES, STEPS
from run_analysis.metrics import DEFAULT_BAND, run_metrics, step_times
from run_analysis.reader import RunData, load_run
from run_analysis.runs import setup_of

SEED_PARAM = "noise_injector:seed"  # the one parameter a group of seeds differs in
PSD_SEGMENT = 512  # control steps per Welch segment: 5.12 s at 100 Hz, 0.2 Hz apart


def _run_label(run: RunData) -> str:
    m = run.manifest
    return f"{m.get('controller')}, {m.get('noise')}, seed {m.get('seed')}"


def labelled(run_dirs: list[Path]) -> dict[str, tuple[Path, RunData]]:
    """Read runs and label each by what names it.

    Parameters
    ----------
    run_dirs : list of path
        Run folders.

    Returns
    -------
    dict of str to (Path, RunData)
        ``'CONTROLLER, NOISE, seed N'`` -> (folder, signals); a label two runs share gets each
        run's folder name added.

    Raises
    ------
    FileNotFoundError
        A folder without a manifest.
    """
    for d in run_dirs:
        if not (Path(d) / MANIFEST).is_file():
            raise FileNotFoundError(f"{d}: not a run folder (it has no {MANIFEST})")
    runs = [(Path(d), load_run(d)) for d in run_dirs]
    labels = [_run_label(run) for _, run in runs]
    return {(f"{text} ({folder.name})" if labels.count(text) > 1 else text): (folder, run)
            for text, (folder, run) in zip(labels, runs)}


def seed_groups(found: dict[str, tuple[Path, RunData]]) -> dict[str, RunData | list[RunData]]:
    """Runs that differ in their seed only, as one entry.

    Parameters
    ----------
    found : dict
        ``labelled``'s label -> (folder, RunData).

    Returns
    -------
    dict
        ``'CONTROLLER, NOISE, N seeds'`` -> their RunData, for runs of one set-up (their
        params.yaml equal but the seed) and distinct seeds; every other run alone, under its
        label.
    """
    keyed: dict[tuple, list[tuple[str, RunData]]] = {}
    for label, (folder, run) in found.items():
        setup = {k: v for k, v in setup_of(folder).items() if k != SEED_PARAM}
        key = (run.manifest.get("controller"), run.manifest.get("noise"),
               json.dumps(setup, sort_keys=True, default=str))
        keyed.setdefault(key, []).append((label, run))
    out: dict[str, RunData | list[RunData]] = {}
    for (controller, noise, _), members in keyed.items():
        seeds = {run.manifest.get("seed") for _, run in members}
        if len(members) > 1 and len(seeds) == len(members):
            name = f"{controller}, {noise}, {len(members)} seeds"
            out[name if name not in out else f"{name} ({len(out) + 1})"] = [r for _, r in members]
        else:
            out.update(dict(members))
    return out


def signal_psds(runs: dict[str, RunData], names: Iterable[str]) -> dict[str, tuple]:
    """The Welch PSD of named signals of each run.

    Parameters
    ----------
    runs : dict
        label -> RunData; the samples are one control period apart (steps with no value are
        left out).
    names : iterable of str
        Signal names (run_analysis.columns.NAMES). A response with a reference (roll_rad,
        pitch_rad, yaw_rad, z_m) is taken as its error to the reference from the first
        step on: the roll spectrum was the step's own.

    Returns
    -------
    dict of str to (ndarray, ndarray, str)
        ``'LABEL: NAME'`` (``NAME`` for one run; ``NAME - reference`` for a response) ->
        (f in Hz, PSD in unit²/Hz, the unit). Runs whose curves are the same (one seed's
        noise) share one entry, ``'A = B: NAME'``: drawn apart, each hid the other.
    """
    curves: dict[str, tuple] = {}
    for name in names:
        columns.check_name(name)
        shown = f"{name} - reference" if name in columns.REFERENCES else name
        for label, run in runs.items():
            x = _psd_signal(run, name)
            rate = 1.0 / float(run.t[1] - run.t[0])
            f, pxx = spectrum.psd(x[np.isfinite(x)], rate, PSD_SEGMENT)
            same = next((key for key, (g, q, _) in curves.items() if key.endswith(f": {shown}")
                         and np.array_equal(q, pxx) and np.array_equal(g, f)), None)
            if same is not None:
                curves[same.replace(f": {shown}", f" = {label}: {shown}")] = curves.pop(same)
            else:
                curves[f"{label}: {shown}"] = (f, pxx, columns.unit_of(name))
    if len(runs) == 1:
        curves = {key.split(": ", 1)[1]: value for key, value in curves.items()}
    return curves


def _psd_signal(run: RunData, name: str) -> np.ndarray:
    """The samples a signal's spectrum is taken of: a response's error to its reference
    from its first step on, any other signal whole."""
    x = columns.column(run, name)
    if name not in columns.REFERENCES:
        return x
    reference = columns.column(run, columns.REFERENCES[name])
    starts = step_times(reference)
    first = starts[0] if starts else 0
    return (x - reference)[first:]


def plot_runs(run_dirs: list[Path], out: Path, band: float = DEFAULT_BAND,
              psd: Iterable[str] = (), window: float | None = None) -> list[Path]:
    """Draw one run, or overlay several: responses, commands, rotors, saturation, and for
    several, metrics; with psd, the spectra of those signals.

    Parameters
    ----------
    run_dirs : list of path
        Run folders; labelled by what differs between them.
    out : path
        The figure folder (created).
    band : float, optional
        Settling band, a fraction of each step (0.02).
    psd : iterable of str, optional
        Names of signals (run_analysis.columns.NAMES, e.g. ``noise_u2_nm``, ``roll_rad``)
        whose power spectral density to draw in psd.png.
    window : float, optional
        s each step is scored over; each run's own (its scenario's) by default.

    Returns
    -------
    list of path
        The PNG and SVG files written.

    Raises
    ------
    ValueError
        An unknown signal name (before anything is written), a damaged bag.
    """
    psd = list(psd)
    for name in psd:
        columns.check_name(name)
    if len(run_dirs) > figures.MAX_SERIES:
        raise ValueError(f"{len(run_dirs)} runs: one figure tells at most {figures.MAX_SERIES} "
                         f"apart; plot fewer at a time (or their statistics: run_campaign.py)")
    found = labelled(run_dirs)
    runs = {label: run for label, (_, run) in found.items()}
    vehicles = {label: actuators.vehicle_of(folder) for label, (folder, _) in found.items()}
    out.mkdir(parents=True, exist_ok=True)
    first = next(iter(runs.values())).manifest
    shape = first.get(REFERENCE_SHAPE, STEPS)
    scoring = (f"Settling band ±{band * 100:g} % of the step" if shape in STEP_SHAPES else
               f"References: {shape}, no steps (scored as tracking)")
    caption = (f"{len(runs)} run(s): {'; '.join(runs)}. {scoring}; clock "
               f"{first.get('clock_mode', 'lockstep')}.")
    groups = seed_groups(found)
    written = figures.tracking_figure(out / "responses", groups, band, caption, window=window)
    written += figures.commands_figure(out / "commands", runs, caption, vehicles)
    written += figures.rotors_figure(out / "rotors", runs, vehicles, caption)
    fractions = {label: actuators.saturation_fractions(run.applied, run.rotor_speeds,
                                                       vehicles[label])
                 for label, run in runs.items()}
    written += figures.saturation_figure(out / "saturation", fractions, caption)
    if len(runs) > 1:
        rows = {label: ([run_metrics(r, band=band, window=window) for r in group]
                        if isinstance(group, list) else run_metrics(group, band=band, window=window))
                for label, group in groups.items()}
        written += figures.differences_figure(out / "metrics", rows, caption)
    if psd:
        written += spectrum_figures.signals_psd_figure(out / "psd", signal_psds(runs, psd), caption)
    return written
