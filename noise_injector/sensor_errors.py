"""Sensor errors beyond additive noise, on the measured roll, pitch, yaw (rad) and z (m)
(pure, no rclpy): a constant bias, a random walk, a delay and quantisation.

With sensor injection the noise injector republishes each state as the controller sees
it: the state of ``delay`` s before (the first state while the run is younger than
that), plus the colored noise, the bias and the random walk, each channel rounded to a
multiple of its quantum. The random walk starts at 0 at the first state and moves by
``random_walk * sqrt(dt)`` times a standard normal draw at each state (dt in s since
the one before): its standard deviation after t s is ``random_walk * sqrt(t)``, as an
IMU's bias instability is given. Its draws come from the run's seed (streams 8-11), so
a seed reproduces them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from noise_injector.colored import channel_rng

WALK_CHANNEL_OFFSET = 8   # seed streams 0-3: actuator noise, 4-7: sensor noise, 8-11: the walk


@dataclass
class SensorErrors:
    """The errors of the four measured channels (roll, pitch, yaw, z).

    bias: (4,) rad, rad, rad, m. random_walk: (4,) rad/sqrt(s), m/sqrt(s). delay: s.
    quantum: (4,) rad, m (0: not quantised). seed: the run's.
    """

    bias: Sequence[float] = (0.0, 0.0, 0.0, 0.0)
    random_walk: Sequence[float] = (0.0, 0.0, 0.0, 0.0)
    delay: float = 0.0
    quantum: Sequence[float] = (0.0, 0.0, 0.0, 0.0)
    seed: int = 0
    _walk: np.ndarray = field(default_factory=lambda: np.zeros(4), repr=False)
    _last_ns: int | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self._rngs = [channel_rng(self.seed, WALK_CHANNEL_OFFSET + i) for i in range(4)]

    @property
    def active(self) -> bool:
        """Whether any error is set (else the measured state is the noisy one, unchanged)."""
        return bool(self.delay > 0 or any(self.bias) or any(self.random_walk)
                    or any(self.quantum))

    def walk_at(self, t_ns: int) -> np.ndarray:
        """The random walk at t_ns (ns), the states' times in order: (4,) rad, m."""
        if self._last_ns is not None and t_ns > self._last_ns:
            dt = (t_ns - self._last_ns) * 1e-9
            steps = np.array([rng.standard_normal() for rng in self._rngs])
            self._walk = self._walk + np.asarray(self.random_walk, float) * math.sqrt(dt) * steps
        if self._last_ns is None or t_ns > self._last_ns:
            self._last_ns = t_ns
        return self._walk.copy()

    def offset_at(self, t_ns: int) -> np.ndarray:
        """Bias plus random walk at t_ns: what is added to the channels, (4,) rad, m."""
        return np.asarray(self.bias, float) + self.walk_at(t_ns)

    def quantised(self, values: np.ndarray) -> np.ndarray:
        """Each channel rounded to a multiple of its quantum (a quantum of 0 leaves it)."""
        q = np.asarray(self.quantum, float)
        values = np.asarray(values, float)
        return np.where(q > 0, np.round(values / np.where(q > 0, q, 1.0)) * q, values)


class DelayLine:
    """The states a delay needs: the one stamped t - delay for the state stamped t.

    States come one per control period, in order. Before delay s have passed, the first
    state stands in (the sensor had nothing older). Only as many states are kept as the
    delay spans.
    """

    def __init__(self, delay_s: float) -> None:
        self.delay_ns = int(round(delay_s * 1e9))
        self._kept: list[tuple[int, object]] = []

    def delayed(self, t_ns: int, state: object) -> object:
        """The state of t_ns - delay, once state (stamped t_ns) is taken in."""
        self._kept.append((t_ns, state))
        due = t_ns - self.delay_ns
        while len(self._kept) > 1 and self._kept[1][0] <= due:
            self._kept.pop(0)
        return self._kept[0][1]
