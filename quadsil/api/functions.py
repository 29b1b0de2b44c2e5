"""The Python API's functions: run a scenario as the graph, simulate it in this
process, simulate many at once, and run a campaign (docs/api.md)."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

from quad_contract.runfolder import ENGINE_GRAPH, ENGINES, MANIFEST
from quad_contract import topics
from quadsil.errors import RunError
from quadsil.scenario import run_keys
from quadsil.api.checks import (CAMPAIGN_ENTRIES, PYTHON_NAMES, build_scenario,
                                check_domain, check_out_dir, check_run_arguments,
                                check_seconds, check_tags, check_wait, check_writable,
                                default_out, expect, is_number, is_path, params_mapping,
                                seed_list, sweep_points)
from quadsil.api.results import Run, Simulation, Table, load
from quadsil.scenario.files import Scenario, ScenarioError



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
    from quadsil.graph.run import run_scenario as run_graph  # rclpy is slow to import

    try:
        run_graph(scenario, Path(run_dir), wait=wait, progress=progress, domain_id=domain_id,
                  tags=dict(tags or {}))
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
    return Simulation(data, time.perf_counter() - began, scenario.plant_vehicle())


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
    seeds = seed_list(seeds)
    points = sweep_points(sweep)
    runs = []
    for point in points:
        merged = {**params_mapping(params), **dict(point)}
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
            out.append(Simulation(data, wall, scenario.plant_vehicle()))
        if progress:
            progress(len(out), len(runs))
    return out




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

    expect("spec", spec, is_path(spec) or isinstance(spec, Mapping),
            "a spec file path or a dict of its keys")
    expect("jobs", jobs, jobs is None or (isinstance(jobs, int) and not isinstance(jobs, bool)),
            "an integer")
    expect("out", out, out is None or is_path(out), "a folder path (str or Path)")
    expect("max_runs", max_runs, max_runs is None
            or (isinstance(max_runs, int) and not isinstance(max_runs, bool)), "an integer")
    expect("scheduler_timeout", scheduler_timeout,
            scheduler_timeout is None or is_number(scheduler_timeout), "a number of seconds")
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
