"""The lockstep loop without ROS: plant core, a law and the step references (pure).

Same sequence as the ROS graph, through the same rule (quad_contract.stepping.Lockstep:
state at t_k, command stamped t_k, hold it for one control period), so a noise-free
graph run reproduces it exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from quad_controllers.base import ControlLaw, measurement_from_state
from quad_plant import model
from quad_plant.config import lockstep_counts
from quad_contract.vehicle import QuadParams
from quad_contract.references import Reference, StepSchedule
from quad_contract.stepping import ACCEPTED, Lockstep


@dataclass
class Trajectory:
    t: np.ndarray          # (K+1,) s
    states: np.ndarray     # (K+1, 12), see quad_plant.model
    commands: np.ndarray   # (K+1, 4) law output at each state
    references: list[Reference]


def simulate(law: ControlLaw, schedule: StepSchedule, vehicle: QuadParams, duration: float,
             control_period: float = 0.01, physics_step: float = 0.001,
             initial_state: np.ndarray | None = None,
             disturbance: Callable[[int], np.ndarray] | None = None) -> Trajectory:
    """Run the loop for duration s; disturbance(t_ns) is added to each command if given.

    Raises ValueError where the plant node would refuse a command (a non-finite one).
    """
    period_ns, steps, substeps = lockstep_counts(duration, control_period, physics_step)
    rule = Lockstep(period_ns, timeout=float("inf"))
    s = np.zeros(model.STATE_SIZE) if initial_state is None else np.array(initial_state, float)
    ts, states, commands, refs = [], [], [], []
    for k in range(steps + 1):
        t_ns = k * period_ns
        ref = schedule.at(t_ns)
        u = law.compute(measurement_from_state(t_ns * 1e-9, s), ref)
        ts.append(t_ns * 1e-9)
        states.append(s)
        commands.append(u)
        refs.append(ref)
        applied = u if disturbance is None else u + disturbance(t_ns)
        verdict = rule.offer(t_ns, applied, 0.0)
        if verdict != ACCEPTED:
            raise ValueError(f"the plant would have {verdict} the command for t = {t_ns * 1e-9:.3f} s: "
                             f"{applied}")
        held, _ = rule.apply(0.0)
        if k < steps:
            s, _ = model.step(s, held, vehicle, physics_step, substeps)
    return Trajectory(np.array(ts), np.array(states), np.array(commands), refs)
