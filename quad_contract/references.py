"""The references on simulated time: steps, sine, chirp, staircase, a file (pure, no rclpy).

Each shape is the plant's data (``REFERENCE_PARAMS``, ROS parameters of the plant node);
``reference_signal`` makes it from them. Every signal gives the reference in force at a
simulated time, one at a time (``at``: the plant node and simulate) or many at once
(``table``: the batch engine), the same floats either way. Roll, pitch and yaw are in rad
(Z-Y-X Euler), the altitude in m (world z up).

- ``steps`` (the paper's): reference i holds from reference_times[i] until the next.
- ``sine``: offset + amplitude sin(2 pi f (t - start)) from ``reference_start``.
- ``chirp``: a logarithmic sweep from f0 to f1 Hz over ``reference_chirp_time`` s from
  ``reference_start`` (scipy.signal.chirp's 'logarithmic' phase), then the offset.
- ``multisine``: the harmonics k / P of a period P = ``reference_multisine_period`` s
  within ``reference_multisine_band`` Hz, in Schroeder's phases (a low crest factor),
  scaled so that the sum peaks at the amplitude; periodic, so a whole number of periods
  leaks nothing into an estimate of the frequency response;
- ``staircase``: offset + amplitude n, n = 1, 2, ... reference_stair_count, a stair every
  ``reference_stair_period`` s from ``reference_start``.
- ``file``: a CSV with the header t,roll,pitch,yaw,altitude (s, rad, rad, rad, m),
  interpolated linearly, its first row before its start and its last after its end.

Outside ``steps`` every axis has its offset before ``reference_start``, and an axis whose
amplitude is 0 holds its offset throughout: a sine on roll alone is amplitude [a, 0, 0, 0].
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from quad_contract.params import Param

STEPS, SINE, CHIRP, MULTISINE, STAIRCASE, FILE = (
    "steps", "sine", "chirp", "multisine", "staircase", "file")
REFERENCE_SHAPES = (STEPS, SINE, CHIRP, MULTISINE, STAIRCASE, FILE)
# The shapes whose changes are steps, each scored by rise, overshoot and settling; the
# others are scored as tracking (run_analysis.metrics.tracking_metrics).
STEP_SHAPES = (STEPS, STAIRCASE)
FILE_COLUMNS = ("t", "roll", "pitch", "yaw", "altitude")
REFERENCE_SHAPE = "reference_shape"  # the parameter, and the manifest's key for it
REFERENCE_FILE = "reference_file"

REFERENCE_PARAMS = [
    Param(REFERENCE_SHAPE, STEPS, "what the references are: steps (reference_times and the "
          "lists), sine, chirp, multisine, staircase or file (quad_contract/references.py)",
          choices=REFERENCE_SHAPES),
    Param("reference_times", [0.0, 1.0], "steps: times at which the references change", "s"),
    Param("reference_roll", [0.0, 0.1], "steps: roll reference from each reference time",
          "rad", low=-0.5, high=0.5),
    Param("reference_pitch", [0.0, 0.1], "steps: pitch reference from each reference time",
          "rad", low=-0.5, high=0.5),
    Param("reference_yaw", [0.0, 0.1], "steps: yaw reference from each reference time",
          "rad", low=-3.14159, high=3.14159),
    Param("reference_altitude", [0.0, 1.0], "steps: altitude reference from each reference "
          "time", "m", low=-100.0, high=100.0),
    Param("reference_offset", [0.0, 0.0, 0.0, 1.0], "sine, chirp, multisine, staircase: roll, pitch, "
          "yaw (rad) and altitude (m) before reference_start and about which each moves",
          length=4, low=-100.0, high=100.0),
    Param("reference_amplitude", [0.1, 0.0, 0.0, 0.0], "sine, chirp, multisine: each axis's amplitude; "
          "staircase: each stair's height (rad, rad, rad, m; 0 holds the offset)", length=4,
          low=-10.0, high=10.0),
    Param("reference_start", 1.0, "sine, chirp, multisine, staircase: when the signal starts", "s",
          low=0.0),
    Param("reference_frequency", 0.5, "sine: frequency", "Hz", strictly_positive=True,
          high=500.0),
    Param("reference_chirp_frequencies", [0.1, 5.0], "chirp: first and last frequency", "Hz",
          length=2, strictly_positive=True, high=500.0),
    Param("reference_chirp_time", 20.0, "chirp: how long the sweep lasts", "s",
          strictly_positive=True),
    Param("reference_multisine_band", [0.1, 5.0], "multisine: the lowest and highest "
          "frequency", "Hz", length=2, strictly_positive=True, high=500.0),
    Param("reference_multisine_period", 10.0, "multisine: its period (its harmonics are "
          "k / period)", "s", strictly_positive=True, high=3600.0),
    Param("reference_stair_period", 2.0, "staircase: time between stairs", "s",
          strictly_positive=True),
    Param("reference_stair_count", 4, "staircase: how many stairs", low=1, high=10000),
    Param(REFERENCE_FILE, "", "file: a CSV of t,roll,pitch,yaw,altitude (s, rad, m)"),
]


@dataclass(frozen=True)
class Reference:
    """Attitude references (rad, Z-Y-X Euler) and altitude reference (m, world z)."""

    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    altitude: float = 0.0


class ReferenceSignal:
    """A reference as a function of time: ``values`` of many times, the rest from it."""

    shape = ""

    def values(self, t: np.ndarray) -> np.ndarray:
        """(len, 4) roll, pitch, yaw (rad) and altitude (m) at the times t (s)."""
        raise NotImplementedError

    def at(self, t_ns: int) -> Reference:
        """The reference in force at simulated time t_ns (integer nanoseconds)."""
        return Reference(*(float(v) for v in self.table(np.array([t_ns]))[0]))

    def table(self, t_ns: np.ndarray) -> np.ndarray:
        """``at`` of many times (integer ns): (len, 4) rows of roll, pitch, yaw (rad) and
        altitude (m)."""
        return self.values(np.asarray(t_ns, dtype=np.int64) * 1e-9)


class StepSchedule(ReferenceSignal):
    """Reference i holds from times[i] (s) until times[i + 1]; before times[0], reference 0."""

    shape = STEPS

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
        self._rows = np.array([[r.roll, r.pitch, r.yaw, r.altitude] for r in self._refs])

    def at(self, t_ns: int) -> Reference:
        i = bisect.bisect_right(self._times_ns, t_ns) - 1
        return self._refs[max(i, 0)]

    def table(self, t_ns: np.ndarray) -> np.ndarray:
        # Integer nanoseconds, as ``at`` compares them: a step lands on its sample exactly.
        i = np.searchsorted(self._times_ns, t_ns, side="right") - 1
        return self._rows[np.maximum(i, 0)]


class _FromStart(ReferenceSignal):
    """offset + amplitude * wave(t - start) from start on, the offset before it."""

    def __init__(self, offset: Sequence[float], amplitude: Sequence[float], start: float) -> None:
        self.offset = np.asarray(offset, float)
        self.amplitude = np.asarray(amplitude, float)
        self.start = float(start)

    def wave(self, tau: np.ndarray) -> np.ndarray:
        """The unit signal at tau >= 0 s after the start."""
        raise NotImplementedError

    def values(self, t: np.ndarray) -> np.ndarray:
        tau = np.asarray(t, float) - self.start
        wave = np.where(tau >= 0.0, self.wave(np.maximum(tau, 0.0)), 0.0)
        return self.offset + wave[:, None] * self.amplitude


class Sine(_FromStart):
    """offset + amplitude sin(2 pi frequency (t - start)), frequency in Hz."""

    shape = SINE

    def __init__(self, offset: Sequence[float], amplitude: Sequence[float], start: float,
                 frequency: float) -> None:
        super().__init__(offset, amplitude, start)
        self.frequency = float(frequency)

    def wave(self, tau: np.ndarray) -> np.ndarray:
        return np.sin(2.0 * math.pi * self.frequency * tau)


class Chirp(_FromStart):
    """A logarithmic sweep, f(tau) = f0 (f1/f0)^(tau/T) Hz for 0 <= tau <= T, then 0."""

    shape = CHIRP

    def __init__(self, offset: Sequence[float], amplitude: Sequence[float], start: float,
                 frequencies: Sequence[float], sweep_time: float) -> None:
        super().__init__(offset, amplitude, start)
        self.f0, self.f1 = (float(f) for f in frequencies)
        if self.f1 <= self.f0:
            raise ValueError(f"reference_chirp_frequencies must rise, got {list(frequencies)}")
        self.sweep_time = float(sweep_time)

    def frequency(self, tau: np.ndarray) -> np.ndarray:
        """The instantaneous frequency (Hz) tau s into the sweep."""
        return self.f0 * (self.f1 / self.f0) ** (np.asarray(tau, float) / self.sweep_time)

    def wave(self, tau: np.ndarray) -> np.ndarray:
        # The phase is the integral of 2 pi f: 2 pi f0 T (k^(tau/T) - 1) / ln k, k = f1/f0.
        k = self.f1 / self.f0
        phase = 2.0 * math.pi * self.f0 * self.sweep_time / math.log(k) * (
            k ** (tau / self.sweep_time) - 1.0)
        return np.where(tau <= self.sweep_time, np.sin(phase), 0.0)


class Multisine(_FromStart):
    """Schroeder-phased harmonics k / period within band Hz, peaking at 1 before scaling."""

    shape = MULTISINE

    def __init__(self, offset: Sequence[float], amplitude: Sequence[float], start: float,
                 band: Sequence[float], period: float) -> None:
        super().__init__(offset, amplitude, start)
        low, high = (float(f) for f in band)
        first, last = math.ceil(low * period - 1e-9), math.floor(high * period + 1e-9)
        if not 0 < low < high or last < first:
            raise ValueError(f"reference_multisine_band {list(band)} Hz holds no harmonic of "
                             f"1/{period:g} s: give a rising band at least 1/period wide")
        self.harmonics = np.arange(first, last + 1)
        self.period = float(period)
        n = len(self.harmonics)
        self.phases = -math.pi * np.arange(1, n + 1) * np.arange(n) / n   # Schroeder's
        grid = np.linspace(0.0, self.period, 20 * int(last) + 1000, endpoint=False)
        self.scale = 1.0 / float(np.max(np.abs(self._sum(grid))))

    def frequencies(self) -> np.ndarray:
        """The harmonics' frequencies (Hz)."""
        return self.harmonics / self.period

    def _sum(self, tau: np.ndarray) -> np.ndarray:
        arguments = 2.0 * math.pi * np.outer(tau, self.frequencies()) + self.phases
        return np.sum(np.cos(arguments), axis=-1)

    def wave(self, tau: np.ndarray) -> np.ndarray:
        # The sum at tau = 0 is not 0: the reference jumps once, at the start.
        return self.scale * self._sum(np.asarray(tau, float))


class Staircase(_FromStart):
    """offset + amplitude n, the n-th stair from start + (n - 1) period, n <= count."""

    shape = STAIRCASE

    def __init__(self, offset: Sequence[float], amplitude: Sequence[float], start: float,
                 period: float, count: int) -> None:
        super().__init__(offset, amplitude, start)
        self.period, self.count = float(period), int(count)

    def wave(self, tau: np.ndarray) -> np.ndarray:
        # Rounded to the nanosecond first, so that a stair lands on its sample as a step does.
        stairs = np.floor(np.round(tau * 1e9) / round(self.period * 1e9)) + 1.0
        return np.minimum(stairs, self.count)


class FromFile(ReferenceSignal):
    """A trajectory of rows (t s, roll, pitch, yaw rad, altitude m), linearly interpolated."""

    shape = FILE

    def __init__(self, rows: np.ndarray, source: str = "") -> None:
        rows = np.asarray(rows, float)
        where = f"reference_file {source}: " if source else ""
        if rows.ndim != 2 or rows.shape[1] != len(FILE_COLUMNS) or len(rows) < 2:
            raise ValueError(f"{where}expected at least 2 rows of {','.join(FILE_COLUMNS)}")
        if not np.all(np.isfinite(rows)):
            raise ValueError(f"{where}every value must be a finite number")
        if np.any(np.diff(rows[:, 0]) <= 0):
            raise ValueError(f"{where}t must increase strictly")
        self.rows = rows

    @classmethod
    def read(cls, path: str | Path) -> "FromFile":
        """The CSV at path (header t,roll,pitch,yaw,altitude); ValueError in one line."""
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as err:
            raise ValueError(f"reference_file {str(path)!r}: {err.strerror}") from None
        header, *lines = [line for line in text.splitlines() if line.strip()]
        names = tuple(n.strip() for n in header.split(","))
        if names != FILE_COLUMNS:
            raise ValueError(f"reference_file {str(path)!r}: its header must be "
                             f"{','.join(FILE_COLUMNS)}, got {header.strip()!r}")
        try:
            rows = np.array([[float(v) for v in line.split(",")] for line in lines])
        except ValueError:
            raise ValueError(f"reference_file {str(path)!r}: every value must be a "
                             f"number") from None
        return cls(rows, repr(str(path)))

    def values(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, float)
        return np.stack([np.interp(t, self.rows[:, 0], self.rows[:, i]) for i in range(1, 5)],
                        axis=-1)


def reference_signal(cfg: Mapping[str, Any]) -> ReferenceSignal:
    """The reference that a plant's parameters (REFERENCE_PARAMS, resolved) describe.

    ValueError, in one line, for a schedule or file that cannot be one."""
    shape = cfg.get(REFERENCE_SHAPE, STEPS)
    if shape == STEPS:
        return StepSchedule(*(cfg[f"reference_{n}"]
                              for n in ("times", "roll", "pitch", "yaw", "altitude")))
    if shape == FILE:
        if not cfg["reference_file"]:
            raise ValueError("reference_shape 'file' needs reference_file, a CSV of "
                             + ",".join(FILE_COLUMNS))
        return FromFile.read(cfg["reference_file"])
    common = (cfg["reference_offset"], cfg["reference_amplitude"], cfg["reference_start"])
    if shape == SINE:
        return Sine(*common, cfg["reference_frequency"])
    if shape == CHIRP:
        return Chirp(*common, cfg["reference_chirp_frequencies"], cfg["reference_chirp_time"])
    if shape == MULTISINE:
        return Multisine(*common, cfg["reference_multisine_band"],
                         cfg["reference_multisine_period"])
    if shape == STAIRCASE:
        return Staircase(*common, cfg["reference_stair_period"], cfg["reference_stair_count"])
    raise ValueError(f"reference_shape {shape!r}: expected one of {', '.join(REFERENCE_SHAPES)}")


def reference_names() -> list[str]:
    """The plant's reference parameters, by name."""
    return [p.name for p in REFERENCE_PARAMS]
