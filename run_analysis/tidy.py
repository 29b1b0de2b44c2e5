"""Step metrics as tidy records: one row per step of one degree of freedom of one run, every
metric a column whose name carries its unit, and the run's labels beside them (pure).

The degree of freedom is the column ``dof`` (roll, pitch, yaw, altitude), not ``axis``:
pandas reads ``agg(axis=...)`` as its own keyword, so a named aggregation of an ``axis``
column failed. Units: ``_s`` seconds, ``_pct`` percent of the step; the columns without
a suffix are in the dof's own unit, named in ``unit`` (rad or m), and the control effort
in ``effort_unit`` (N for altitude's U1, N m for the torques).
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping

from run_analysis.metrics import AXIS_UNITS, StepMetrics
from run_analysis.statistics import swept_point

# StepMetrics field -> tidy column
COLUMNS = {"step_time": "step_time_s", "initial": "initial", "final": "final",
           "rise_time": "rise_time_s", "overshoot": "overshoot_pct",
           "undershoot": "undershoot_pct", "settling_time": "settling_time_s",
           "settling_min": "settling_min", "settling_max": "settling_max", "peak": "peak",
           "peak_time": "peak_time_s", "steady_state_error": "steady_state_error",
           "rms_error": "rms_error", "control_effort": "control_effort",
           "window": "window_s", "iae": "iae", "ise": "ise", "itae": "itae"}


def table_labels(manifest: Mapping[str, Any]) -> dict[str, Any]:
    """What names a run in a table.

    Parameters
    ----------
    manifest : dict
        A run's manifest.json (or a Simulation's manifest).

    Returns
    -------
    dict
        controller, noise, noise_level, seed, engine (graph or simulate), status, and a
        campaign's coordinates: scale, injection, each swept NODE:NAME.
    """
    tags = manifest.get("tags") or {}
    labels = {"controller": manifest.get("controller"), "noise": manifest.get("noise"),
              "noise_level": tags.get("noise_level", "ours"), "seed": manifest.get("seed"),
              "engine": manifest.get("engine", "graph"), "status": manifest.get("status")}
    labels.update({k: tags[k] for k in ("scale", "injection") if k in tags})
    return {**labels, **swept_point(manifest)}


def metric_records(metrics: Iterable[StepMetrics], labels: Mapping[str, Any]
                   ) -> list[dict[str, Any]]:
    """The step metrics as tidy records, one per step.

    Parameters
    ----------
    metrics : iterable of StepMetrics
        A run's metrics (run_analysis.metrics.run_metrics).
    labels : dict
        What names the run (``table_labels``); copied into every record.

    Returns
    -------
    list of dict
        The labels, ``dof`` (roll, pitch, yaw, altitude), every metric with its unit in its
        name (COLUMNS: ``rise_time_s``, ``overshoot_pct``, ...; NaN where it does not
        exist), ``unit`` (rad or m) and ``effort_unit`` (N m or N).
    """
    out = []
    for m in metrics:
        row = {**labels, "dof": m.axis}
        row.update({column: getattr(m, field) for field, column in COLUMNS.items()})
        row["unit"] = AXIS_UNITS[m.axis]
        row["effort_unit"] = "N" if m.axis == "altitude" else "N m"
        out.append(row)
    return out
