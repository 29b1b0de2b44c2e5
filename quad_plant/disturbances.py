"""Wind, turbulence, gusts and external forces and torques on the plant (pure, no rclpy).

The paper's model (Eqs. 17-22) has no aerodynamics. A disturbance acts through two terms
added to its accelerations, and nothing else changes:

    dv/dt    += (c * (v_air - v) + F_ext) / m     (world frame, per axis)
    d2eta/dt2 += tau_ext / I                       (per axis, as Eqs. 20-22 take U2..U4)

c (``drag_translational``, N s/m per world axis) is a linear airframe drag, v the
vehicle's world velocity at each RK4 stage, v_air the air's world velocity, F_ext (N,
world) and tau_ext (N m, body) the set forces and torques. With no disturbance set
(zero drag, zero force and torque) the plant steps the paper's model exactly, by
quad_plant.model.step; wind without drag would do nothing, so it is refused.

v_air, F_ext and tau_ext are sampled at each control step t_k and held over it, as the
command is; the drag uses the state of each stage. The air's velocity is:

- ``wind_velocity``: a steady wind (m/s, world);
- ``turbulence``: Dryden turbulence of MIL-F-8785C's low-altitude model at light,
  moderate or severe intensity (wind at 20 ft of 15, 30, 45 kt), at
  ``turbulence_altitude``, carried past the vehicle at the mean wind's speed (Taylor's
  frozen turbulence; a hovering vehicle's airspeed is the wind's). Its u component is
  along the mean wind's horizontal direction, v across it, w vertical. Each component
  is the exact discretisation of its Dryden filter, stationary from t = 0, its variance
  sigma^2 to rounding;
- ``gust_times``: 1 - cos gusts, v = V/2 (1 - cos(2 pi (t - t_i) / d)) for d =
  ``gust_duration`` s from each t_i, V = ``gust_velocity`` (CS-25.341's shape, up and
  back down).

Forces and torques: event i adds ``disturbance_force`` [3i:3i+3] and
``disturbance_torque`` [3i:3i+3] from ``disturbance_times`` [i] for
``disturbance_durations`` [i] s, 0 meaning to the end (a step). An impulse of J N s is a
pulse of J/d N for d s; the shortest is one control period.

The turbulence draws its own stream of the run's seed (the noise injector's), so a seed
reproduces it and it is independent of the noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import scipy.linalg

from quad_contract.params import Param

KNOT = 0.514444   # m/s
FOOT = 0.3048     # m
# MIL-F-8785C: the wind speed at 20 ft (kt) of each intensity; sigma_w = 0.1 W20.
TURBULENCE_W20_KT = {"light": 15.0, "moderate": 30.0, "severe": 45.0}
TURBULENCE_LEVELS = ("none", *TURBULENCE_W20_KT)
MIN_TURBULENCE_WIND = 1.0   # m/s: the mean wind that carries the turbulence, at least
TURBULENCE_STREAM = 0x7475726275   # the seed's stream of the turbulence ("turbu")

DISTURBANCE_PARAMS = [
    Param("drag_translational", [0.0, 0.0, 0.0], "linear airframe drag per world axis, "
          "c (v_air - v): how the wind acts (0: the paper's model, no aerodynamics)",
          "N s/m", length=3, low=0.0, high=100.0),
    Param("wind_velocity", [0.0, 0.0, 0.0], "steady wind, world frame", "m/s", length=3,
          low=-50.0, high=50.0),
    Param("turbulence", "none", "Dryden turbulence, MIL-F-8785C low altitude: none, light, "
          "moderate or severe", choices=TURBULENCE_LEVELS),
    Param("turbulence_altitude", 10.0, "the altitude the Dryden scales are taken at "
          "(MIL-F-8785C's low-altitude model: 10 to 1000 ft)", "m", low=3.048, high=304.8),
    Param("gust_times", [1.0], "when each 1 - cos gust starts", "s", low=0.0),
    Param("gust_duration", 1.0, "how long each gust lasts, up and back down", "s",
          strictly_positive=True, high=3600.0),
    Param("gust_velocity", [0.0, 0.0, 0.0], "each gust's peak air velocity, world frame "
          "(0: no gusts)", "m/s", length=3, low=-50.0, high=50.0),
    Param("disturbance_times", [1.0], "when each force and torque event starts", "s",
          low=0.0),
    Param("disturbance_durations", [0.0], "how long each event lasts (0: to the end, a "
          "step; at least one control period otherwise)", "s", low=0.0),
    Param("disturbance_force", [0.0, 0.0, 0.0], "each event's force, 3 per event, world "
          "frame", "N", low=-1000.0, high=1000.0),
    Param("disturbance_torque", [0.0, 0.0, 0.0], "each event's torque, 3 per event, body "
          "frame", "N m", low=-100.0, high=100.0),
]
DISTURBANCE_NAMES = tuple(p.name for p in DISTURBANCE_PARAMS)


@dataclass(frozen=True)
class DrydenAxis:
    """One Dryden component as a discrete linear system: x+ = A x + chol(Q) n, y = C x."""

    A: np.ndarray
    Q: np.ndarray     # the covariance of the drive per step
    C: np.ndarray
    P: np.ndarray     # the stationary covariance of x (C P C' = sigma^2)


def dryden_scales(level: str, altitude: float) -> tuple[np.ndarray, np.ndarray]:
    """MIL-F-8785C low altitude: (sigma_u, sigma_v, sigma_w) in m/s and (L_u, L_v, L_w) in m
    at altitude m for an intensity of TURBULENCE_W20_KT."""
    h = altitude / FOOT
    sigma_w = 0.1 * TURBULENCE_W20_KT[level] * KNOT
    sigma_uv = sigma_w / (0.177 + 0.000823 * h) ** 0.4
    length_uv = h / (0.177 + 0.000823 * h) ** 1.2 * FOOT
    return (np.array([sigma_uv, sigma_uv, sigma_w]),
            np.array([length_uv, length_uv, altitude]))


def dryden_filter(sigma: float, length: float, speed: float, order: int, dt: float
                  ) -> DrydenAxis:
    """The Dryden shaping filter of one component, discretised exactly for steps of dt s.

    order 1 (u): H(s) ~ 1 / (1 + T s); order 2 (v, w): H(s) ~ (1 + sqrt(3) T s) /
    (1 + T s)^2, T = length / speed s. Its white drive is scaled so that the output's
    stationary variance is sigma^2 exactly."""
    T = length / speed
    if order == 1:
        A, B, C = np.array([[-1.0 / T]]), np.array([[1.0]]), np.array([[1.0]])
    else:   # controllable form of (1 + sqrt(3) T s) / (T s + 1)^2
        A = np.array([[0.0, 1.0], [-1.0 / T ** 2, -2.0 / T]])
        B = np.array([[0.0], [1.0]])
        C = np.array([[1.0 / T ** 2, math.sqrt(3.0) / T]])
    unit = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    q = sigma ** 2 / float((C @ unit @ C.T)[0, 0])
    # Van Loan: the exact A_d and the drive's covariance over one step.
    n = len(A)
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -A, q * B @ B.T, A.T
    E = scipy.linalg.expm(M * dt)
    A_d = E[n:, n:].T
    Q_d = A_d @ E[:n, n:]
    return DrydenAxis(A_d, (Q_d + Q_d.T) / 2, C, q * unit)


def dryden_samples(level: str, altitude: float, speed: float, dt: float, count: int,
                   rng: np.random.Generator) -> np.ndarray:
    """(count, 3) u, v, w turbulence velocities (m/s) at steps of dt s, stationary from the
    first."""
    sigma, length = dryden_scales(level, altitude)
    out = np.empty((count, 3))
    for j, order in enumerate((1, 2, 2)):
        f = dryden_filter(sigma[j], length[j], speed, order, dt)
        drive = _root(f.Q)
        x = _root(f.P) @ rng.standard_normal(len(f.P))
        noise = rng.standard_normal((count, len(f.P)))
        for k in range(count):
            out[k, j] = float((f.C @ x)[0])
            x = f.A @ x + drive @ noise[k]
    return out


def _root(m: np.ndarray) -> np.ndarray:
    """R with R R' = m for a covariance m (positive semi-definite: Cholesky may refuse it)."""
    w, v = np.linalg.eigh(m)
    return v * np.sqrt(np.maximum(w, 0.0))


def wind_axes(wind: np.ndarray) -> np.ndarray:
    """(3, 3) columns: the u, v and w directions in the world (u along the mean wind's
    horizontal direction, x if it has none; v across it, to its left; w up)."""
    horizontal = np.array([wind[0], wind[1], 0.0])
    norm = float(np.linalg.norm(horizontal))
    u = horizontal / norm if norm > 0 else np.array([1.0, 0.0, 0.0])
    return np.column_stack([u, np.cross([0.0, 0.0, 1.0], u), [0.0, 0.0, 1.0]])


def gusts(t: np.ndarray, times: list[float], duration: float, velocity: np.ndarray
          ) -> np.ndarray:
    """(len(t), 3) the 1 - cos gusts' air velocity (m/s, world) at the times t (s)."""
    out = np.zeros((len(t), 3))
    for start in times:
        tau = t - start
        on = (tau >= 0.0) & (tau <= duration)
        out[on] += 0.5 * (1.0 - np.cos(2.0 * math.pi * tau[on] / duration))[:, None] * velocity
    return out


@dataclass(frozen=True)
class Disturbances:
    """The disturbance of every control step: rows k = 0..K at t_k.

    ``air`` (K+1, 3) m/s world, ``force`` (K+1, 3) N world, ``torque`` (K+1, 3) N m body,
    ``drag`` (3,) N s/m."""

    drag: np.ndarray
    air: np.ndarray
    force: np.ndarray
    torque: np.ndarray

    def at(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(drag, air, force, torque) held over step k."""
        return self.drag, self.air[k], self.force[k], self.torque[k]


def disturbances_set(cfg: Mapping[str, Any]) -> bool:
    """Whether the plant's parameters set any disturbance (else the paper's model)."""
    return _windy(cfg) or any(any(cfg[name]) for name in (
        "drag_translational", "disturbance_force", "disturbance_torque"))


def _windy(cfg: Mapping[str, Any]) -> bool:
    """Whether the air moves: a wind, a gust or turbulence."""
    return (any(cfg["wind_velocity"]) or any(cfg["gust_velocity"])
            or cfg["turbulence"] != "none")


def make_disturbances(cfg: Mapping[str, Any], period_ns: int, steps: int, seed: int
                      ) -> Disturbances | None:
    """The disturbances the plant's parameters set (None: none), for steps + 1 rows.

    ValueError in one line for a set that cannot act: wind without drag, turbulence
    without a mean wind, events whose lists do not match, a pulse under a period."""
    check(cfg, period_ns * 1e-9)
    if not disturbances_set(cfg):
        return None
    t_ns = np.arange(steps + 1, dtype=np.int64) * period_ns
    t = t_ns * 1e-9
    wind = np.asarray(cfg["wind_velocity"], float)
    air = np.tile(wind, (steps + 1, 1))
    if cfg["turbulence"] != "none":
        rng = np.random.default_rng([seed, TURBULENCE_STREAM])
        uvw = dryden_samples(cfg["turbulence"], cfg["turbulence_altitude"],
                             float(np.linalg.norm(wind)), period_ns * 1e-9, steps + 1, rng)
        air += uvw @ wind_axes(wind).T
    air += gusts(t, cfg["gust_times"], cfg["gust_duration"],
                 np.asarray(cfg["gust_velocity"], float))
    force, torque = np.zeros((steps + 1, 3)), np.zeros((steps + 1, 3))
    forces = np.reshape(cfg["disturbance_force"], (-1, 3))
    torques = np.reshape(cfg["disturbance_torque"], (-1, 3))
    for start, length, f, tau in zip(cfg["disturbance_times"], cfg["disturbance_durations"],
                                     forces, torques):
        start_ns = round(start * 1e9)
        on = t_ns >= start_ns
        if length > 0:
            on &= t_ns < start_ns + round(length * 1e9)
        force[on] += f
        torque[on] += tau
    return Disturbances(np.asarray(cfg["drag_translational"], float), air, force, torque)


def check(cfg: Mapping[str, Any], control_period: float) -> None:
    """ValueError (one line) for disturbance parameters that cannot act as they say."""
    n = len(cfg["disturbance_times"])
    if len(cfg["disturbance_durations"]) != n or len(cfg["disturbance_force"]) != 3 * n \
            or len(cfg["disturbance_torque"]) != 3 * n:
        raise ValueError(f"disturbance_times has {n} events: disturbance_durations needs {n} "
                         f"values, disturbance_force and disturbance_torque {3 * n} each "
                         f"(x, y, z per event)")
    short = [d for d in cfg["disturbance_durations"] if 0 < d < control_period - 1e-12]
    if short:
        raise ValueError(f"disturbance_durations {short[0]:g} s is under one control period "
                         f"({control_period:g} s): disturbances are held per step; give "
                         f"an impulse as a pulse of at least one period")
    if _windy(cfg) and not any(cfg["drag_translational"]):
        raise ValueError("wind, gusts or turbulence act on the airframe through drag: set "
                         "quad_plant drag_translational (N s/m per world axis), e.g. "
                         "[0.3, 0.3, 0.3]")
    speed = float(np.linalg.norm(cfg["wind_velocity"]))
    if cfg["turbulence"] != "none" and speed < MIN_TURBULENCE_WIND:
        raise ValueError(f"turbulence {cfg['turbulence']!r} is carried by the mean wind "
                         f"(Dryden, Taylor's frozen turbulence): wind_velocity's speed is "
                         f"{speed:g} m/s, give at least {MIN_TURBULENCE_WIND:g} m/s")
