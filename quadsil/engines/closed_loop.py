"""The lockstep loop without ROS: plant core, a law, the noise and the step references (pure).

Same sequence as the ROS graph, through the same rule (quad_contract.stepping.Lockstep:
state at t_k, command stamped t_k, the noise of t_k added, hold it for one control
period), so a graph run in lockstep reproduces it (tests/test_simulate.py says how close).
``simulate_scenario`` is what ``quadsil.simulate`` runs: a scenario's plant, law and noise
stream, in this process.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from noise_injector.colored import HeldNoise, rms_from_power
from quad_contract import topics
from quad_contract.params import resolve
from quad_contract.runfolder import ENGINE_SIMULATE
from quad_contract.references import Reference, ReferenceSignal
from quad_contract.stepping import ACCEPTED, LOCKSTEP, Lockstep
from quad_contract.vehicle import VEHICLE_PARAMS, QuadParams, quad_params, rotor_speeds
from quad_controllers.base import ControlLaw, measurement_from_state
from quad_controllers.laws import load_law
from quad_plant import model
from quad_plant.disturbances import Disturbances
from quad_plant.config import lockstep_counts
from quadsil.engines.watchdog import Deadline
from quadsil.scenario import run_keys
from quadsil.scenario.files import Scenario, ScenarioError
from run_analysis.reader import RunData


@dataclass
class Trajectory:
    t: np.ndarray             # (K+1,) s
    states: np.ndarray        # (K+1, 12), see quad_plant.model
    commands: np.ndarray      # (K+1, 4) law output at each state
    references: list[Reference]
    disturbance: np.ndarray   # (K+1, 4) what was added to each command (the noise)
    applied: np.ndarray       # (K+1, 4) command + disturbance, what the plant applied
    rotor_speeds: np.ndarray  # (K+1, 4) rad/s of the applied command
    diverged: str = ""        # why the loop stopped early ('' if it ran to the end)


def simulate(law: ControlLaw, schedule: ReferenceSignal, vehicle: QuadParams, duration: float,
             control_period: float = 0.01, physics_step: float = 0.001,
             initial_state: np.ndarray | None = None,
             disturbance: Callable[[int], np.ndarray] | None = None,
             limits: tuple[float, float] | None = None,
             law_timeout: float = math.inf,
             outside: Disturbances | None = None) -> Trajectory:
    """Run the loop for duration s; disturbance(t_ns) is added to each command if given.

    outside: the wind, forces and torques on the airframe (quad_plant.disturbances),
    row k held over step k as the plant node holds them; None: the paper's model.

    limits: (tilt in rad, least altitude in m) beyond which the run ends diverged after
    answering the diverged state, as the plant node does. Raises ValueError where the
    plant node would refuse a command (a non-finite one), and watchdog.LawTimeout where a
    compute takes more than law_timeout s of wall time (in the main thread).
    """
    with Deadline(law_timeout) as deadline:
        return _simulate(law, schedule, vehicle, duration, control_period, physics_step,
                         initial_state, disturbance, limits, deadline, outside)


def _simulate(law: ControlLaw, schedule: ReferenceSignal, vehicle: QuadParams, duration: float,
              control_period: float, physics_step: float, initial_state: np.ndarray | None,
              disturbance: Callable[[int], np.ndarray] | None,
              limits: tuple[float, float] | None, deadline: Deadline,
              outside: Disturbances | None) -> Trajectory:
    period_ns, steps, substeps = lockstep_counts(duration, control_period, physics_step)
    rule = Lockstep(period_ns, timeout=float("inf"))
    s = np.zeros(model.STATE_SIZE) if initial_state is None else np.array(initial_state, float)
    rows: dict[str, list] = {"t": [], "states": [], "commands": [], "references": [],
                             "disturbance": [], "applied": [], "rotor_speeds": []}
    diverged = ""
    for k in range(steps + 1):
        t_ns = k * period_ns
        ref = schedule.at(t_ns)
        u = np.asarray(deadline.call(t_ns * 1e-9, law.compute,
                                     measurement_from_state(t_ns * 1e-9, s), ref), float)
        added = np.zeros(4) if disturbance is None else disturbance(t_ns)
        applied = u + added
        verdict = rule.offer(t_ns, applied, 0.0)
        if verdict != ACCEPTED:
            raise ValueError(f"the plant would have {verdict} the command for t = {t_ns * 1e-9:.3f} s: "
                             f"{applied}")
        held, _ = rule.apply(0.0)
        for name, value in (("t", t_ns * 1e-9), ("states", s), ("commands", u),
                            ("references", ref), ("disturbance", added), ("applied", applied),
                            ("rotor_speeds", rotor_speeds(held, vehicle))):
            rows[name].append(value)
        if k == steps or diverged:
            break
        if outside is None:
            s, _ = model.step(s, held, vehicle, physics_step, substeps)
        else:
            s, _ = model.step_disturbed(s, held, vehicle, physics_step, substeps, *outside.at(k))
        if limits is not None:
            diverged = model.divergence(s, *limits)
            diverged = diverged and f"at t = {(k + 1) * period_ns * 1e-9:.3f} s: {diverged}"
    return Trajectory(np.array(rows["t"]), np.array(rows["states"]), np.array(rows["commands"]),
                      rows["references"], np.array(rows["disturbance"]), np.array(rows["applied"]),
                      np.array(rows["rotor_speeds"]), diverged)


# What simulate_scenario runs as the graph does; the rest is the graph's only.
SIMULATED_INJECTIONS = ("actuator",)


@dataclass(frozen=True)
class LoopSetup:
    """What a scenario's closed loop is made of, as the graph's nodes would load it."""

    law_class: type
    gains: dict[str, Any]
    model: QuadParams       # the controller's own model of the vehicle
    vehicle: QuadParams     # the plant's vehicle
    schedule: ReferenceSignal
    initial: np.ndarray     # (12,) the plant's initial state
    noise: HeldNoise | None  # the injector's actuator stream (None: no noise)
    duration: float         # s
    control_period: float   # s
    physics_step: float     # s
    limits: tuple[float, float]  # divergence: tilt (rad), least altitude (m)
    law_timeout: float      # s of wall time a compute may take (the plant's lockstep_timeout)
    outside: Disturbances | None = None  # wind, forces, torques (None: the paper's model)


def loop_setup(scenario: Scenario) -> LoopSetup:
    """The scenario's plant, law and noise stream (ScenarioError: what only the graph runs)."""
    check_simulable(scenario)
    plant, ctrl = topics.PLANT_NODE, topics.CONTROLLER_NODE
    law_class = load_law(scenario.named(run_keys.LAW))
    gains = resolve(law_class.PARAMS, {p.name: scenario.value(ctrl, p.name, p)
                                       for p in law_class.PARAMS})
    return LoopSetup(
        law_class, gains,
        quad_params({p.name: scenario.value(ctrl, p.name) for p in VEHICLE_PARAMS}),
        scenario.plant_vehicle(),
        scenario.reference(),
        np.array([v for n in ("position", "velocity", "euler", "euler_rates")
                  for v in scenario.value(plant, f"initial_{n}")]),
        _noise_stream(scenario), scenario.named(run_keys.DURATION),
        scenario.value(plant, "control_period"), scenario.value(plant, "physics_step"),
        (scenario.value(plant, "divergence_tilt"), scenario.value(plant, "divergence_min_altitude")),
        scenario.value(plant, "lockstep_timeout"), scenario.disturbances())


def simulate_scenario(scenario: Scenario) -> RunData:
    """A scenario's closed loop in this process: the plant's vehicle and initial state, the
    controller's law (with its own model of the vehicle), the noise injector's stream.

    ScenarioError (one line) for what only the graph runs: an external controller or a
    flight stack, a clock mode other than lockstep, sensor noise.
    """
    setup = loop_setup(scenario)
    trajectory = simulate(
        setup.law_class(setup.gains, setup.model), setup.schedule, setup.vehicle,
        setup.duration, setup.control_period, setup.physics_step, setup.initial,
        None if setup.noise is None else setup.noise.at, setup.limits, setup.law_timeout,
        setup.outside)
    return run_data(trajectory, scenario)


GRAPH_RUNS_IT = "the graph runs it (quadsil.run; a campaign's --engine graph)"


def check_simulable(scenario: Scenario) -> None:
    """ScenarioError (one line) for a scenario that only the graph runs."""
    controller = scenario.controller
    if controller == topics.EXTERNAL_CONTROLLER or controller in topics.FLIGHT_STACKS:
        raise ScenarioError(f"controller {controller!r} joins a graph of processes; simulate "
                            f"runs a law in this process: {GRAPH_RUNS_IT}")
    mode = scenario.named(run_keys.CLOCK_MODE)
    if mode != LOCKSTEP:
        raise ScenarioError(f"clock {mode!r}: simulate runs the lockstep loop only; the other "
                            f"clocks depend on the machine's timing: {GRAPH_RUNS_IT}")
    injection = scenario.value(topics.NOISE_NODE, "injection")
    if scenario.named(run_keys.COLOR) != "none" and injection not in SIMULATED_INJECTIONS:
        raise ScenarioError(f"injection {injection!r}: simulate adds noise to the command "
                            f"only ({', '.join(SIMULATED_INJECTIONS)}): {GRAPH_RUNS_IT}")


def _noise_stream(scenario: Scenario) -> HeldNoise | None:
    """The noise injector's actuator stream for the scenario (noise_injector.node's)."""
    noise = topics.NOISE_NODE
    color = scenario.named(run_keys.COLOR)
    if color == "none":
        return None
    sample_time = scenario.value(noise, "sample_time")
    rms = [rms_from_power(p, sample_time) for p in scenario.value(noise, "power")]
    return HeldNoise(color, sample_time, rms, scenario.named(run_keys.SEED),
                     scenario.value(noise, "corner_frequency"), 0)


def manifest_labels(scenario: Scenario, engine: str = ENGINE_SIMULATE) -> dict[str, Any]:
    """What names a simulated run in its manifest, as the graph's does."""
    return {"engine": engine, **scenario.labels(LOCKSTEP), **scenario.scoring()}


def run_data(tr: Trajectory, scenario: Scenario) -> RunData:
    """The run's arrays and manifest, as the reader gives a graph run's."""
    references = np.array([[r.roll, r.pitch, r.yaw, r.altitude] for r in tr.references])
    return arrays_run_data(scenario, ENGINE_SIMULATE, tr.diverged, tr.t, tr.states, references,
                           tr.commands, tr.disturbance, tr.applied, tr.rotor_speeds)


def arrays_run_data(scenario: Scenario, engine: str, diverged: str, t: np.ndarray, states: np.ndarray,
                    references: np.ndarray, commands: np.ndarray, noise: np.ndarray,
                    applied: np.ndarray, rotors: np.ndarray) -> RunData:
    """RunData of one run's rows (as Trajectory's fields; references (K+1, 4))."""
    status = topics.STATUS_DIVERGED if diverged else topics.STATUS_FINISHED
    manifest: dict[str, Any] = {
        **manifest_labels(scenario, engine), "status": status, "ended_at_s": float(t[-1]),
        "plant_report": {"ok": not diverged, "steps": len(t),
                         "message": f"{status} {diverged}".strip()}}
    return RunData(t=t, position=states[:, 0:3], velocity=states[:, 3:6],
                   euler=states[:, 6:9], reference=references, command=commands,
                   noise=noise, applied=applied, rotor_speeds=rotors, manifest=manifest)
