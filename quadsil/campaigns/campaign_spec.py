"""A campaign spec: its file read and checked, before any run starts, and the runs it
means (controllers x noises x scales x injections x sweep points x seeds), each built
as data (a RunTask)."""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence
from run_analysis.metrics import DEFAULT_BAND, band_from_percent
from quad_contract import topics
from quad_contract.runfolder import ARRAY_ENGINES, ENGINE_GRAPH, ENGINES
from quadsil.scenario import run_keys
from quadsil.scenario.files import (NODE_SPECS, SHARED, Scenario, ScenarioError, build,
                                    controller_reads, parse_param, read_yaml_file,
                                    refuse_run_naming)
from quadsil.campaigns.task import RunTask


INJECTIONS = ("actuator", "sensor", "both")


# What a sweep may not set: the spec's own keys set them for every run.
SET_BY_SPEC = {f"{topics.NOISE_NODE}:seed": "seeds", f"{topics.NOISE_NODE}:injection": "injections",
               f"{SHARED}:duration": "duration", f"{topics.NOISE_NODE}:power": "scales"}


@dataclass(frozen=True)
class RunSpec:
    controller: str
    noise: str
    scale: float
    injection: str
    seed: int
    point: tuple[tuple[str, Any], ...] = ()  # the swept parameters' values: (NODE:NAME, value)

    @property
    def name(self) -> str:
        swept = "".join(f"_{coordinate_text(key, value)}" for key, value in self.point)
        return (f"{self.controller}_{self.noise}_x{self.scale:g}_{self.injection}{swept}"
                f"_seed{self.seed}")


def coordinate_text(key: str, value: Any) -> str:
    """A swept coordinate as a folder name takes it: quad_plant.mass=0.52."""
    node, _, name = key.partition(":")
    node = "shared" if node == SHARED else node
    text = json.dumps(value, separators=(",", ":")) if isinstance(value, list) else (
        f"{value:g}" if isinstance(value, float) else str(value))
    return f"{node}.{name}={text}".replace("/", "_")


@dataclass
class CampaignSpec:
    path: Path
    controllers: list[str]
    noises: list[str]
    scales: list[float]
    injections: list[str]
    seeds: list[int]
    duration: float
    band: float = DEFAULT_BAND  # a fraction; the spec's band: is in percent
    params: dict[str, dict[str, Any]] = field(default_factory=dict)  # overrides, parsed once
    sweep: dict[str, list[Any]] = field(default_factory=dict)  # NODE:NAME -> its values
    engine: str = ENGINE_GRAPH  # what runs each run: the graph, simulate or batch (in-process)
    _built: dict = field(default_factory=dict, repr=False, compare=False)  # run name -> Scenario
    _seedless: dict = field(default_factory=dict, repr=False, compare=False)  # see _scenario

    @property
    def swept(self) -> list[str]:
        return list(self.sweep)

    def runs(self) -> list[RunSpec]:
        points = [tuple(zip(self.sweep, values)) for values in
                  itertools.product(*self.sweep.values())]
        return [RunSpec(c, n, s, i, seed, point) for c in self.controllers for n in self.noises
                for s in self.scales for i in self.injections for point in points
                for seed in self.seeds]

    def task(self, run: RunSpec, run_dir: Path) -> RunTask:
        """The run as data: its scenario built and checked here (once: load_spec built
        every run's to check it), with the noise scaled."""
        if run.name not in self._built:   # a run's name is its coordinates (a list is unhashable)
            self._built[run.name] = self._scenario(run)
        return RunTask(self._built[run.name], str(run_dir),
                       {"scale": run.scale, "injection": run.injection, **dict(run.point)},
                       engine=self.engine)

    def _scenario(self, run: RunSpec) -> Scenario:
        """The run's scenario: built and checked once for its coordinates but the seed (a
        run's build costs 2 ms, 1 s of robustness.yaml's 450), then the seed set, checked
        as its node's parameter. Equal to build_run's (tests/test_campaign_spec.py)."""
        key = (run.controller, run.noise, run.scale, run.injection, repr(run.point))
        if key not in self._seedless:
            self._seedless[key] = self.build_run(run)
        return self._seedless[key].seeded(run.seed)

    def build_run(self, run: RunSpec) -> Scenario:
        """The run's scenario built and checked from its files and overrides, seed and all."""
        overrides = {section: dict(values) for section, values in self.params.items()}
        for key, value in run.point:
            section, _, name = key.partition(":")
            overrides.setdefault(section, {})[name] = value
        overrides.setdefault(topics.NOISE_NODE, {})["injection"] = run.injection
        scenario = build(run.noise, run.controller, overrides,
                                   named={run_keys.DURATION: self.duration, run_keys.SEED: run.seed})
        scenario = scaled_noise(scenario, run.scale)
        if self.engine in ARRAY_ENGINES:
            from quadsil.engines.closed_loop import check_simulable
            check_simulable(scenario)
        return scenario


def scaled_noise(scenario: Scenario, scale: float) -> Scenario:
    """A copy of scenario with the noise RMS of every channel times scale (power: scale^2)."""
    louder = {}
    for name in ("power", "sensor_power"):
        value = [p * scale ** 2 for p in scenario.value(topics.NOISE_NODE, name)]
        try:
            louder[name] = NODE_SPECS[topics.NOISE_NODE][name].check(value)
        except ValueError as err:
            raise ScenarioError(f"scale {scale:g}: {topics.NOISE_NODE}: {name}: "
                                          f"{err}") from None
    return scenario.updated({topics.NOISE_NODE: louder})


def _list(data: dict, key: str, path: Path, kind: str) -> list:
    """A non-empty list without repeats; kind 'name' (text) or 'number' (finite, not a bool)."""
    value = data.get(key)

    def fits(v: Any) -> bool:
        if kind == "name":
            return isinstance(v, str) and bool(v)
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

    if not isinstance(value, list) or not value or not all(fits(v) for v in value):
        raise ScenarioError(f"{path}: {key}: expected a non-empty list of "
                                      f"{'names' if kind == 'name' else 'finite numbers'}, "
                                      f"got {value!r}")
    repeated = sorted({str(v) for v in value if value.count(v) > 1})
    if repeated:  # the second run of the same name was refused, and the campaign said finished
        raise ScenarioError(f"{path}: {key}: {', '.join(repeated)} given twice")
    return value


def _seeds(data: dict, path: Path) -> range | list[int]:
    """seeds: N (seeds 0..N-1, as a range: a count too large to run is refused by how many
    runs it means, not by the memory its list would take) or a list of distinct integers >= 0."""
    seeds = data.get("seeds")
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            raise ScenarioError(f"{path}: seeds: expected a count >= 1 or a list of "
                                          f"seeds, got {seeds}")
        return range(seeds)
    values = _list(data, "seeds", path, "number")
    if not all(isinstance(v, int) and v >= 0 for v in values):
        raise ScenarioError(f"{path}: seeds: expected integers >= 0, got {values}")
    return values


def _sweep(data: dict, path: Path, controllers: list[str], noise: str,
           params: dict[str, dict[str, Any]]) -> dict[str, list[Any]]:
    """sweep: {NODE:NAME: [values]}: each key a known parameter, each list non-empty, of one
    type, without repeats, and every value in the parameter's range, with the spec's
    params (a turbulence needs the drag and the wind that params set)."""
    sweep = data.get("sweep") or {}
    if not isinstance(sweep, dict):
        raise ScenarioError(f"{path}: sweep: expected NODE:NAME: [values, ...], "
                                      f"got {sweep!r}")
    for key, values in sweep.items():
        where = f"{path}: sweep: {key}"
        if key in SET_BY_SPEC:
            raise ScenarioError(f"{where}: set by the spec's {SET_BY_SPEC[key]}: key")
        section, sep, name = str(key).partition(":")
        refuse_run_naming({section: {name: None}}, f"{path}: sweep")
        if not (sep and section and name):
            raise ScenarioError(f"{where}: expected NODE:NAME (NODE one of "
                                          f"{', '.join([SHARED, *NODE_SPECS])})")
        if not isinstance(values, list) or not values:
            raise ScenarioError(f"{where}: expected a non-empty list of values, "
                                          f"got {values!r}")
        kinds = {_kind(v) for v in values}
        if len(kinds) > 1:
            raise ScenarioError(f"{where}: values of mixed types {values!r}; give "
                                          f"all numbers, all lists or all names")
        if len({json.dumps(v) for v in values}) < len(values):
            raise ScenarioError(f"{where}: a value is given twice in {values!r}")
        for value, controller in itertools.product(values, controllers):
            with_value = {**params, section: {**params.get(section, {}), name: value}}
            try:
                build(noise, controller, with_value)
            except ScenarioError as err:
                text = str(err).replace("command line: ", "", 1)
                raise ScenarioError(f"{path}: sweep: {text}") from None
    return {str(k): list(v) for k, v in sweep.items()}


def _refuse_unread(path: Path, where: str, keys: list[tuple[str, str]],
                   controllers: list[str]) -> None:
    """A controller key that none of the campaign's controllers reads: its runs would be
    labelled with a coordinate that changed nothing (a pid gain swept over backstepping)."""
    for section, name in keys:
        if section != topics.CONTROLLER_NODE:
            continue
        reads = [controller_reads(c, name) for c in controllers]
        if not any(r is None or r for r in reads):
            raise ScenarioError(
                f"{path}: {where}: {section}:{name}: none of this campaign's controllers "
                f"({', '.join(controllers)}) reads it")


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, (int, float)):
        return "number"
    return type(value).__name__


MAX_SCALE = 1e3            # noise scales: a thousand times the scenario's rms at most


MAX_RUNS = 5000            # a campaign beyond this needs max_runs (--max-runs) to say so


# Controllers a campaign cannot run by itself: their controller joins from outside.
NAME_MAX = 255  # bytes of a file name (a run's folder), on Linux's file systems
NEEDS_OUTSIDE = (topics.EXTERNAL_CONTROLLER,
                 *(name for name, stack in topics.FLIGHT_STACKS.items() if stack.outside))


def run_count(controllers: list, noises: list, scales: list, injections: list,
              seeds: Sequence[int], sweep: dict[str, list]) -> int:
    """How many runs a spec means, before any is built."""
    return math.prod(map(len, (controllers, noises, scales, injections, seeds,
                               *sweep.values())))


def load_spec(spec: Path | str | dict, max_runs: int = MAX_RUNS,
              engine: str = ENGINE_GRAPH) -> CampaignSpec:
    """Read and check a campaign spec (a file, or its keys as a dict); every run's
    scenario is built and checked too, as engine runs it. A spec of more than max_runs
    runs is refused before anything is built, saying how many it means."""
    if engine not in ENGINES:
        raise ScenarioError(f"engine {engine!r}: expected one of {', '.join(ENGINES)}")
    if isinstance(spec, dict):
        path, data = Path("campaign"), spec
    else:
        path = Path(spec)
        # As scenario files are read: 1e2 is a number, a key given twice is an error.
        data = read_yaml_file(path, "campaign file")
    known = {"controllers", "noises", "scales", "injections", "seeds", "duration", "band",
             "params", "sweep"}
    if not isinstance(data, dict) or set(data) - known:
        extra = sorted(set(data) - known) if isinstance(data, dict) else data
        raise ScenarioError(f"{path}: unknown keys {extra} (valid: {', '.join(sorted(known))})")
    seeds = _seeds(data, path)
    scales = [float(s) for s in _list(data, "scales", path, "number")]
    if any(not 0 <= s <= MAX_SCALE for s in scales):
        raise ScenarioError(f"{path}: scales: expected numbers from 0 to "
                                      f"{MAX_SCALE:g}, got {scales}")
    injections = _list(data, "injections", path, "name")
    if set(injections) - set(INJECTIONS):
        raise ScenarioError(f"{path}: injections: expected {', '.join(INJECTIONS)}, "
                                      f"got {injections}")
    duration = data.get("duration", 20.0)
    if (not isinstance(duration, (int, float)) or isinstance(duration, bool)
            or not math.isfinite(duration) or duration <= 0):
        raise ScenarioError(f"{path}: duration: expected a number > 0, got {duration!r}")
    try:
        band = band_from_percent(data.get("band"), f"{path}: band")
    except ValueError as err:
        raise ScenarioError(str(err)) from None
    texts = data.get("params") or []
    if not isinstance(texts, list) or not all(isinstance(t, str) for t in texts):
        raise ScenarioError(f"{path}: params: expected a list of NODE:NAME=VALUE, "
                                      f"got {texts!r}")
    params: dict[str, dict[str, Any]] = {}
    for text in texts:
        section, name, value = parse_param(text)
        params.setdefault(section, {})[name] = value
    refuse_run_naming(params, f"{path}: params")
    for section, values in params.items():
        if "injection" in values:   # each run's own, from injections: (it was ignored)
            raise ScenarioError(f"{path}: params: {section}:injection is set by the "
                                          f"spec's injections: key")
    controllers = _list(data, "controllers", path, "name")
    outside = [c for c in controllers if c in NEEDS_OUTSIDE]
    if outside:
        raise ScenarioError(f"{path}: controllers: {outside[0]} waits for a "
                                      f"controller from outside each run, which a campaign "
                                      f"does not bring; run it with run_scenario.py NOISE "
                                      f"{outside[0]}")
    noises = _list(data, "noises", path, "name")
    sweep_lists = data.get("sweep") if isinstance(data.get("sweep"), dict) else {}
    count = run_count(controllers, noises, scales, injections, seeds,
                      {k: v for k, v in sweep_lists.items() if isinstance(v, list)})
    if count > max_runs:
        raise ScenarioError(f"{path}: {count} runs; more than {max_runs} must be "
                                      f"asked for (--max-runs {count}, or max_runs= in Python)")
    sweep = _sweep(data, path, controllers, noises[0], params)
    spec = CampaignSpec(path, controllers, noises, scales, injections, list(seeds), float(duration),
                        band, params, sweep, engine)
    for run in spec.runs():  # each run's scenario, as it will run: duration, seed, scale
        size = len(run.name.encode())
        if size > NAME_MAX:   # mkdir raised "File name too long" once the campaign ran
            raise ScenarioError(
                f"{path}: run {run.name[:48]}...: its folder name is {size} bytes, more than "
                f"the {NAME_MAX} a file name may have; sweep shorter values")
        try:
            spec.task(run, Path(run.name))
        except ScenarioError as err:
            raise ScenarioError(f"{path}: run {run.name}: {err}") from None
    for where, keys in (("params", [(s, n) for s, values in params.items() for n in values]),
                        ("sweep", [str(k).partition(":")[::2] for k in sweep])):
        _refuse_unread(path, where, keys, controllers)
    return spec
