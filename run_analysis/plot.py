"""`python -m run_analysis plot RUN [RUN ...]`: look at one run, or overlay several.

Draws, with the report's figure code (run_analysis.figures): the four responses
against their references, U1-U4 with the noise added to them, and with several runs
their first-step metrics side by side. Each figure as PNG and SVG.
"""

from __future__ import annotations

from pathlib import Path

from run_analysis import figures
from quad_contract.runfolder import MANIFEST
from run_analysis.metrics import DEFAULT_BAND, run_metrics
from run_analysis.reader import RunData, load_run


def run_label(run: RunData) -> str:
    m = run.manifest
    return f"{m.get('controller')}, {m.get('noise')}, seed {m.get('seed')}"


def labelled(run_dirs: list[Path]) -> dict[str, RunData]:
    """label -> run; a label two runs share gets each run's folder name added."""
    for d in run_dirs:
        if not (Path(d) / MANIFEST).is_file():
            raise FileNotFoundError(f"{d}: not a run folder (it has no {MANIFEST})")
    runs = [(Path(d), load_run(d)) for d in run_dirs]
    labels = [run_label(run) for _, run in runs]
    return {(f"{text} ({folder.name})" if labels.count(text) > 1 else text): run
            for text, (folder, run) in zip(labels, runs)}


def plot_runs(run_dirs: list[Path], out: Path, band: float = DEFAULT_BAND) -> list[Path]:
    """Draw one run, or overlay several: responses, commands and, for several, metrics.

    Parameters
    ----------
    run_dirs : list of path
        Run folders; labelled by what differs between them.
    out : path
        The figure folder (created).
    band : float, optional
        Settling band, a fraction of each step (0.02).

    Returns
    -------
    list of path
        The PNG and SVG files written.
    """
    runs = labelled(run_dirs)
    out.mkdir(parents=True, exist_ok=True)
    first = next(iter(runs.values())).manifest
    caption = (f"{len(runs)} run(s): {'; '.join(runs)}. Settling band ±{band * 100:g} % of "
               f"the step; clock {first.get('clock_mode', 'lockstep')}.")
    written = figures.tracking_figure(out / "responses", runs, band, caption)
    written += figures.commands_figure(out / "commands", runs, caption)
    if len(runs) > 1:
        rows = {label: run_metrics(run, band=band) for label, run in runs.items()}
        written += figures.differences_figure(out / "metrics", rows, caption)
    return written
