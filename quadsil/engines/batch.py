"""Many runs of the closed loop at once, as arrays: the batch engine (pure, no rclpy).

``simulate_many`` advances N runs together through the rule ``closed_loop.simulate``
follows (state at t_k, the command for it, the noise of t_k added, held for one control
period): the plant core on (12, N) states (quad_plant.model.step_many, or its compiled
twin quad_plant.jit's where Numba is installed), the law on
arrays (a law with ``BATCHED``, quad_controllers.base.ControlLaw; any other law run by
run), the references and the noise drawn for every step beforehand. Each run may have a
vehicle, gains, references, initial state and noise of its own; a run that diverges stops
at its step and the others go on. ``closed_loop.simulate`` is its plain twin:
tests/test_batch.py holds each run of a batch equal to it.

``simulate_scenarios`` is what the batch engine runs: scenarios that share a time base
(``batch_key``), in chunks of at most ``CHUNK`` runs; the runs of each law (and its
texts) are one law object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Hashable, Sequence

import numpy as np

from quad_contract import topics
from quad_contract.params import stack_values, texts_of
from quad_contract.references import Reference
from quad_contract.runfolder import ENGINE_BATCH
from quad_contract.vehicle import QuadParams, rotor_speeds_many, stack_vehicles
from quad_controllers.base import measurement_from_state
from quad_plant import jit, model
from quad_plant.config import lockstep_counts
from quadsil.scenario import run_keys
from quadsil.engines.closed_loop import LoopSetup, arrays_run_data, loop_setup
from quadsil.scenario.files import Scenario
from quadsil.engines.watchdog import Deadline
from run_analysis.reader import RunData

# Runs computed together at most: CHUNK, and as many as CHUNK_BYTES of rows hold (a run's
# rows take 32 floats a step, 0.5 MB for 20 s at 100 Hz). NumPy's time per call is flat up
# to a few hundred runs, so larger batches cost less a run (docs/performance.md).
CHUNK = 512
CHUNK_BYTES = 256 << 20
ROW_BYTES = 32 * 8   # a step's states, command, noise, applied, rotor speeds, reference


def chunk_size(scenario: Scenario) -> int:
    """How many runs like scenario one batch computes at most (CHUNK, CHUNK_BYTES)."""
    _, steps, _ = lockstep_counts(scenario.named(run_keys.DURATION),
                                  scenario.value(topics.PLANT_NODE, "control_period"),
                                  scenario.value(topics.PLANT_NODE, "physics_step"))
    return max(1, min(CHUNK, CHUNK_BYTES // ((steps + 1) * ROW_BYTES)))


@dataclass(frozen=True)
class Outside:
    """N runs' disturbances (quad_plant.disturbances.Disturbances, stacked; zeros for a
    run without): drag (3, N) N s/m, air (K+1, 3, N) m/s, force (K+1, 3, N) N, torque
    (K+1, 3, N) N m."""

    drag: np.ndarray
    air: np.ndarray
    force: np.ndarray
    torque: np.ndarray


def stacked_outside(setups: Sequence[LoopSetup], rows: int) -> Outside | None:
    """The setups' disturbances as one Outside (None when no run has any)."""
    if all(s.outside is None for s in setups):
        return None
    zero = np.zeros((rows, 3))
    each = [(np.zeros(3), zero, zero, zero) if s.outside is None else
            (s.outside.drag, s.outside.air, s.outside.force, s.outside.torque) for s in setups]
    drag, air, force, torque = (np.stack(column, axis=-1) for column in zip(*each))
    return Outside(drag, air, force, torque)


@dataclass
class BatchTrajectory:
    """N runs' rows: row k of run i is step k, up to its own last row ``last[i]``."""

    t: np.ndarray             # (K+1,) s
    states: np.ndarray        # (K+1, 12, N)
    commands: np.ndarray      # (K+1, 4, N) the law's output
    disturbance: np.ndarray   # (K+1, 4, N) the noise added
    applied: np.ndarray       # (K+1, 4, N) command + noise
    rotor_speeds: np.ndarray  # (K+1, 4, N) rad/s of the applied command
    last: np.ndarray          # (N,) int: each run's last row
    diverged: list[str]       # why each run stopped early ('' for none)
    failed: dict[int, Exception] = field(default_factory=dict)  # runs that raised: no rows

    def run(self, i: int) -> dict[str, np.ndarray]:
        """Run i's rows, as closed_loop.Trajectory's fields (run-major: (K_i, ...))."""
        end = int(self.last[i]) + 1
        return {"t": self.t[:end], "states": self.states[:end, :, i],
                "commands": self.commands[:end, :, i], "disturbance": self.disturbance[:end, :, i],
                "applied": self.applied[:end, :, i], "rotor_speeds": self.rotor_speeds[:end, :, i]}


class RunByRun:
    """A law without ``BATCHED``: one instance per run, each asked in turn (simulate's
    cost per run). A run whose law raises is failed; the others go on."""

    def __init__(self, law_class: type, gains: Sequence[dict[str, Any]],
                 models: Sequence[QuadParams]) -> None:
        self.laws = [law_class(g, v) for g, v in zip(gains, models)]
        self.failed: dict[int, Exception] = {}

    def compute(self, t: float, x: np.ndarray, refs: np.ndarray, alive: np.ndarray,
                deadline: Deadline) -> np.ndarray:
        """(4, N) for the states x (12, N) and references refs (4, N) at t s."""
        out = np.full((4, len(self.laws)), np.nan)
        for i in np.flatnonzero(alive):
            try:
                out[:, i] = np.asarray(deadline.call(
                    t, self.laws[i].compute, measurement_from_state(t, x[:, i]),
                    Reference(*refs[:, i])), float)
            except Exception as err:  # a plug-in law can fail in any way: that run failed
                self.failed[int(i)] = err
        return out


def simulate_many(laws: Sequence[tuple[Any, np.ndarray]], references: np.ndarray,
                  vehicles: QuadParams, duration: float, control_period: float,
                  physics_step: float, initial: np.ndarray, noise: np.ndarray | None,
                  limits: tuple[np.ndarray, np.ndarray], law_timeout: float = math.inf,
                  outside: Outside | None = None) -> BatchTrajectory:
    """N runs of closed_loop.simulate at once.

    laws: (law, columns) pairs, each law (``BATCHED``, or a RunByRun) flying the runs
    of its columns (indices into the N; together, each run once); references (K+1, 4, N)
    rad and m for each step; vehicles stacked (quad_contract.vehicle.stack_vehicles);
    duration, control_period and physics_step in s, shared; initial (12, N); noise
    (K+1, 4, N) added to each command, or None; limits (tilt rad (N,), least altitude m
    (N,)). A run whose command is not finite fails with the ValueError simulate raises;
    a law that raises, or whose compute takes more than law_timeout s (watchdog.LawTimeout),
    fails every run it still flies (a RunByRun: that run). outside: the runs' wind,
    forces and torques (Outside), None for the paper's model in every run.
    """
    with Deadline(law_timeout) as deadline:
        return _simulate_many(laws, references, vehicles, duration, control_period,
                              physics_step, initial, noise, limits, deadline, outside)


@np.errstate(all="ignore")  # a stopped run's state may be anything: it is no longer read
def _simulate_many(laws: Sequence[tuple[Any, np.ndarray]], references: np.ndarray,
                   vehicles: QuadParams, duration: float, control_period: float,
                   physics_step: float, initial: np.ndarray, noise: np.ndarray | None,
                   limits: tuple[np.ndarray, np.ndarray], deadline: Deadline,
                   outside: Outside | None = None) -> BatchTrajectory:
    period_ns, steps, substeps = lockstep_counts(duration, control_period, physics_step)
    paper_step = jit.stepper()

    def step_many(x: np.ndarray, u: np.ndarray, p: QuadParams, dt: float, n: int
                  ) -> tuple[np.ndarray, np.ndarray]:
        if outside is None:
            return paper_step(x, u, p, dt, n)
        return model.step_disturbed_many(x, u, p, dt, n, outside.drag, outside.air[k],
                                         outside.force[k], outside.torque[k])
    n = initial.shape[1]
    rows = {name: np.zeros((steps + 1, size, n)) for name, size in
            (("states", 12), ("commands", 4), ("disturbance", 4), ("applied", 4),
             ("rotor_speeds", 4))}
    x = np.array(initial, float)
    alive, ending = np.ones(n, bool), np.zeros(n, bool)
    last, diverged = np.full(n, steps), [""] * n
    failed: dict[int, Exception] = {}
    for k in range(steps + 1):
        t_ns = k * period_ns
        rows["states"][k] = x
        u, added, applied = rows["commands"][k], rows["disturbance"][k], rows["applied"][k]
        for law, columns in laws:
            u[:, columns] = _commands(law, t_ns * 1e-9, x[:, columns], references[k][:, columns],
                                      alive, columns, failed, deadline)
        if noise is not None:
            added[:] = noise[k]
        np.add(u, added, out=applied)
        bad = alive & ~np.isfinite(applied).all(axis=0)
        for i in np.flatnonzero(bad):
            failed.setdefault(int(i), ValueError(
                f"the plant would have refused the command for t = {t_ns * 1e-9:.3f} s: "
                f"{applied[:, i]}"))
        alive &= ~bad
        alive &= ~ending  # a diverged state is answered once, as the plant node does
        if k == steps or not alive.any():
            rows["rotor_speeds"][k] = rotor_speeds_many(applied, vehicles)
            break
        # Every run is stepped with its applied command, so that the rotor speeds are
        # each row's; a stopped run's new state is dropped.
        stepped, rows["rotor_speeds"][k] = step_many(x, applied, vehicles, physics_step,
                                                     substeps)
        x = stepped if alive.all() else np.where(alive, stepped, x)
        ending = alive & model.divergence_many(x, *limits)
        for i in np.flatnonzero(ending):
            why = model.divergence(x[:, i], limits[0][i], limits[1][i])
            diverged[i] = f"at t = {(k + 1) * period_ns * 1e-9:.3f} s: {why}"
            last[i] = k + 1
    t = np.arange(steps + 1) * period_ns * 1e-9
    return BatchTrajectory(t, last=last, diverged=diverged, failed=failed, **rows)


def _commands(law: Any, t: float, x: np.ndarray, refs: np.ndarray, alive: np.ndarray,
              columns: np.ndarray, failed: dict[int, Exception], deadline: Deadline
              ) -> np.ndarray:
    """The law's (4, n) output for its runs' states x (12, n); the runs it fails are
    noted in failed and stopped in alive (both indexed by the whole batch's columns)."""
    if isinstance(law, RunByRun):
        u = law.compute(t, x, refs, alive[columns], deadline)
        for i, err in law.failed.items():
            failed.setdefault(int(columns[i]), err)
            alive[columns[i]] = False
        return u
    try:
        u = np.asarray(deadline.call(t, law.compute, measurement_from_state(t, x),
                                     Reference(*refs)), float)
        return u if u.shape == x[:4].shape else np.broadcast_to(u, x[:4].shape)
    except Exception as err:  # every run of the law shares it
        for i in columns[alive[columns]]:
            failed.setdefault(int(i), err)
        alive[columns] = False
        return np.full(x[:4].shape, np.nan)


def batch_key(scenario: Scenario) -> Hashable:
    """What the runs of one batch share: the time base (duration, control period,
    physics step). Runs of different laws share a batch: each law flies its own."""
    return (scenario.named(run_keys.DURATION),
            *(scenario.value(topics.PLANT_NODE, name) for name in ("control_period", "physics_step")))


def _law_key(setup: LoopSetup) -> Hashable:
    """What the runs of one law object share: the law and its texts."""
    return setup.law_class, texts_of(setup.gains)


def runs_by_run(law_class: type) -> bool:
    """Whether the batch engine asks this law run by run (it has no ``BATCHED``)."""
    return getattr(law_class, "BATCHED", False) is not True


def simulate_scenarios(scenarios: Sequence[Scenario]) -> list[RunData | Exception]:
    """Each scenario's run, computed together: its RunData, or the exception that failed it.

    The scenarios must share a ``batch_key`` (ValueError if not); at most chunk_size are
    computed at once (a longer list in chunks, in order)."""
    if len({batch_key(s) for s in scenarios}) > 1:
        raise ValueError("the scenarios of a batch share a time base: duration, control "
                         "period, physics step")
    out: list[RunData | Exception] = []
    size = chunk_size(scenarios[0]) if scenarios else 1
    for start in range(0, len(scenarios), size):
        out += _simulate_chunk(scenarios[start:start + size])
    return out


def _simulate_chunk(scenarios: Sequence[Scenario]) -> list[RunData | Exception]:
    setups = [loop_setup(s) for s in scenarios]
    first = setups[0]
    period_ns, steps, _ = lockstep_counts(first.duration, first.control_period, first.physics_step)
    t_ns = np.arange(steps + 1) * period_ns
    groups: dict[Hashable, list[int]] = {}
    for i, setup in enumerate(setups):
        groups.setdefault(_law_key(setup), []).append(i)
    laws = [(_law([setups[i] for i in columns]), np.array(columns)) for columns in groups.values()]
    trajectory = simulate_many(
        laws, np.stack([s.schedule.table(t_ns) for s in setups], axis=-1),
        stack_vehicles([s.vehicle for s in setups]), first.duration, first.control_period,
        first.physics_step, np.stack([s.initial for s in setups], axis=-1),
        _noise(setups, t_ns),
        (np.array([s.limits[0] for s in setups]), np.array([s.limits[1] for s in setups])),
        min(s.law_timeout for s in setups), stacked_outside(setups, steps + 1))
    out: list[RunData | Exception] = []
    for i, (scenario, setup) in enumerate(zip(scenarios, setups)):
        if i in trajectory.failed:
            out.append(trajectory.failed[i])
            continue
        rows = trajectory.run(i)
        references = setup.schedule.table(t_ns[:len(rows["t"])])
        out.append(arrays_run_data(scenario, ENGINE_BATCH, trajectory.diverged[i], rows["t"],
                                   rows["states"], references, rows["commands"],
                                   rows["disturbance"], rows["applied"], rows["rotor_speeds"]))
    return out


def _law(setups: Sequence[LoopSetup]) -> Any:
    """One law object flying the runs of setups (which share a _law_key)."""
    law_class = setups[0].law_class
    if runs_by_run(law_class):
        return RunByRun(law_class, [s.gains for s in setups], [s.model for s in setups])
    return law_class(stack_values([s.gains for s in setups]),
                     stack_vehicles([s.model for s in setups]))


def _noise(setups: Sequence[LoopSetup], t_ns: np.ndarray) -> np.ndarray | None:
    """(K+1, 4, N): each run's actuator noise at every step (zero for a run without)."""
    if all(s.noise is None for s in setups):
        return None
    return np.stack([np.zeros((len(t_ns), 4)) if s.noise is None else s.noise.samples(t_ns)
                     for s in setups], axis=-1)
