"""Seeded, streaming 1/f^alpha noise held for a sample time (pure, no rclpy).

Every color is white Gaussian noise through a damped form of Kasdin's fractional
difference filter, (1 - rho z^-1)^(-alpha/2) (N. J. Kasdin, Proc. IEEE 83(5), 1995):
its impulse response is Kasdin's h_k times rho^k. The damping rho = exp(-2 pi f_c Ts)
sets a low-frequency corner f_c: above it the PSD falls as 1/f^alpha, below it the PSD
is flat. That is what keeps brown noise (alpha = 2, here exactly a leaky random walk)
stationary and bounded over a run. The kernel is cut where rho^k < e^-20, so the cut
leaves no ripple in the spectrum (a plainly truncated kernel would: a moving sum has
nulls every 1/(length Ts)).

Level convention: the kernel is scaled to unit energy, so every color has unit variance;
the caller multiplies by an RMS. Equal variance across colors is what makes "the same
noise level, different color" a fair comparison. Band-limited white noise of Simulink
power P (PSD height) held for Ts has variance P/Ts, so ``rms_from_power`` gives the RMS
every color gets for a given P.

The stream is warmed up with ``length`` white samples before its first output, so it
is stationary from sample 0 and streaming one sample at a time equals ``take(n)``.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import numpy.random  # noqa: F401  (NumPy loads it on first use: in each forked injector, 12 ms)

COLOR_EXPONENTS: dict[str, float] = {
    "white": 0.0, "pink": 1.0, "brown": 2.0, "blue": -1.0, "purple": -2.0,
}
DEFAULT_CORNER_HZ = 0.02


def rms_from_power(power: float, sample_time: float) -> float:
    """RMS of band-limited white noise of power P (PSD height) held for sample_time s."""
    return math.sqrt(power / sample_time)


def damping(sample_time: float, corner_hz: float) -> float:
    """rho = exp(-2 pi f_c Ts): the pole that puts the low-frequency corner at f_c (Hz)."""
    return math.exp(-2 * math.pi * corner_hz * sample_time)


def kernel_length(alpha: float, sample_time: float, corner_hz: float) -> int:
    """Taps until rho^k < e^-20 (1 for white)."""
    if alpha == 0.0:
        return 1
    return max(2, math.ceil(20.0 / -math.log(damping(sample_time, corner_hz))))


@functools.lru_cache(maxsize=16)
def kasdin_kernel(alpha: float, length: int, rho: float = 1.0) -> np.ndarray:
    """Impulse response of (1 - rho z^-1)^(-alpha/2), length taps, scaled to unit energy
    (read-only: kept for the next stream of the same color, a batch's 16k-tap loop each)."""
    h = np.empty(length)
    h[0] = 1.0
    for k in range(1, length):
        h[k] = h[k - 1] * (k - 1 + alpha / 2) / k * rho
    h /= np.sqrt(np.sum(h * h))
    h.flags.writeable = False
    return h


class ColoredNoise:
    """One channel of unit-variance 1/f^alpha noise, one value per sample period."""

    def __init__(self, alpha: float, length: int, rng: np.random.Generator,
                 rho: float = 1.0) -> None:
        self._taps = kasdin_kernel(alpha, length, rho)[::-1].copy()  # oldest sample first
        self._rng = rng
        self._m = length
        # Each white sample is stored twice so the latest `length` are always contiguous.
        self._ring = np.empty(2 * length)
        history = rng.standard_normal(length)
        self._ring[:length] = history
        self._ring[length:] = history
        self._pos = 0

    def next(self) -> float:
        """Draw the next sample."""
        w = self._rng.standard_normal()
        self._ring[self._pos] = w
        self._ring[self._pos + self._m] = w
        self._pos = (self._pos + 1) % self._m
        return float(np.dot(self._taps, self._ring[self._pos:self._pos + self._m]))

    def take(self, n: int) -> np.ndarray:
        """Draw the next n samples at once (n calls of next()'s values, to 1e-12)."""
        window = self._ring[self._pos:self._pos + self._m]
        white = np.concatenate([window, self._rng.standard_normal(n)])
        out = _sliding_dot(white, self._taps)[1:]
        tail = white[-self._m:]
        self._ring[:self._m] = tail
        self._ring[self._m:] = tail
        self._pos = 0
        return out


_FFT_FROM_TAPS = 64  # kernels this long or longer go through the FFT


def _sliding_dot(x: np.ndarray, taps: np.ndarray) -> np.ndarray:
    """y[i] = taps . x[i:i + len(taps)] for every full window of x.

    Through the FFT once the kernel is long: take(10**6) of the run's 1,592-tap kernel
    took 1.5 to 3 s, and takes 0.34 s. next() is the plain twin; the two agree to 1e-12
    (test_streaming_equals_batch).
    """
    m = taps.size
    if m < _FFT_FROM_TAPS:
        return np.lib.stride_tricks.sliding_window_view(x, m) @ taps
    size = 1 << (x.size + m - 1).bit_length()
    full = np.fft.irfft(np.fft.rfft(x, size) * np.fft.rfft(taps[::-1], size), size)
    return full[m - 1:x.size]


def channel_rng(seed: int, channel: int) -> np.random.Generator:
    """Independent generator for one channel of one run, from a single run seed."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(channel,)))


class HeldNoise:
    """Multichannel colored noise on simulated time: each value is held for sample_time.

    ``rms`` (one entry per channel, physical units) scales the unit-variance streams.
    Times must not go backwards; the value at t belongs to sample floor(t / Ts).
    """

    def __init__(self, color: str, sample_time: float, rms: list[float], seed: int,
                 corner_hz: float = DEFAULT_CORNER_HZ, first_channel: int = 0) -> None:
        alpha = COLOR_EXPONENTS[color]
        length = kernel_length(alpha, sample_time, corner_hz)
        self._period_ns = round(sample_time * 1e9)
        self._rms = np.asarray(rms, dtype=float)
        rho = damping(sample_time, corner_hz)
        self._streams = [ColoredNoise(alpha, length, channel_rng(seed, first_channel + i), rho)
                         for i in range(len(rms))]
        self._index = -1
        self._value = np.zeros(len(rms))
        self._ahead: np.ndarray | None = None

    def reaches(self, t_ns: int) -> bool:
        """Whether at(t_ns) can answer: t_ns is not before the current sample."""
        return t_ns // self._period_ns >= self._index

    def at(self, t_ns: int) -> np.ndarray:
        """Noise vector at simulated time t_ns (integer nanoseconds)."""
        index = t_ns // self._period_ns
        if index < self._index:
            raise ValueError(f"noise asked for t={t_ns} ns, before the current sample")
        while self._index < index:
            self._value, self._ahead = (self._draw() if self._ahead is None else self._ahead), None
            self._index += 1
        return self._value.copy()

    def draw_ahead(self) -> None:
        """Draw the next sample now, so the at() that reaches it only looks it up.

        The values are those at() would draw, in the same order; this only moves the
        work (a 16k-tap dot product per channel for pink or brown) to a moment when
        nobody waits for it.
        """
        if self._ahead is None:
            self._ahead = self._draw()

    def _draw(self) -> np.ndarray:
        return np.array([s.next() for s in self._streams]) * self._rms

    def samples(self, t_ns: np.ndarray) -> np.ndarray:
        """``at`` of many times at once, from a fresh stream: (len, channels).

        t_ns: integer ns, not decreasing, from the stream's first sample on. Each channel's
        samples are drawn with ``ColoredNoise.take``, so they equal at()'s to 1e-12 (the
        batch engine's noise; tests/test_batch.py)."""
        if self._index != -1:
            raise ValueError("samples() reads a fresh stream; this one has been read")
        index = np.asarray(t_ns) // self._period_ns
        count = int(index[-1]) + 1 if len(index) else 0
        drawn = np.array([s.take(count) for s in self._streams]).T * self._rms
        self._index = count  # read: a second call would not continue where this ended
        return drawn[index]
