"""Scenario files: find, merge and check them before any process starts (pure, no rclpy).

A scenario is ROS 2 parameter YAML, the format nodes load with --params-file:
``scenarios/common.yaml`` (shared set-up), ``scenarios/noise/NOISE.yaml``
and ``scenarios/controllers/CONTROLLER.yaml``, merged in that order (package data,
so an installed quadsil finds them as a checkout does). Sections are node
names, plus ``/**`` for values every node may read. Every value is checked against the
spec of the node that reads it, so a bad file fails with one line naming the file, the
key and what was expected.
"""

from __future__ import annotations

import contextlib
import copy
import difflib
import functools
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from metrics_recorder.config import RECORDER_PARAMS
from noise_injector.config import NOISE_PARAMS
from quad_controllers.laws import CONTROLLER_PARAMS, LAWS, LawError, all_law_params
from quad_plant import disturbances
from quad_plant.config import PLANT_PARAMS, lockstep_counts
from quad_contract.vehicle import VEHICLE_PARAMS, QuadParams, quad_params
from quad_contract.references import (REFERENCE_FILE, REFERENCE_SHAPE, ReferenceSignal,
                                      reference_names, reference_signal)
from quad_contract.stepping import CLOCK_MODE_PARAM
from quad_contract import topics
from quad_contract.runfolder import DISTURBANCES, METRICS_WINDOW
from quadsil.scenario import law_probe, run_keys, stacks
from quadsil.scenario.run_keys import SHARED
from quad_contract.params import EXECUTOR_PARAM, Param, ParamError, by_name

def _scenario_dir() -> Path:
    """scenarios/ of a checkout (the one source), or quadsil/scenarios/ where pip installed it
    (package data mapped from scenarios/, pyproject.toml)."""
    here = Path(__file__).resolve().parent.parent
    installed, checkout = here / "scenarios", here.parent / "scenarios"
    return installed if installed.is_dir() else checkout


SCENARIO_DIR = _scenario_dir()
_COMMON = [Param("use_sim_time", False, "follow /clock"), EXECUTOR_PARAM]

# The controller node's own parameters, which a plug-in law's PARAMS must not reuse.
CONTROLLER_NODE_PARAMS = CONTROLLER_PARAMS + VEHICLE_PARAMS + _COMMON

NODE_SPECS: dict[str, dict[str, Param]] = {
    topics.PLANT_NODE: by_name(PLANT_PARAMS + _COMMON),
    topics.CONTROLLER_NODE: by_name(CONTROLLER_NODE_PARAMS + all_law_params()
                                     + stacks.all_params()),
    topics.NOISE_NODE: by_name(NOISE_PARAMS + [CLOCK_MODE_PARAM] + _COMMON),
    topics.RECORDER_NODE: by_name(RECORDER_PARAMS + [CLOCK_MODE_PARAM] + _COMMON),
}


class _Loader(yaml.SafeLoader):
    """Safe YAML with YAML 1.2 floats: 1e-6 is a number, as ROS's parameter parser reads it.

    A key given twice in one mapping is an error (YAML says keys are unique; PyYAML let
    the last one win silently).
    """

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


# A scenario nests two levels. PyYAML's scanner is quadratic in the depth of flow
# collections: 5000 nested brackets took 3 s to reach the RecursionError.
MAX_FLOW_DEPTH = 64
_BRACKETS = re.compile(r"[\[\]{}]")


def parse_yaml(text: str) -> Any:
    """YAML as scenario files and -p values are read (raises yaml.YAMLError, or
    ValueError for text nested more than MAX_FLOW_DEPTH brackets deep)."""
    if _flow_depth(text) > MAX_FLOW_DEPTH:
        raise ValueError(f"nested too deeply (more than {MAX_FLOW_DEPTH} levels of brackets)")
    return yaml.load(text, Loader=_Loader)


def _flow_depth(text: str) -> int:
    """The deepest nesting of [ and { in text. Brackets inside quotes count too: that
    errs only on text of more than MAX_FLOW_DEPTH unclosed brackets in a string."""
    depth = deepest = 0
    for match in _BRACKETS.finditer(text):
        depth += 1 if match.group() in "[{" else -1
        deepest = max(deepest, depth)
    return deepest


class ScenarioError(ValueError):
    """A scenario that cannot run; the message is one line naming the culprit."""


# The parameters that name a run (the manifest's labels): each has one way in, and a
# scenario layer of the user's (-p, --scenario, a campaign's params or sweep) that sets
# one is refused, so that a label can never say one thing while the nodes ran another.
RUN_NAMING = {key.name: key.way_in for key in run_keys.RUN_KEYS}


def refuse_run_naming(layer: dict[str, dict[str, Any]], where: str) -> None:
    """ScenarioError (one line) for the first key of layer that names the run."""
    for section, values in layer.items():
        for name in values:
            if name in RUN_NAMING:
                raise ScenarioError(f"{where}: {section}:{name} names the run; give it as "
                                    f"{RUN_NAMING[name]}")


def parse_param_key(key: str, where: str = "--param") -> tuple[str, str]:
    """'NODE:NAME' to (node, name); where names the key's place in the caller's terms."""
    section, sep, name = key.partition(":")
    if not (sep and section and name):
        raise ScenarioError(f"{where} {key!r}: expected NODE:NAME "
                            f"(NODE one of {', '.join([SHARED, *NODE_SPECS])})")
    return section, name


def parse_param(text: str, where: str = "--param") -> tuple[str, str, object]:
    """'NODE:NAME=VALUE' (a -p option, a campaign's params entry) to (node, name, value)."""
    key, eq, raw = text.partition("=")
    section, sep, name = key.partition(":")
    if not (sep and eq and section and name):
        raise ScenarioError(f"{where} {text!r}: expected NODE:NAME=VALUE "
                            f"(NODE one of {', '.join([SHARED, *NODE_SPECS])})")
    try:
        value = parse_yaml(raw)
    except yaml.YAMLError:
        raise ScenarioError(f"{where} {text!r}: VALUE is not valid YAML") from None
    except (ValueError, RecursionError) as err:   # 5000 digits, 5000 nested brackets
        raise ScenarioError(f"{where} {text[:60]!r}: VALUE cannot be read: "
                            f"{_unreadable(err)}") from None
    return section, name, value


def _unreadable(err: BaseException) -> str:
    if isinstance(err, RecursionError):
        return "nested too deeply"
    return str(err).split(";")[0]



@dataclass
class Scenario:
    """Checked parameters per section (SHARED and node names), ready to write as YAML."""

    noise: str
    controller: str
    files: list[Path]
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)

    def updated(self, values: dict[str, dict[str, Any]]) -> "Scenario":
        """A copy with values ({section: {name: value}}) set on top; this one is not changed."""
        sections = {name: dict(section) for name, section in self.sections.items()}
        for name, section in values.items():
            sections.setdefault(name, {}).update(section)
        return replace(self, sections=sections)

    def named(self, key: run_keys.RunKey) -> Any:
        """The value of a parameter that names the run (run_keys), as its node reads it."""
        return self.value(key.node, key.name)

    def clock_mode(self) -> str:
        """The clock the run steps on (quad_contract.stepping's modes)."""
        return self.named(run_keys.CLOCK_MODE)

    def labels(self, clock_mode: str) -> dict[str, Any]:
        """What names the run in its manifest: noise, controller, seed, duration and the
        clock it runs on (run_keys' labels)."""
        return {run_keys.COLOR.label: self.noise, run_keys.LAW.label: self.controller,
                run_keys.SEED.label: self.named(run_keys.SEED),
                run_keys.DURATION.label: self.named(run_keys.DURATION),
                run_keys.CLOCK_MODE.label: clock_mode}

    def plant_vehicle(self) -> QuadParams:
        """The vehicle the plant simulates (Table 1's where the scenario does not say)."""
        return quad_params({p.name: self.value(topics.PLANT_NODE, p.name) for p in VEHICLE_PARAMS})

    def scoring(self) -> dict[str, Any]:
        """What the manifest says of how the run is scored, whichever engine runs it: its
        metrics window, the references' shape (steps are scored as steps, the rest as
        tracking) and the disturbances that were set."""
        return {METRICS_WINDOW: self.value(topics.RECORDER_NODE, "metrics_window"),
                REFERENCE_SHAPE: self.value(topics.PLANT_NODE, REFERENCE_SHAPE),
                DISTURBANCES: self.disturbance_settings()}

    def disturbance_settings(self) -> dict[str, Any]:
        """The plant's disturbance parameters that differ from their defaults ({}: the
        paper's model), as the manifest names them."""
        if not self.disturbed():
            return {}
        values = self.disturbance_values()
        return {p.name: values[p.name] for p in disturbances.DISTURBANCE_PARAMS
                if values[p.name] != p.default}

    def disturbance_values(self) -> dict[str, Any]:
        """What the plant reads of each of quad_plant.disturbances' parameters."""
        return {n: self.value(topics.PLANT_NODE, n) for n in disturbances.DISTURBANCE_NAMES}

    def seeded(self, seed: int) -> "Scenario":
        """A copy with the run's seed set (checked), where every node that draws from it
        reads it: the noise injector, and the plant when it has turbulence."""
        seed = NODE_SPECS[run_keys.SEED.node][run_keys.SEED.name].check(seed)
        out = self.updated({run_keys.SEED.section: {run_keys.SEED.name: seed}})
        _share_the_seed(out)
        return out

    def disturbances(self) -> disturbances.Disturbances | None:
        """The plant's disturbances of every step (quad_plant.disturbances), None if none."""
        plant = topics.PLANT_NODE
        period_ns, steps, _ = lockstep_counts(self.named(run_keys.DURATION),
                                              self.value(plant, "control_period"),
                                              self.value(plant, "physics_step"))
        return disturbances.make_disturbances(self.disturbance_values(), period_ns, steps,
                                              self.value(plant, "seed"))

    def disturbed(self) -> bool:
        """Whether the plant's parameters set any disturbance."""
        return disturbances.disturbances_set(self.disturbance_values())

    def reference(self) -> ReferenceSignal:
        """The plant's reference signal (quad_contract.references); ValueError in one line."""
        plant = topics.PLANT_NODE
        return reference_signal({n: self.value(plant, n) for n in reference_names()})

    def value(self, node: str, name: str, spec: Param | None = None) -> Any:
        """What node will read for name: its own section, else SHARED, else the default
        (of spec, for a parameter NODE_SPECS does not know: a plug-in law's gain)."""
        for section in (node, SHARED):
            if name in self.sections.get(section, {}):
                return self.sections[section][name]
        return (spec or NODE_SPECS[node][name]).default

    def to_yaml(self) -> str:
        """The params.yaml text, the same text as yaml.safe_dump's of all sections.

        Each node's block is dumped on its own and remembered: the runs of a campaign
        differ in a section or two (the seed's), and PyYAML's representer, Python even
        under libyaml, took a third of a batch's writing time."""
        return "".join(_section_yaml(node, repr(sorted(self.sections[node].items())),
                                     self.sections[node]) for node in sorted(self.sections))


_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


_SECTION_TEXTS: dict[tuple[str, str], str] = {}


def _section_yaml(node: str, key: str, section: dict[str, Any]) -> str:
    """One node's block of params.yaml, remembered by key (the section's repr: it tells
    1 from 1.0 and True, which YAML writes apart)."""
    if (node, key) not in _SECTION_TEXTS:
        if len(_SECTION_TEXTS) > 4096:   # a campaign's seeds: keep the memory bounded
            _SECTION_TEXTS.clear()
        _SECTION_TEXTS[node, key] = yaml.dump({node: {"ros__parameters": section}},
                                              Dumper=_DUMPER, sort_keys=True,
                                              default_flow_style=None)
    return _SECTION_TEXTS[node, key]


def choices(kind: str) -> list[str]:
    """Names of the scenario files of a kind ('noise' or 'controllers')."""
    return sorted(p.stem for p in (SCENARIO_DIR / kind).glob("*.yaml"))


def pick(kind: str, label: str, name: str, also: str = "all") -> Path:
    """The scenario file of a name; an unknown one names every valid choice (also: the rest)."""
    valid = choices(kind)
    if name not in valid:
        close = difflib.get_close_matches(name, valid, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ScenarioError(f"unknown {label} {name!r}{hint} (valid: {', '.join(valid)}, {also})")
    return SCENARIO_DIR / kind / f"{name}.yaml"


MAX_YAML_BYTES = 1 << 20   # a scenario or a campaign spec is a few kB


def read_yaml_file(path: Path, what: str = "scenario file") -> Any:
    """A YAML file as parse_yaml reads it; every way it can fail is one ScenarioError line.

    Only a regular file of at most MAX_YAML_BYTES is read: a FIFO or /dev/zero would block
    or never end, a 30 MB file took minutes."""
    path = Path(path)
    try:
        if path.exists() and not path.is_dir() and not path.is_file():
            raise ScenarioError(f"{path}: not a regular file (a device or a FIFO?); expected "
                                f"a {what} (YAML)")
        with open(path, "rb") as f:
            data = f.read(MAX_YAML_BYTES + 1)
        if len(data) > MAX_YAML_BYTES:
            raise ScenarioError(f"{path}: larger than {MAX_YAML_BYTES >> 20} MiB; expected a "
                                f"{what} (YAML) of a few kB")
        return copy.deepcopy(_parse_file_text(data.decode("utf-8")))
    except ScenarioError:
        raise
    except UnicodeDecodeError as err:
        raise ScenarioError(f"{path}: not a text file (byte {err.start} is not UTF-8); "
                            f"expected a {what} (YAML)") from None
    except (ValueError, RecursionError) as err:
        raise ScenarioError(f"{path}: cannot be read as a {what}: {_unreadable(err)}") from None
    except FileNotFoundError:
        raise ScenarioError(f"{path}: {what} not found") from None
    except IsADirectoryError:
        raise ScenarioError(f"{path}: is a folder; expected a {what} (YAML)") from None
    except OSError as err:
        raise ScenarioError(f"{path}: cannot read the {what}: {err.strerror}") from None
    except yaml.YAMLError as err:
        where = getattr(err, "problem_mark", None)
        line = f" at line {where.line + 1}" if where else ""
        problem = getattr(err, "problem", None)
        raise ScenarioError(f"{path}: not valid YAML{line}"
                            + (f": {problem}" if problem else "")) from None


@functools.lru_cache(maxsize=64)
def _parse_file_text(text: str) -> Any:
    # A campaign builds every run's scenario from the same three files: parsing them
    # anew took 12 of 15 s of robustness.yaml's 450 runs (callers get a deep copy).
    return parse_yaml(text)


def read_sections(path: Path) -> dict[str, dict[str, Any]]:
    """Sections of one parameter file: {section: {name: value}}."""
    data = read_yaml_file(path)
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: expected sections of node names, got {type(data).__name__}")
    out = {}
    for section, body in data.items():
        if section != SHARED and section not in NODE_SPECS:
            raise ScenarioError(f"{path}: unknown section {section!r} "
                                f"(valid: {', '.join([SHARED, *NODE_SPECS])})")
        if not isinstance(body, dict) or not isinstance(body.get("ros__parameters"), dict):
            raise ScenarioError(f"{path}: section {section!r} needs a 'ros__parameters' mapping")
        out[section] = body["ros__parameters"]
    return out


def _check(path: Path, section: str, name: str, value: Any,
           node_specs: dict[str, dict[str, Param]]) -> Any:
    specs = ([node_specs[section]] if section != SHARED else list(node_specs.values()))
    owners = [s[name] for s in specs if name in s]
    if not owners:
        known = sorted({n for s in specs for n in s})
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ScenarioError(f"{path}: {section}: unknown key {name!r}{hint}")
    try:
        return owners[0].check(value)
    except ParamError as err:
        raise ScenarioError(f"{path}: {section}: {name}: {err}") from None


def load(files: list[Path], overrides: dict[str, dict[str, Any]] | None = None,
         noise: str = "", controller: str = "") -> Scenario:
    """Merge parameter files (later wins) and overrides, check everything.

    Precedence, lowest first: the files in order, then the command line. In ROS a node's
    own section beats /**, so a command-line /** value is also written into every node
    section from the files that sets the same name, so -p /**:control_period=0.005 is
    every node's, whatever a node's section in a file says.
    """
    scenario = Scenario(noise, controller, [Path(f) for f in files])
    layers = [(Path(f), read_sections(Path(f))) for f in files]
    layers.append((Path("command line"), overrides or {}))
    law, source = _plugin_law(layers)
    with law_probe.LawProbe(law) if law else contextlib.nullcontext() as probe:
        node_specs = _specs_with_plugin(probe, source)
        for path, sections in layers:
            for section, values in sections.items():
                if section != SHARED and section not in NODE_SPECS:
                    raise ScenarioError(f"{path}: unknown node {section!r} "
                                        f"(valid: {', '.join([SHARED, *NODE_SPECS])})")
                merged = scenario.sections.setdefault(section, {})
                for name, value in values.items():
                    merged[name] = _resolved(path, name, _check(path, section, name, value,
                                                                node_specs))
        for name, value in (overrides or {}).get(SHARED, {}).items():
            for section, merged in scenario.sections.items():
                if section != SHARED and name in merged:
                    merged[name] = _check(Path("command line"), section, name, value,
                                          node_specs)
        _share_the_seed(scenario)
        _check_consistency(scenario)
        if probe and scenario.controller != EXTERNAL:
            _check_first_command(scenario, probe)
    _check_flight_stack(scenario)
    return scenario


def _share_the_seed(scenario: Scenario) -> None:
    """The plant's turbulence draws from the run's seed: the noise injector's, copied (a
    run without turbulence keeps the plant's section as it was)."""
    plant = topics.PLANT_NODE
    if scenario.value(plant, "turbulence") != "none":
        scenario.sections.setdefault(plant, {})[run_keys.SEED.name] = scenario.value(
            run_keys.SEED.node, run_keys.SEED.name)


def _resolved(path: Path, name: str, value: Any) -> Any:
    """A reference file's path made absolute: from the folder of the scenario file that
    names it, or from the current folder for the command line's; other values as given."""
    if name != REFERENCE_FILE or not value or Path(value).is_absolute():
        return value
    folder = Path.cwd() if path == Path("command line") else path.parent
    return str((folder / value).resolve())


def _plugin_law(layers: list[tuple[Path, dict]]) -> tuple[str | None, Path | None]:
    """The plug-in law the scenario names, and the file (or command line) naming it."""
    law, source = None, None
    for path, sections in layers:
        if run_keys.LAW.name in sections.get(run_keys.LAW.section, {}):
            law, source = sections[run_keys.LAW.section][run_keys.LAW.name], path
    if not isinstance(law, str) or law in LAWS:
        return None, None
    return law, source


def _specs_with_plugin(probe: law_probe.LawProbe | None,
                       source: Path | None) -> dict[str, dict[str, Param]]:
    """NODE_SPECS, plus the gains of the plug-in law being probed, if any."""
    if probe is None:
        return NODE_SPECS
    try:
        params = probe.params()
    except LawError as err:
        raise ScenarioError(f"{source}: {topics.CONTROLLER_NODE}: law: {err}") from None
    clash = sorted(set(by_name(params)) & set(by_name(CONTROLLER_NODE_PARAMS)))
    if clash:
        raise ScenarioError(f"{source}: {topics.CONTROLLER_NODE}: law: plug-in law "
                            f"{probe.law!r}: its PARAMS {', '.join(clash)} are the controller "
                            f"node's own; rename them")
    specs = dict(NODE_SPECS)
    specs[topics.CONTROLLER_NODE] = {**NODE_SPECS[topics.CONTROLLER_NODE], **by_name(params)}
    return specs


def controller_reads(controller: str, name: str) -> bool | None:
    """Whether the controller node of CONTROLLER reads its parameter name (pure): a
    built-in law its own gains, a flight stack's bridge its own keys, each with the
    node's common ones; None for a plug-in law, whose gains only its probe knows."""
    if ":" in controller:
        return None
    stack = topics.FLIGHT_STACKS.get(controller)
    own = (LAWS[controller].PARAMS if controller in LAWS else
           stacks.params_of(controller) if stack is not None else [])
    common = VEHICLE_PARAMS + _COMMON + ([CLOCK_MODE_PARAM] if stack else CONTROLLER_PARAMS)
    return any(p.name == name for p in own + common)


def _check_flight_stack(s: Scenario) -> None:
    """A flight stack needs its firmware (or message types) installed and the clock it runs
    on; its bridge's declaration says what else (quadsil.scenario.stacks)."""
    fault = stacks.scenario_fault(s)
    if fault:
        raise ScenarioError(fault)


def _check_first_command(s: Scenario, probe: law_probe.LawProbe) -> None:
    """A plug-in law gives one command before anything starts (laws.check_output)."""
    node = topics.CONTROLLER_NODE
    gains = {p.name: s.value(node, p.name, p) for p in probe.params()}
    vehicle = {p.name: s.value(node, p.name) for p in VEHICLE_PARAMS}
    try:
        probe.first_command(gains, vehicle)
    except LawError as err:
        raise ScenarioError(f"{node}: law: {err}") from None


def _check_consistency(s: Scenario) -> None:
    plant = topics.PLANT_NODE
    modes = {node: s.value(node, run_keys.CLOCK_MODE.name)
             for node in (plant, topics.NOISE_NODE, topics.RECORDER_NODE)}
    if len(set(modes.values())) > 1:
        each = ", ".join(f"{node}: {mode}" for node, mode in modes.items())
        raise ScenarioError(f"clock_mode differs between nodes ({each}); "
                            f"set it once under {SHARED} or with --clock")
    if s.value(plant, "use_sim_time"):   # /** or the plant's own section
        raise ScenarioError(f"{plant}: use_sim_time true: the plant publishes /clock, the "
                            f"run's simulated time, and cannot follow it; only a node that "
                            f"reads /clock sets it (the controller, or a node of yours)")
    try:
        period_ns, _, _ = lockstep_counts(s.named(run_keys.DURATION),
                                          s.value(plant, "control_period"),
                                          s.value(plant, "physics_step"))
        s.reference()
        disturbances.check(s.disturbance_values(), period_ns * 1e-9)
    except ValueError as err:
        raise ScenarioError(f"scenario {' + '.join(str(f) for f in s.files)}: {err}") from None


EXTERNAL = topics.EXTERNAL_CONTROLLER


def build(noise: str, controller: str, overrides: dict[str, dict[str, Any]] | None = None,
          extra_files: list[Path] | None = None,
          named: dict[run_keys.RunKey, Any] | None = None) -> Scenario:
    """The scenario `run_scenario.py NOISE CONTROLLER` runs: the one way to build one (the
    CLI, the API and campaigns). Extra files go on top; overrides and named are not changed.

    CONTROLLER is a scenario name, "external" (no controller node: one is brought in
    from outside), or a plug-in law package.module:ClassName hosted by the controller node.
    named: the values of the keys that name the run (run_keys: seed, duration, clock...),
    each set in its section; None leaves the scenario's own.
    """
    files = [SCENARIO_DIR / "common.yaml", pick("noise", "noise", noise)]
    overrides = {k: dict(v) for k, v in (overrides or {}).items()}
    for key, value in (named or {}).items():
        if value is not None:
            overrides.setdefault(key.section, {})[key.name] = value
    if ":" in controller:
        overrides.setdefault(run_keys.LAW.section, {})[run_keys.LAW.name] = controller
    elif controller != EXTERNAL:
        files.append(pick("controllers", "controller", controller,
                          also="all, external, or a plug-in law package.module:ClassName"))
    return load(files + list(extra_files or []), overrides, noise, controller)
