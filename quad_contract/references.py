"""Piecewise-constant step references on simulated time (pure, no rclpy)."""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Sequence

import numpy as np


@dataclass(frozen=True)
class Reference:
    """Attitude references (rad, Z-Y-X Euler) and altitude reference (m, world z)."""

    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    altitude: float = 0.0


class StepSchedule:
    """Reference i holds from times[i] (s) until times[i + 1]; before times[0], reference 0."""

    def __init__(self, times: Sequence[float], roll: Sequence[float], pitch: Sequence[float],
                 yaw: Sequence[float], altitude: Sequence[float]) -> None:
        n = len(times)
        if n == 0 or any(len(v) != n for v in (roll, pitch, yaw, altitude)):
            raise ValueError("reference_times and every reference list need the same, non-zero length")
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError(f"reference_times must increase strictly, got {list(times)}")
        if times[0] < 0:   # simulated time starts at 0: a step before it never happens
            raise ValueError(f"reference_times must be >= 0 s (simulated time starts at 0), "
                             f"got {list(times)}")
        self._times_ns = [round(t * 1e9) for t in times]
        self._refs = [Reference(*v) for v in zip(roll, pitch, yaw, altitude)]

    def at(self, t_ns: int) -> Reference:
        """Reference in force at simulated time t_ns (integer nanoseconds)."""
        i = bisect.bisect_right(self._times_ns, t_ns) - 1
        return self._refs[max(i, 0)]

    def table(self, t_ns: np.ndarray) -> np.ndarray:
        """``at`` of many times (integer ns): (len, 4) rows of roll, pitch, yaw (rad) and
        altitude (m)."""
        i = np.searchsorted(self._times_ns, t_ns, side="right") - 1
        refs = np.array([[r.roll, r.pitch, r.yaw, r.altitude] for r in self._refs])
        return refs[np.maximum(i, 0)]
