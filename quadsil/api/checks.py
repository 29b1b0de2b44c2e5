"""Checks of the Python API's arguments, and the scenario they build.

Each check raises ScenarioError (a ValueError) with one line in the caller's terms:
PYTHON_NAMES spells the arguments as keywords, CLI_NAMES as the command line's flags.
"""

from __future__ import annotations

import math
import itertools
import os
import tempfile
import re
import time
from pathlib import Path
from typing import Any, Iterable, Mapping


from quad_contract import topics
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


def is_path(value: Any) -> bool:
    return isinstance(value, (str, os.PathLike)) and not isinstance(value, bytes)


def is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def expect(name: str, value: Any, ok: bool, takes: str) -> None:
    if not ok:
        shown = repr(value) if len(repr(value)) <= 60 else repr(value)[:57] + "..."
        raise ArgumentError(f"{name}: expected {takes}, got {shown} ({type(value).__name__})")


def check_run_arguments(noise: Any, controller: Any, duration: Any, seed: Any, params: Any,
                        scenario_files: Any, *, out: Any = None, tags: Any = None,
                        wait: Any = 60.0, domain_id: Any = None, progress: Any = None,
                        check: Any = True) -> None:
    """The kinds of quadsil.run's arguments, before their values are checked."""
    expect("noise", noise, isinstance(noise, str) and bool(noise), "a noise name such as 'brown'")
    expect("controller", controller, isinstance(controller, str) and bool(controller),
            "a controller name such as 'backstepping' or 'package.module:Class'")
    expect("duration", duration, duration is None or is_number(duration), "seconds (a number)")
    expect("seed", seed, seed is None or (isinstance(seed, int) and not isinstance(seed, bool)),
            "an integer")
    expect("params", params, isinstance(params, Mapping) and all(isinstance(k, str) for k in params)
            or isinstance(params, (list, tuple)) and all(isinstance(t, str) for t in params),
            "{'NODE:NAME': value} or a list of 'NODE:NAME=VALUE' strings")
    expect("scenario_files", scenario_files, isinstance(scenario_files, (list, tuple))
            and all(is_path(f) for f in scenario_files), "a list of file paths")
    expect("out", out, out is None or is_path(out), "a folder path (str or Path)")
    expect("tags", tags, tags is None or isinstance(tags, Mapping), "a dict of labels")
    expect("wait", wait, is_number(wait), "seconds (a number)")
    expect("domain_id", domain_id, domain_id is None
            or (isinstance(domain_id, int) and not isinstance(domain_id, bool)), "an integer")
    expect("progress", progress, progress is None or callable(progress),
            "a function taking one str, or None")
    expect("check", check, isinstance(check, bool), "True or False")   # "yes" was taken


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



def seed_list(seeds: Any) -> list[int]:
    expect("seeds", seeds, isinstance(seeds, Iterable) and not isinstance(seeds, (str, bytes)),
            "an iterable of integers >= 0")
    seeds = list(seeds)
    expect("seeds", seeds, bool(seeds) and all(
        isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)
        and len(set(seeds)) == len(seeds), "distinct integers >= 0, at least one")
    return seeds


def sweep_points(sweep: Any) -> list[tuple[tuple[str, Any], ...]]:
    """Every combination of a sweep's values: ((NODE:NAME, value), ...) each."""
    expect("sweep", sweep, sweep is None or isinstance(sweep, Mapping)
            and all(isinstance(k, str) and isinstance(v, (list, tuple)) and v
                    for k, v in sweep.items()),
            "{'NODE:NAME': [values, ...]}")
    if not sweep:
        return [()]
    return [tuple(zip(sweep, values)) for values in itertools.product(*sweep.values())]


def params_mapping(params: Mapping[str, Any] | Iterable[str]) -> dict[str, Any]:
    """params as {"NODE:NAME": value}, whichever form it was given in."""
    if isinstance(params, Mapping):
        return dict(params)
    return {f"{section}:{name}": value for section, values in parse_params(params).items()
            for name, value in values.items()}

