"""The researcher's Python API: run scenarios, load runs, run campaigns (docs/api.md).

    import quadsil
    run = quadsil.run("brown", "backstepping", duration=5, seed=3)
    run.metrics()              # step metrics, as `python -m run_analysis metrics`
    run.t, run.euler           # NumPy arrays, one row per control step
    quadsil.load(run.run_dir)  # the same object, any day later

``run`` starts the same multi-process graph as `run_scenario.py`; the CLI is a layer
over these functions. Bad input raises ValueError with the line the CLI prints; a run
that starts and does not finish raises RunError (its folder stays, for ``load``).
"""

from __future__ import annotations

import json
import math
import itertools
import os
import tempfile
import re
import time
from functools import cached_property
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from quad_contract.runfolder import ENGINE_GRAPH, ENGINES, MANIFEST, read_manifest, run_folder
from run_analysis.columns import ARRAYS, columns  # the arrays a Run hands on
from run_analysis.metrics import StepMetrics, band_from_percent
from quad_contract import topics
from quadsil.errors import RunError
from quadsil.graph import domains
from quadsil.scenario import run_keys
from quadsil.scenario.files import (SCENARIO_DIR, Scenario, ScenarioError, build,
                                    parse_param, parse_param_key, read_sections,
                                    refuse_run_naming)
from quad_contract.stepping import WALLCLOCK

NOISE_LEVELS = {topics.OUR_NOISE_LEVEL: None,
                "as_printed": SCENARIO_DIR / "noise_levels" / "as_printed.yaml"}
TAG_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*$")
NAME_MAX, PATH_MAX = 255, 4095  # bytes, Linux
TAG_TEXT_MAX = 1000   # characters of a tag's text: a label, which every report repeats
WAIT_MAX = 86_400.0   # s of wall time a run may be told to wait: a day
CAMPAIGN_ENTRIES = ("runs", "report")   # what a campaign makes in its folder


class ArgumentError(ScenarioError):
    """An argument of the Python API of the wrong kind (a ValueError, one line, in the
    API's own terms: the argument's name, what it takes, what it got)."""


# How each argument is spelled where it was given, so that an error speaks the caller's
# terms: the Python API's keywords here, the command line's flags in the CLI.
PYTHON_NAMES = {"params": "params entry ", "params_key": "params key ", "clock": "clock=",
                "real_time_factor": "real_time_factor=", "tags": "tags: ", "out": "out=",
                "domain_id": "domain_id=", "wait": "wait=", "jobs": "jobs=",
                "noise_level": "noise_level=", "engine": "engine=",
                "scheduler_timeout": "scheduler_timeout="}
CLI_NAMES = {"params": "--param ", "params_key": "--param ", "clock": "--clock ",
             "real_time_factor": "--real-time-factor ", "tags": "--tag ", "out": "--out ",
             "domain_id": "--domain-id ", "wait": "--wait ", "jobs": "--jobs ",
             "noise_level": "--noise-level ", "engine": "--engine ",
             "scheduler_timeout": "--scheduler-timeout "}


def _is_path(value: Any) -> bool:
    return isinstance(value, (str, os.PathLike)) and not isinstance(value, bytes)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _expect(name: str, value: Any, ok: bool, takes: str) -> None:
    if not ok:
        shown = repr(value) if len(repr(value)) <= 60 else repr(value)[:57] + "..."
        raise ArgumentError(f"{name}: expected {takes}, got {shown} ({type(value).__name__})")


def check_run_arguments(noise: Any, controller: Any, duration: Any, seed: Any, params: Any,
                        scenario_files: Any, *, out: Any = None, tags: Any = None,
                        wait: Any = 60.0, domain_id: Any = None, progress: Any = None,
                        check: Any = True) -> None:
    """The kinds of quadsil.run's arguments, before their values are checked."""
    _expect("noise", noise, isinstance(noise, str) and bool(noise), "a noise name such as 'brown'")
    _expect("controller", controller, isinstance(controller, str) and bool(controller),
            "a controller name such as 'backstepping' or 'package.module:Class'")
    _expect("duration", duration, duration is None or _is_number(duration), "seconds (a number)")
    _expect("seed", seed, seed is None or (isinstance(seed, int) and not isinstance(seed, bool)),
            "an integer")
    _expect("params", params, isinstance(params, Mapping) and all(isinstance(k, str) for k in params)
            or isinstance(params, (list, tuple)) and all(isinstance(t, str) for t in params),
            "{'NODE:NAME': value} or a list of 'NODE:NAME=VALUE' strings")
    _expect("scenario_files", scenario_files, isinstance(scenario_files, (list, tuple))
            and all(_is_path(f) for f in scenario_files), "a list of file paths")
    _expect("out", out, out is None or _is_path(out), "a folder path (str or Path)")
    _expect("tags", tags, tags is None or isinstance(tags, Mapping), "a dict of labels")
    _expect("wait", wait, _is_number(wait), "seconds (a number)")
    _expect("domain_id", domain_id, domain_id is None
            or (isinstance(domain_id, int) and not isinstance(domain_id, bool)), "an integer")
    _expect("progress", progress, progress is None or callable(progress),
            "a function taking one str, or None")
    _expect("check", check, isinstance(check, bool), "True or False")   # "yes" was taken


def build_scenario(noise: str, controller: str, *, duration: float | None = None,
                   seed: int | None = None, params: Mapping[str, Any] | Iterable[str] = (),
                   scenario_files: Iterable[Path | str] = (), clock: str | None = None,
                   real_time_factor: float | None = None, noise_level: str = topics.OUR_NOISE_LEVEL,
                   names: Mapping[str, str] = PYTHON_NAMES) -> Scenario:
    """The scenario of one run, every value checked, without running it.

    Parameters
    ----------
    noise, controller, duration, seed, scenario_files, clock, real_time_factor, noise_level
        As for ``run``.
    params : dict or list of str, optional
        {"NODE:NAME": value} or ["NODE:NAME=VALUE", ...] (VALUE as YAML); e.g.
        {"quad_plant:mass": 0.78} changes the plant's mass only (a model mismatch).
    names : dict, optional
        How errors spell the arguments (PYTHON_NAMES, or the CLI's flags).

    Returns
    -------
    quadsil.scenario.files.Scenario
        Every node's parameters, as its params.yaml will hold them.

    Raises
    ------
    ValueError
        One line naming the bad value and what it takes.
    """
    if noise_level not in NOISE_LEVELS:
        raise ScenarioError(f"noise level {noise_level!r}: expected "
                                      f"{', '.join(NOISE_LEVELS)}")
    overrides = parse_params(params, names)
    refuse_run_naming(overrides, names["params"].strip(" =:"))
    for path in scenario_files:
        refuse_run_naming(read_sections(Path(path)), str(path))
    if real_time_factor is not None and clock != WALLCLOCK:
        raise ScenarioError(f"{names['real_time_factor']}{real_time_factor:g}: "
                                      f"only with {names['clock']}{WALLCLOCK}")
    level = [NOISE_LEVELS[noise_level]] if NOISE_LEVELS[noise_level] else []
    return build(noise, controller, overrides, level + [Path(f) for f in scenario_files],
                           named={run_keys.DURATION: duration, run_keys.SEED: seed,
                                  run_keys.CLOCK_MODE: clock,
                                  run_keys.REAL_TIME_FACTOR: real_time_factor})


def parse_params(params: Mapping[str, Any] | Iterable[str],
                 names: Mapping[str, str] = PYTHON_NAMES) -> dict[str, dict[str, Any]]:
    """{"NODE:NAME": value} or ["NODE:NAME=VALUE"] to scenario overrides {node: {name: value}}."""
    out: dict[str, dict[str, Any]] = {}
    if isinstance(params, Mapping):
        items = [(*parse_param_key(key, names["params_key"].rstrip()), value)
                 for key, value in params.items()]
    else:
        items = [parse_param(text, names["params"].rstrip()) for text in params]
    for section, name, value in items:
        out.setdefault(section, {})[name] = value
    return out


def check_tags(tags: Mapping[str, Any], names: Mapping[str, str] = PYTHON_NAMES) -> dict[str, Any]:
    """Manifest labels: names for keys, finite numbers, booleans or text for values."""
    for key, value in tags.items():
        if isinstance(value, str) and len(value) > TAG_TEXT_MAX:
            raise ScenarioError(f"{names['tags']}{key}=...: a text of {len(value)} "
                                          f"characters; a tag holds at most {TAG_TEXT_MAX}")
        finite = not isinstance(value, float) or math.isfinite(value)
        if not (isinstance(key, str) and TAG_KEY.match(key)
                and isinstance(value, (str, int, float, bool)) and finite):
            raise ScenarioError(f"{names['tags']}{key}={value!r}: expected KEY=VALUE, "
                                          f"KEY a name (letters, digits, _), VALUE a finite "
                                          f"number, true/false or text")
    if topics.NOISE_LEVEL_TAG in tags:
        raise ScenarioError(f"{names['tags']}{topics.NOISE_LEVEL_TAG}: set by "
                                      f"{names['noise_level'].strip()}")
    return dict(tags)


def default_out(noise: str, controller: str, seed: int) -> Path:
    """runs/NOISE_CONTROLLER_seedN_TIME_PID in the current folder."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    kind = "campaign_" if "all" in (noise, controller) else ""
    return Path.cwd() / "runs" / f"{kind}{noise}_{controller}_seed{seed}_{stamp}_{os.getpid()}"


def check_out_dir(path: Path, names: Mapping[str, str] = PYTHON_NAMES) -> None:
    """A folder that can be created and does not exist yet; ValueError (one line) if not."""
    control = sorted({c for c in str(path) if ord(c) < 32 or ord(c) == 127})
    if control:   # a newline or a tab in a folder name breaks every line that names it
        raise ScenarioError(f"output folder {str(path)!r}: a control character "
                                      f"({', '.join(map(repr, control))}) in its name")
    too_long = [part for part in path.parts if len(os.fsencode(part)) > NAME_MAX]
    if too_long or len(os.fsencode(str(path.absolute()))) > PATH_MAX:
        what = (f"its name {too_long[0][:40]}... is longer than {NAME_MAX} bytes" if too_long
                else f"the path is longer than {PATH_MAX} bytes")
        raise ScenarioError(f"output folder {str(path)[:80]}... cannot be created: {what}")
    if path.exists() or path.is_symlink():  # a dangling symlink or a loop exists too
        raise ScenarioError(f"output folder {path} exists already; choose another "
                                      f"{names['out'].strip()}")
    check_writable(path)


def check_writable(path: Path) -> None:
    """A folder that exists and can be written in, or can be created; ValueError if not."""
    parent = path
    while not parent.exists():
        parent = parent.parent
    verb = "written in" if parent == path else "created"
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise ScenarioError(f"output folder {path} cannot be {verb}: "
                                      f"{parent} is not a writable folder")
    try:   # root passes access() where mkdir still fails (/sys, a read-only mount)
        os.rmdir(tempfile.mkdtemp(prefix=".quadsil-probe-", dir=parent))
    except OSError as err:
        raise ScenarioError(f"output folder {path} cannot be {verb}"
                                      f"{'' if parent == path else f' in {parent}'}: "
                                      f"{(err.strerror or str(err)).lower()}") from None


def check_domain(domain_id: int | None, names: Mapping[str, str] = PYTHON_NAMES) -> None:
    if domain_id is not None and domain_id not in domains.DOMAIN_RANGE:
        raise ScenarioError(f"{names['domain_id']}{domain_id}: expected "
                                      f"{domains.DOMAIN_RANGE_TEXT}")


def check_wait(wait: float, names: Mapping[str, str] = PYTHON_NAMES) -> None:
    check_seconds("wait", wait, names)


def check_seconds(key: str, value: float, names: Mapping[str, str] = PYTHON_NAMES) -> None:
    """A span of wall time in s: > 0 and at most WAIT_MAX (a day), else the one line naming
    it (names[key]); 1e308 was taken, and Python's own waits stop at a few hundred years."""
    if not 0 < value <= WAIT_MAX:
        raise ScenarioError(f"{names[key]}{value:g}: expected a number > 0 and "
                                      f"at most {WAIT_MAX:g} s (a day)")


def run(noise: str, controller: str, *, duration: float | None = None, seed: int | None = None,
        params: Mapping[str, Any] | Iterable[str] = (), scenario_files: Iterable[Path | str] = (),
        clock: str | None = None, real_time_factor: float | None = None,
        noise_level: str = topics.OUR_NOISE_LEVEL, out: Path | str | None = None,
        tags: Mapping[str, Any] | None = None, wait: float = 60.0,
        domain_id: int | None = None, progress: Callable[[str], None] | None = None,
        check: bool = True) -> "Run":
    """Run one scenario as separate ROS 2 processes and return the run.

    Parameters
    ----------
    noise : str
        A noise scenario: white, pink, brown, blue, purple or none.
    controller : str
        pid, lyapunov, backstepping, external (a node of yours joins), px4, betaflight, or
        a plug-in law package.module:Class.
    duration : float, optional
        Simulated s of the run (default the scenario's, 20).
    seed : int, optional
        The noise's seed (default 0).
    params : dict or list of str, optional
        {"NODE:NAME": value} or ["NODE:NAME=VALUE", ...], as ``-p``.
    scenario_files : list of path, optional
        Parameter files of yours, on top of the scenario's.
    clock : str, optional
        lockstep (default), stepped or wallclock.
    real_time_factor : float, optional
        Wallclock only: simulated s per wall s (1 by default, at most 10).
    noise_level : str, optional
        ours (default) or as_printed (docs/noise.md).
    out : path, optional
        The run folder to create (default runs/NOISE_CONTROLLER_seedN_TIME_PID).
    tags : dict, optional
        Labels kept in the manifest.
    wait : float, optional
        s to wait for a controller from outside (external, px4).
    domain_id : int, optional
        The ROS_DOMAIN_ID to use (default: a free one, leased).
    progress : callable, optional
        Gets each progress line (``print`` shows them).
    check : bool, optional
        Raise RunError when the run does not finish (default); False returns it anyway.

    Returns
    -------
    Run
        The ended run, its folder and bag.

    Raises
    ------
    ValueError
        Bad input, one line, before anything starts (ArgumentError for a wrong kind).
    RunError
        The run started and did not finish (with ``check``); ``err.run_dir`` is its folder.
    """
    check_run_arguments(noise, controller, duration, seed, params, scenario_files, out=out,
                        tags=tags, wait=wait, domain_id=domain_id, progress=progress,
                        check=check)
    scenario = build_scenario(noise, controller, duration=duration, seed=seed, params=params,
                              scenario_files=scenario_files, clock=clock,
                              real_time_factor=real_time_factor, noise_level=noise_level)
    run_dir = Path(out) if out is not None else default_out(
        noise, controller, scenario.named(run_keys.SEED))
    check_out_dir(run_dir)
    check_domain(domain_id)
    check_wait(wait)
    labels = {**check_tags(tags or {}), topics.NOISE_LEVEL_TAG: noise_level}
    return run_scenario(scenario, run_dir, wait=wait, domain_id=domain_id, tags=labels,
                        progress=progress, check=check)


def run_scenario(scenario: Scenario, run_dir: Path, *, wait: float = 60.0,
                 domain_id: int | None = None, tags: Mapping[str, Any] | None = None,
                 progress: Callable[[str], None] | None = None, check: bool = True) -> "Run":
    """Run a scenario built by build_scenario into run_dir (which must not exist)."""
    from quadsil.graph import forked_run, forking
    from quadsil.graph import orchestrator  # after the checks: rclpy is slow to import

    # In a child where this process may fork, so that no DDS thread stays here (forked_run).
    execute = forked_run.execute if forking.fork_is_safe() else orchestrator.execute
    try:
        execute(scenario, Path(run_dir), connect_timeout=wait, progress=progress,
                domain_id_wanted=domain_id, tags=dict(tags or {}))
    except RunError:
        if check or not (Path(run_dir) / MANIFEST).is_file():
            raise
        return load(run_dir)
    return load(run_dir)


def simulate(noise: str, controller: str, *, duration: float | None = None,
             seed: int | None = None, params: Mapping[str, Any] | Iterable[str] = (),
             scenario_files: Iterable[Path | str] = (),
             noise_level: str = topics.OUR_NOISE_LEVEL) -> Simulation:
    """The same closed loop as ``run``, computed in this process: no ROS, no bag, no folder.

    Parameters
    ----------
    noise, controller, duration, seed, params, scenario_files, noise_level
        As for ``run``: duration in s of simulated time, params ``{"NODE:NAME": value}``.

    Returns
    -------
    Simulation
        The arrays, ``metrics()``, ``columns()``, ``to_dataframe()`` of a ``Run``.

    Notes
    -----
    The plant core, the law and the noise stream are the graph's, through the same
    lockstep rule: a lockstep run of the graph gives the same arrays to 1e-9 (the state
    goes through a quaternion on the wire; tests/test_simulate.py). It runs the lockstep
    clock and actuator noise only; an external controller, a flight stack, another
    clock or sensor noise raise ValueError: those are the graph's (``run``).
    """
    from quadsil.engines.closed_loop import simulate_scenario

    check_run_arguments(noise, controller, duration, seed, params, scenario_files)
    scenario = build_scenario(noise, controller, duration=duration, seed=seed, params=params,
                              scenario_files=scenario_files, noise_level=noise_level)
    began = time.perf_counter()
    data = simulate_scenario(scenario)
    data.manifest["tags"] = {topics.NOISE_LEVEL_TAG: noise_level}
    return Simulation(data, time.perf_counter() - began)


def simulate_batch(noise: str, controller: str, *, seeds: Iterable[int] = (0,),
                   sweep: Mapping[str, Iterable[Any]] | None = None,
                   duration: float | None = None,
                   params: Mapping[str, Any] | Iterable[str] = (),
                   scenario_files: Iterable[Path | str] = (),
                   noise_level: str = topics.OUR_NOISE_LEVEL,
                   progress: Callable[[int, int], None] | None = None) -> list[Simulation]:
    """``simulate`` of many runs at once, as arrays: every seed at every sweep point.

    Parameters
    ----------
    noise, controller, duration, params, scenario_files, noise_level
        As for ``simulate``, shared by every run.
    seeds : iterable of int
        The runs' seeds (each >= 0, each once).
    sweep : dict, optional
        {"NODE:NAME": [values]}: every combination of the values is a point, as a
        campaign's ``sweep``; e.g. {"quad_plant:mass": [0.5, 0.65, 0.8]}.
    progress : callable, optional
        progress(runs done, runs in all), after each chunk (batch.chunk_size runs).

    Returns
    -------
    list of Simulation
        For each point (in the sweep's order), each seed; each run equals ``simulate``'s
        of its scenario to 1e-9 (tests/test_batch.py), its tags name its point. Every run
        is held in memory (about 0.5 MB for 20 s): for thousands, ``campaign(engine="batch")``
        writes each to its folder instead.

    Raises
    ------
    ValueError
        Bad input (one line), before any run; what only the graph runs, as ``simulate``.
    Exception
        The first failed run's error (a plug-in law that raised, a non-finite command),
        with a note naming the run.
    """
    from quadsil.engines.batch import chunk_size, simulate_scenarios
    from quadsil.engines.closed_loop import check_simulable

    check_run_arguments(noise, controller, duration, None, params, scenario_files,
                        progress=progress)
    seeds = _seed_list(seeds)
    points = _sweep_points(sweep)
    runs = []
    for point in points:
        merged = {**_params_mapping(params), **dict(point)}
        for seed in seeds:
            scenario = build_scenario(noise, controller, duration=duration, seed=seed,
                                      params=merged, scenario_files=scenario_files,
                                      noise_level=noise_level)
            check_simulable(scenario)
            runs.append((scenario, {topics.NOISE_LEVEL_TAG: noise_level, **dict(point)}))
    out: list[Simulation] = []
    size = chunk_size(runs[0][0])
    for start in range(0, len(runs), size):
        chunk = runs[start:start + size]
        began = time.perf_counter()
        results = simulate_scenarios([scenario for scenario, _ in chunk])
        wall = (time.perf_counter() - began) / len(chunk)
        for (scenario, tags), data in zip(chunk, results):
            if isinstance(data, Exception):
                data.add_note(f"in the batch's run of seed {scenario.named(run_keys.SEED)}, "
                              f"tags {tags}")
                raise data
            data.manifest["tags"] = tags
            out.append(Simulation(data, wall))
        if progress:
            progress(len(out), len(runs))
    return out


def _seed_list(seeds: Any) -> list[int]:
    _expect("seeds", seeds, isinstance(seeds, Iterable) and not isinstance(seeds, (str, bytes)),
            "an iterable of integers >= 0")
    seeds = list(seeds)
    _expect("seeds", seeds, bool(seeds) and all(
        isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)
        and len(set(seeds)) == len(seeds), "distinct integers >= 0, at least one")
    return seeds


def _sweep_points(sweep: Any) -> list[tuple[tuple[str, Any], ...]]:
    """Every combination of a sweep's values: ((NODE:NAME, value), ...) each."""
    _expect("sweep", sweep, sweep is None or isinstance(sweep, Mapping)
            and all(isinstance(k, str) and isinstance(v, (list, tuple)) and v
                    for k, v in sweep.items()),
            "{'NODE:NAME': [values, ...]}")
    if not sweep:
        return [()]
    return [tuple(zip(sweep, values)) for values in itertools.product(*sweep.values())]


def _params_mapping(params: Mapping[str, Any] | Iterable[str]) -> dict[str, Any]:
    """params as {"NODE:NAME": value}, whichever form it was given in."""
    if isinstance(params, Mapping):
        return dict(params)
    return {f"{section}:{name}": value for section, values in parse_params(params).items()
            for name, value in values.items()}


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
    _expect("run_dir", run_dir, _is_path(run_dir), "a run folder path (str or Path)")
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

    def metrics(self, band: float | None = None) -> list[StepMetrics]:
        """Step metrics of every step on every axis.

        Parameters
        ----------
        band : float, optional
            Settling band in percent of the step, 0.5 to 50 (default 2, the paper's).

        Returns
        -------
        list of run_analysis.metrics.StepMetrics
            One per step per axis, in seconds, percent and the axis's units.
        """
        from run_analysis.metrics import run_metrics
        return run_metrics(self.data, band=band_from_percent(band, "band"))

    def metrics_frame(self, band: float | None = None):
        """The step metrics as a tidy pandas DataFrame (run_analysis.tidy).

        Parameters
        ----------
        band : float, optional
            Settling band in percent of the step, as for ``metrics`` (default 2).

        Returns
        -------
        pandas.DataFrame
            One row per step of each degree of freedom (column ``dof``), every metric a column
            with its unit in its name (``rise_time_s``, ``overshoot_pct``, ...), and the run's
            labels (controller, noise, noise_level, seed, engine, status).
        """
        from run_analysis.tidy import metric_records, run_labels
        return _pandas().DataFrame(metric_records(self.metrics(band), run_labels(self.manifest)))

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
        if not isinstance(path, (str, Path)):
            raise ArgumentError(f"to_csv path: expected a file path, got {path!r}")
        if Path(path).is_dir():   # np.savetxt raised IsADirectoryError
            raise ArgumentError(f"to_csv path {str(path)!r} is a folder: give a file in it, "
                                f"e.g. {str(Path(path) / 'run.csv')!r}")
        columns = self.columns()
        table = np.column_stack(list(columns.values()))
        np.savetxt(path, table, delimiter=",", header=",".join(columns), comments="",
                   fmt="%.9g")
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

    def __init__(self, data, wall_time: float) -> None:
        self._data = data
        self.manifest: dict[str, Any] = data.manifest
        self.wall_time = wall_time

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

    def runs_frame(self, band: float | None = None):
        """Every run's step metrics, not only their statistics.

        Parameters
        ----------
        band : float, optional
            Settling band in percent of the step, as for ``Run.metrics`` (default 2).

        Returns
        -------
        pandas.DataFrame
            The rows of each run's ``metrics_frame`` (with its scale, injection and swept
            values, and its folder in ``run_dir``); a run that failed has none.
        """
        from run_analysis.tidy import metric_records, run_labels
        records = []
        for run_dir in sorted((self.out / "runs").iterdir()):
            if (run_dir / MANIFEST).is_file():
                run = Run(run_dir)
                metrics = run.metrics(band) if run.status in ("finished", "diverged") else []
                records += metric_records(metrics, {**run_labels(run.manifest),
                                                    "run_dir": str(run_dir)})
        return _pandas().DataFrame(records)


def _pandas():
    """pandas, an optional extra: quadsil does not require it (to_csv needs nothing)."""
    try:
        import pandas
    except ImportError:
        raise ImportError("this needs pandas, which quadsil does not require: "
                          "pip install pandas") from None
    return pandas


def campaign_out(spec: Path | str | Mapping[str, Any]) -> Path:
    """A campaign's default folder: runs/campaign_SPEC in the current folder."""
    name = "campaign" if isinstance(spec, Mapping) else Path(spec).stem
    return Path.cwd() / "runs" / f"campaign_{name}"


def campaign(spec: Path | str | Mapping[str, Any], *, out: Path | str | None = None,
             jobs: int | None = None, scheduler: str | None = None, shared_out: bool = False,
             retry_failed: bool = False, progress: Callable[[str], None] | None = None,
             max_runs: int | None = None, engine: str = ENGINE_GRAPH,
             scheduler_timeout: float | None = None,
             names: Mapping[str, str] = PYTHON_NAMES) -> Table:
    """Run a campaign and return its statistics.

    Parameters
    ----------
    spec : path or dict
        A campaign file (docs/campaigns.md), or the same keys as a dict.
    out : path, optional
        The campaign folder (default runs/campaign_SPEC); runs finished there are skipped.
    jobs : int, optional
        Runs at once on this machine (default: the core count).
    scheduler : str, optional
        A Dask scheduler's address (tcp://HOST:PORT) instead of this machine.
    shared_out : bool, optional
        With scheduler: the workers write into out themselves (a shared file system);
        by default each returns its run folders.
    retry_failed : bool, optional
        Rerun the runs that failed before.
    progress : callable, optional
        Gets each progress line.
    max_runs : int, optional
        The most runs the spec may mean (default 5000); a larger one is refused.
    engine : {"graph", "simulate", "batch"}, optional
        What runs each run: "graph" (default), the ROS 2 graph with a bag per run, the
        reference for a report; "simulate", the same closed loop in one process
        (``simulate``: lockstep, actuator noise, no ROS), for exploratory sweeps; or
        "batch", simulate's runs computed many at once as arrays (each equal to
        simulate's to 1e-9), for thousands of seeds. A campaign folder holds the runs
        of one engine.
    scheduler_timeout : float, optional
        With scheduler: wall-clock seconds to wait for it to answer (default
        ``backends.SCHEDULER_TIMEOUT``, 10 s) before the campaign is refused.
    names : dict, optional
        How errors spell the arguments (PYTHON_NAMES, or the CLI's flags).

    Returns
    -------
    Table
        The statistics (one row per controller, noise, scale, injection, swept values and
        axis); ``runs_frame()`` has every run's metrics. The report is in OUT/report.
    """
    from run_analysis.statistics import build_statistics_report
    from quadsil.campaigns import backends, campaign_spec
    from quadsil.campaigns import driver

    _expect("spec", spec, _is_path(spec) or isinstance(spec, Mapping),
            "a spec file path or a dict of its keys")
    _expect("jobs", jobs, jobs is None or (isinstance(jobs, int) and not isinstance(jobs, bool)),
            "an integer")
    _expect("out", out, out is None or _is_path(out), "a folder path (str or Path)")
    _expect("max_runs", max_runs, max_runs is None
            or (isinstance(max_runs, int) and not isinstance(max_runs, bool)), "an integer")
    _expect("scheduler_timeout", scheduler_timeout,
            scheduler_timeout is None or _is_number(scheduler_timeout), "a number of seconds")
    if scheduler_timeout is not None:
        check_seconds("scheduler_timeout", scheduler_timeout, names)
    if engine not in ENGINES:
        raise ScenarioError(f"{names['engine']}{engine!r}: expected one of "
                                      f"{', '.join(ENGINES)}")
    loaded = campaign_spec.load_spec(spec, campaign_spec.MAX_RUNS if max_runs is None else max_runs,
                                     engine)
    jobs = (os.cpu_count() or 1) if jobs is None else jobs
    if jobs < 1:
        raise ScenarioError(f"{names['jobs']}{jobs}: expected 1 or more")
    out = Path(out) if out is not None else campaign_out(spec)
    if (out.exists() or out.is_symlink()) and not out.is_dir():
        raise ScenarioError(f"{names['out']}{out}: exists and is not a folder; "
                                      f"choose another")
    check_writable(out)  # a read-only file system gave an OSError traceback
    foreign = sorted(p.name for p in out.iterdir() if p.name not in CAMPAIGN_ENTRIES) \
        if out.is_dir() else []
    if foreign:   # a campaign wrote runs/ and report/ into any folder, and said nothing
        raise ScenarioError(f"{names['out']}{out}: a folder no campaign made (it "
                                      f"holds {', '.join(foreign[:3])}"
                                      f"{', ...' if len(foreign) > 3 else ''}); choose a new "
                                      f"or empty folder")
    backend = (backends.DaskCluster(scheduler, shared_out,
                                    scheduler_timeout or backends.SCHEDULER_TIMEOUT) if scheduler
               else backends.LocalPool(jobs))
    try:
        counts = driver.run_campaign(loaded, out, backend, retry_failed,
                                        progress=progress or (lambda text: None))
    finally:
        if scheduler:
            backend.close()
    _, rows = build_statistics_report(out, loaded.band)
    return Table(out, rows, counts["failed"])
