"""What the Python API returns: a run from its folder (``load``, ``Run``), a simulation
computed in this process (``Simulation``) and a campaign's statistics (``Table``)."""

from __future__ import annotations

import json
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from quad_contract.runfolder import MANIFEST, read_manifest, run_folder
from quad_contract.vehicle import QuadParams
from run_analysis import exports
from run_analysis.columns import ARRAYS, columns  # the arrays a Run hands on
from run_analysis.metrics import StepMetrics, band_from_percent, checked_window
from quadsil.api.checks import ArgumentError, expect, is_path


def load(run_dir: Path | str) -> "Run":
    """The run in a folder that run_scenario.py, ``run`` or a campaign wrote.

    Parameters
    ----------
    run_dir : path
        The run folder, or its bag folder.

    Returns
    -------
    Run
        Its manifest now, its arrays read from the bag on first use.

    Raises
    ------
    FileNotFoundError
        run_dir holds no manifest.json.
    """
    expect("run_dir", run_dir, is_path(run_dir), "a run folder path (str or Path)")
    run_dir = run_folder(run_dir)
    if not (run_dir / MANIFEST).is_file():
        raise FileNotFoundError(f"{run_dir}: not a run folder (it has no {MANIFEST})")
    return Run(run_dir)


class Signals:
    """What a run and a simulation share: the arrays, the axes, the metrics and the tables.

    The arrays (``t`` in s, ``position``, ``velocity``, ``euler``, ``reference``,
    ``command``, ``noise``, ``applied``, ``rotor_speeds``; see
    run_analysis.reader.RunData for units) come from ``data``.
    """

    manifest: dict[str, Any]

    @property
    def data(self):
        """run_analysis.reader.RunData: every signal on the control-step time base."""
        raise NotImplementedError

    @property
    def status(self) -> str:
        """How the run ended: finished, diverged, failed, ... (running while it lives)."""
        return self.manifest.get("status", "running")

    def __repr__(self) -> str:
        m, run_dir = self.manifest, getattr(self, "run_dir", None)
        return (f"{type(self).__name__}({f'{str(run_dir)!r}: ' if run_dir else ''}"
                f"{m.get('noise')} / {m.get('controller')}, seed {m.get('seed')}, {self.status})")

    def __getattr__(self, name: str) -> np.ndarray:
        if name in ARRAYS:
            return getattr(self.data, name)
        raise AttributeError(name)

    def __dir__(self) -> list[str]:
        return sorted({*super().__dir__(), *ARRAYS})

    def axis(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """One degree of freedom's response and reference.

        Parameters
        ----------
        name : {"roll", "pitch", "yaw", "altitude"}
            The degree of freedom.

        Returns
        -------
        response, reference : (K,) ndarray
            rad for the angles, m for the altitude, one value per control step.
        """
        return self.data.axis(name)

    def metrics(self, band: float | None = None, window: float | None = None
                ) -> list[StepMetrics]:
        """Step metrics of every step on every axis.

        Parameters
        ----------
        band : float, optional
            Settling band in percent of the step, 0.5 to 50 (default 2, the paper's).
        window : float, optional
            s after each step that it is scored over, or to the next step of its axis
            (default: the run's own, its scenario's ``metrics_recorder:metrics_window``).

        Returns
        -------
        list of run_analysis.metrics.StepMetrics
            One per step per axis, in seconds, percent and the axis's units.
        """
        from run_analysis.metrics import run_metrics
        return run_metrics(self.data, band=band_from_percent(band, "band"),
                           window=checked_window(window, "window="))

    def tracking(self, start: float = 0.0) -> list:
        """Tracking metrics of every axis, whatever the references' shape.

        Parameters
        ----------
        start : float, optional
            s: the first sample scored (default 0, the whole run).

        Returns
        -------
        list of run_analysis.metrics.TrackingMetrics
            RMS and peak error, IAE, ISE, ITAE and control effort per axis.
        """
        from run_analysis.metrics import tracking_metrics
        return tracking_metrics(self.data, start)

    def metrics_frame(self, band: float | None = None, window: float | None = None):
        """The step metrics as a tidy pandas DataFrame (run_analysis.tidy).

        Parameters
        ----------
        band : float, optional
            Settling band in percent of the step, as for ``metrics`` (default 2).
        window : float, optional
            s each step is scored over, as for ``metrics`` (default: the run's own).

        Returns
        -------
        pandas.DataFrame
            One row per step of each degree of freedom (column ``dof``), every metric a column
            with its unit in its name (``rise_time_s``, ``overshoot_pct``, ...), and the run's
            labels (controller, noise, noise_level, seed, engine, status).
        """
        from run_analysis.tidy import metric_records, table_labels
        return _pandas().DataFrame(metric_records(self.metrics(band, window),
                                                  table_labels(self.manifest)))

    def columns(self) -> dict[str, np.ndarray]:
        """Every signal as a named column (run_analysis.columns).

        Returns
        -------
        dict of str to ndarray
            ``t_s``, ``roll_rad``, ``command_u2_nm``, ``rotor_1_rad_s``, ... -> (K,) array, one
            row per control step, SI units in each name.
        """
        return columns(self.data)

    def to_dataframe(self):
        """The columns as a pandas DataFrame (pandas is an optional extra: pip install pandas).

        Returns
        -------
        pandas.DataFrame
            One row per control step, a column per signal (``columns``).
        """
        return _pandas().DataFrame(self.columns())

    def to_csv(self, path: Path | str) -> Path:
        """Write the columns as CSV: a header row, then one row per control step.

        Parameters
        ----------
        path : path
            The file to write.

        Returns
        -------
        Path
            path; values with 9 significant digits, in SI units.
        """
        return exports.export(_file_path(path, "to_csv", "run.csv"), self.data, suffix=".csv")

    def to_parquet(self, path: Path | str) -> Path:
        """Write the columns as a Parquet file (pandas and pyarrow: the ``parquet`` extra,
        pip install -e '.[parquet]').

        Parameters
        ----------
        path : path
            The file to write.

        Returns
        -------
        Path
            path: a column per signal (``columns``), one row per control step.
        """
        return exports.export(_file_path(path, "to_parquet", "run.parquet"), self.data,
                              suffix=".parquet")

    def to_mat(self, path: Path | str) -> Path:
        """Write the columns as a MATLAB .mat file (scipy.io.savemat, version 5).

        Parameters
        ----------
        path : path
            The file to write.

        Returns
        -------
        Path
            path: each signal a column vector named as ``columns`` names it (``t_s``,
            ``roll_rad``, ...), and ``run``, a struct of what names the run (noise,
            controller, seed, engine, status). In MATLAB: ``load('run.mat'); plot(t_s,
            roll_rad)``.
        """
        return exports.export(_file_path(path, "to_mat", "run.mat"), self.data, suffix=".mat")

    def to_ulog(self, path: Path | str) -> Path:
        """Write the run as a PX4 ULog file, for Flight Review (run_analysis.ulog).

        Parameters
        ----------
        path : path
            The .ulg file to write.

        Returns
        -------
        Path
            path: attitude, attitude setpoint, rates, local position, thrust and torque
            setpoints and motor outputs, one message each per control step, under PX4's
            topic names and in its frames (NED, FRD).
        """
        return exports.export(_file_path(path, "to_ulog", "run.ulg"), self.data,
                              self.vehicle(), ".ulg")

    def vehicle(self) -> QuadParams:
        """The plant's vehicle.

        Returns
        -------
        QuadParams
            Table 1's here; a Run's and a Simulation's own.
        """
        return QuadParams()


def _file_path(path: Any, method: str, example: str) -> Path:
    """path as a file to write, or ArgumentError (one line) naming what to give instead."""
    if not isinstance(path, (str, Path)):
        raise ArgumentError(f"{method} path: expected a file path, got {path!r}")
    if Path(path).is_dir():   # np.savetxt raised IsADirectoryError
        raise ArgumentError(f"{method} path {str(path)!r} is a folder: give a file in it, "
                            f"e.g. {str(Path(path) / example)!r}")
    return Path(path)


class Run(Signals):
    """One run of the graph: its folder, manifest and status; its arrays read from the bag
    on first use."""

    def __init__(self, run_dir: Path) -> None:
        self.run_dir = Path(run_dir)
        self.manifest: dict[str, Any] = read_manifest(self.run_dir)
        # s of wall time, command to closed bag and first step to the plant's end, from
        # the run's timing.json (None for a run that did not finish: it writes none).
        timing = _timing(self.run_dir)
        self.wall_time: float | None = timing.get("total_s", self.manifest.get("wall_time_s"))
        self.stepping_time: float | None = timing.get("stepping_s")

    @cached_property
    def data(self):
        """run_analysis.reader.RunData: every signal on the control-step time base."""
        from run_analysis.reader import load_run
        return load_run(self.run_dir)

    def vehicle(self) -> QuadParams:
        """The plant's vehicle.

        Returns
        -------
        QuadParams
            As the run's params.yaml set it (kg, m, N s^2, ...).
        """
        from run_analysis.actuators import vehicle_of
        return vehicle_of(self.run_dir)


def _timing(run_dir: Path) -> dict[str, Any]:
    try:
        timing = json.loads((run_dir / "timing.json").read_text())
    except (OSError, ValueError):
        return {}
    return timing if isinstance(timing, dict) else {}


class Simulation(Signals):
    """A closed loop computed in this process (``quadsil.simulate``): no folder, no bag.

    ``manifest`` says what it was (``engine: simulate``, noise, controller, seed,
    duration, status: finished or diverged); ``wall_time`` is the s it took.
    """

    def __init__(self, data, wall_time: float, vehicle: QuadParams | None = None) -> None:
        self._data = data
        self.manifest: dict[str, Any] = data.manifest
        self.wall_time = wall_time
        self._vehicle = vehicle or QuadParams()

    def vehicle(self) -> QuadParams:
        """The plant's vehicle.

        Returns
        -------
        QuadParams
            As its scenario set it (kg, m, N s^2, ...).
        """
        return self._vehicle

    @property
    def data(self):
        """run_analysis.reader.RunData: every signal on the control-step time base."""
        return self._data


class Table:
    """A campaign's statistics: one row per (controller, noise, scale, injection, swept
    values, axis); out is the campaign folder, report its statistics.md, failed the
    count of runs that did not finish."""

    def __init__(self, out: Path, rows: list[dict[str, Any]], failed: int = 0) -> None:
        self.out = Path(out)
        self.rows = rows
        self.failed = failed

    @property
    def report(self) -> Path:
        """The statistics report: OUT/report/statistics.md."""
        return self.out / "report" / "statistics.md"

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self):
        return iter(self.rows)

    def __repr__(self) -> str:
        return f"Table({len(self.rows)} rows, {str(self.out)!r})"

    def to_dataframe(self):
        """The statistics rows as a pandas DataFrame.

        Returns
        -------
        pandas.DataFrame
            statistics.csv's columns, one row per (controller, noise, scale, injection, swept
            values, axis).
        """
        return _pandas().DataFrame(self.rows)

    def runs_frame(self, band: float | None = None, window: float | None = None):
        """Every run's step metrics, not only their statistics (``.to_parquet(path)`` of it
        with the ``parquet`` extra).

        Parameters
        ----------
        band : float, optional
            Settling band in percent of the step, as for ``Run.metrics`` (default 2).
        window : float, optional
            s each step is scored over, as for ``Run.metrics`` (default: each run's own).

        Returns
        -------
        pandas.DataFrame
            The rows of each run's ``metrics_frame`` (with its scale, injection and swept
            values, and its folder in ``run_dir``); a run that failed has none.
        """
        from run_analysis.runs import REPORTED, campaign_runs
        from run_analysis.tidy import metric_records, table_labels
        records = []
        for run_dir in campaign_runs(self.out):
            run = Run(run_dir)
            metrics = run.metrics(band, window) if run.status in REPORTED else []
            records += metric_records(metrics, {**table_labels(run.manifest),
                                                "run_dir": str(run_dir)})
        return _pandas().DataFrame(records)


def _pandas():
    """pandas, an optional extra: quadsil does not require it (to_csv needs nothing)."""
    return exports.optional("pandas", "pandas")

