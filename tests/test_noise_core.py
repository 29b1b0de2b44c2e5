"""Spectral, level, streaming and seeding checks of the colored-noise core (no ROS)."""

import functools
from importlib.metadata import version

import numpy as np
import pytest

from helpers.cache import kept
from noise_injector import colored
from noise_injector.colored import COLOR_EXPONENTS, ColoredNoise, HeldNoise
from quadsil.noise_figure import plot_psds
from run_analysis.spectrum import psd_slope

TS = 0.1
FS = 1 / TS
BAND = (0.1, 1.25)  # Hz: 5x above the 0.02 Hz corner, 4x below Nyquist (5 Hz)


def _stream(color, seed=1, n=2**19):
    if seed == 1 and n <= SHARED:
        return _shared_stream(color)[:n]
    alpha = COLOR_EXPONENTS[color]
    length = colored.kernel_length(alpha, TS, colored.DEFAULT_CORNER_HZ)
    rho = colored.damping(TS, colored.DEFAULT_CORNER_HZ)
    return ColoredNoise(alpha, length, np.random.default_rng(seed), rho).take(n)


SHARED = 10**6


@functools.cache
def _shared_stream(color):
    """Seed 1's first million samples, made once per color for every test that reads them:
    a shorter take of the same stream is their prefix, to 1e-12
    (test_a_shorter_take_is_the_prefix_of_a_longer_one)."""
    alpha = COLOR_EXPONENTS[color]
    length = colored.kernel_length(alpha, TS, colored.DEFAULT_CORNER_HZ)
    rho = colored.damping(TS, colored.DEFAULT_CORNER_HZ)
    x = ColoredNoise(alpha, length, np.random.default_rng(1), rho).take(SHARED)
    x.setflags(write=False)  # shared: no test may change it
    return x


@pytest.mark.parametrize("color", sorted(COLOR_EXPONENTS))
def test_a_shorter_take_is_the_prefix_of_a_longer_one(color):
    alpha = COLOR_EXPONENTS[color]
    length = colored.kernel_length(alpha, TS, colored.DEFAULT_CORNER_HZ)
    rho = colored.damping(TS, colored.DEFAULT_CORNER_HZ)
    short = ColoredNoise(alpha, length, np.random.default_rng(2), rho).take(3000)
    long = ColoredNoise(alpha, length, np.random.default_rng(2), rho).take(7000)
    # To rounding, not bit for bit: take() sizes its FFT by n (the injector's next() is exact).
    np.testing.assert_allclose(short, long[:3000], rtol=1e-12, atol=1e-12)


def designed_slope(alpha: float, segment: int = 4096) -> float:
    """The log-log slope over BAND of the generator's own spectrum, |1 - rho e^-jw|^-alpha
    (Kasdin's filter with its corner), on the bins the Welch estimate fits: -alpha bent
    by the corner at 0.02 Hz (about 1.5 % of it)."""
    rho = colored.damping(TS, colored.DEFAULT_CORNER_HZ)
    f = np.fft.rfftfreq(segment, TS)
    f = f[(f >= BAND[0]) & (f <= BAND[1])]
    density = np.abs(1 - rho * np.exp(-2j * np.pi * f * TS)) ** -alpha
    return float(np.polyfit(np.log10(f), np.log10(density), 1)[0])


@pytest.mark.parametrize("color", sorted(COLOR_EXPONENTS))
def test_psd_slope_is_minus_alpha(color):
    """Within 0.02 of the designed slope: over 2^19 samples the estimate spreads by 0.004
    from seed to seed, and an exponent off by 0.05 fails."""
    assert designed_slope(COLOR_EXPONENTS[color]) == pytest.approx(-COLOR_EXPONENTS[color],
                                                                   abs=0.03)
    slope = psd_slope(_stream(color), FS, BAND)
    assert slope == pytest.approx(designed_slope(COLOR_EXPONENTS[color]), abs=0.02)


@pytest.mark.parametrize("color", sorted(COLOR_EXPONENTS))
def test_spectrum_is_smooth_with_no_truncation_nulls(color):
    """Neighbouring PSD bins never differ by orders of magnitude (a cut kernel's nulls)."""
    from run_analysis.spectrum import psd
    f, pxx = psd(_stream(color), FS, segment=2**14)
    keep = (f > 0.01) & (f < 4.0)
    jumps = np.abs(np.diff(np.log10(pxx[keep])))
    assert np.percentile(jumps, 99) < 0.4


@pytest.mark.parametrize("n, segment", [(4096, 256), (4095, 255), (1000, 4096)])
def test_psd_of_white_noise_integrates_to_its_variance(n, segment):
    """Parseval: a density's integral over 0 to Nyquist is the signal's variance."""
    from run_analysis.spectrum import psd
    x = np.random.default_rng(4).normal(0.0, 3.0, 2**16)[:n] + 7.0  # the mean is removed
    f, pxx = psd(x, 50.0, segment)
    m = min(n, segment)
    assert len(f) == m // 2 + 1 and f[1] == pytest.approx(50.0 / m) and f[0] == 0.0
    assert np.sum(pxx) * f[1] == pytest.approx(9.0, rel=0.15)


def test_psd_of_a_sine_holds_its_power_at_its_frequency():
    """A sine of amplitude A on a bin holds A^2 / 2 in the bins around it (Hann: three)."""
    from run_analysis.spectrum import psd
    fs, segment, amplitude = 100.0, 400, 2.0
    t = np.arange(8000) / fs
    f, pxx = psd(amplitude * np.sin(2 * np.pi * 12.5 * t), fs, segment)
    peak = int(np.argmax(pxx))
    assert f[peak] == 12.5
    assert np.sum(pxx[peak - 1:peak + 2]) * f[1] == pytest.approx(amplitude**2 / 2, rel=1e-9)


@pytest.mark.parametrize("n, segment", [(100_000, 4096), (4095, 4096), (3000, 1001), (8, 8)])
def test_psd_equals_scipy_signal_welch(n, segment, result_cache):
    """psd is NumPy so that a plot need not import scipy.signal (1 to 4 s): it must stay
    scipy.signal.welch with that function's defaults. scipy's answer is kept
    (helpers.cache.kept) under the input and the versions of scipy and NumPy."""
    from run_analysis.spectrum import psd
    x = np.random.default_rng(5).standard_normal(n).cumsum()

    def welch() -> list[list[float]]:
        from scipy.signal import welch
        return [a.tolist() for a in welch(x, fs=500.0, nperseg=min(segment, n))]

    inputs = f"{n} {segment} seed 5 at 500 Hz; scipy {version('scipy')}, numpy {version('numpy')}"
    f_ref, pxx_ref = map(np.array, kept(result_cache, f"quadsil/welch/{n}_{segment}",
                                        inputs.encode(), welch))
    f, pxx = psd(x, 500.0, segment)
    np.testing.assert_array_equal(f, f_ref)
    np.testing.assert_allclose(pxx, pxx_ref, rtol=1e-10, atol=1e-14 * pxx_ref.max())


@pytest.mark.parametrize("color", sorted(COLOR_EXPONENTS))
def test_every_color_has_unit_variance(color):
    """The kernel has unit energy, so the stream's variance is 1. A sample variance over n
    samples of a Gaussian process with autocovariance R falls short of it by the variance
    of the mean and spreads by sqrt(2/n sum R(k)^2): held here to five of that spread,
    averaged over 8 seeds (brown's long memory makes it the widest, 0.017)."""
    alpha, seeds, n = COLOR_EXPONENTS[color], 8, 2**16
    h = colored.kasdin_kernel(alpha, colored.kernel_length(alpha, TS, colored.DEFAULT_CORNER_HZ),
                              colored.damping(TS, colored.DEFAULT_CORNER_HZ))
    r = np.correlate(h, h, "full")[len(h) - 1:]
    assert r[0] == pytest.approx(1.0, rel=1e-12)
    lags = np.arange(1, len(r))
    variance_of_mean = (r[0] + 2 * np.sum((1 - lags / n) * r[1:])) / n
    spread = np.sqrt(2 / n * (r[0] ** 2 + 2 * np.sum(r[1:] ** 2)) / seeds)
    var = np.mean([np.var(_stream(color, seed=s, n=n)) for s in range(seeds)])
    assert abs(var - (1.0 - variance_of_mean)) < 5 * spread, (var, spread)


def test_white_variance_is_power_over_sample_time():
    power = 0.01
    noise = HeldNoise("white", TS, [colored.rms_from_power(power, TS)], seed=3)
    values = np.array([noise.at(k * 100_000_000)[0] for k in range(20000)])
    assert np.var(values) == pytest.approx(power / TS, rel=0.05)


def test_samples_are_held_for_exactly_the_sample_time():
    noise = HeldNoise("pink", TS, [1.0], seed=0)
    step_ns = 10_000_000  # 100 Hz control
    values = [noise.at(k * step_ns)[0] for k in range(100)]
    for k in range(100):
        assert values[k] == values[(k // 10) * 10]
    distinct = [values[k] for k in range(0, 100, 10)]
    assert len(set(distinct)) == 10


@pytest.mark.parametrize("color", sorted(COLOR_EXPONENTS))
@pytest.mark.parametrize("length", [16, 64, None], ids=["direct", "fft", "the-runs-kernel"])
def test_streaming_equals_batch(color, length):
    """take() is the fast path (a direct or an FFT product, by kernel length); next() is
    the plain one the injector streams."""
    alpha = COLOR_EXPONENTS[color]
    if length is None:
        length = colored.kernel_length(alpha, TS, colored.DEFAULT_CORNER_HZ)
    a = ColoredNoise(alpha, length, np.random.default_rng(5), 0.95)
    b = ColoredNoise(alpha, length, np.random.default_rng(5), 0.95)
    one_by_one = np.array([a.next() for _ in range(1000)])
    batch = np.concatenate([b.take(400), b.take(600)])
    assert one_by_one == pytest.approx(batch, rel=1e-12, abs=1e-12)
    assert a.next() == pytest.approx(b.next(), rel=1e-12)


@pytest.mark.parametrize("color", ["white", "brown", "purple"])
def test_stream_does_not_repeat_over_a_million_samples(color):
    x = _stream(color, n=SHARED)
    # A stream that repeats exactly, with any period below n, repeats a value.
    assert np.unique(x).size == x.size
    if color == "white":
        # Nor does it nearly repeat: a period would be a spike in the autocorrelation,
        # which for white noise is at noise level (sd 1/sqrt(n)) at every lag but 0.
        z = (x - x.mean()) / x.std()
        spectrum = np.fft.rfft(z, 2 * z.size)
        acf = np.fft.irfft(spectrum * np.conj(spectrum))[:z.size] / z.size
        assert acf[0] == pytest.approx(1.0)
        assert np.max(np.abs(acf[1:z.size // 2])) < 6 / np.sqrt(z.size)


def test_same_seed_same_noise_different_seed_different_noise():
    times = [k * 100_000_000 for k in range(500)]

    def run(seed):
        noise = HeldNoise("brown", TS, [1.0, 1.0], seed=seed)
        return np.array([noise.at(t) for t in times])

    assert np.array_equal(run(7), run(7))
    assert not np.allclose(run(7), run(8))


def test_channels_and_seeds_are_uncorrelated():
    n = 20000
    noise = HeldNoise("white", TS, [1.0, 1.0, 1.0, 1.0], seed=11)
    x = np.array([noise.at(k * 100_000_000) for k in range(n)])
    corr = np.corrcoef(x.T)
    off_diagonal = corr[~np.eye(4, dtype=bool)]
    assert np.max(np.abs(off_diagonal)) < 4 / np.sqrt(n)
    other = HeldNoise("white", TS, [1.0], seed=12)
    y = np.array([other.at(k * 100_000_000)[0] for k in range(n)])
    assert abs(np.corrcoef(x[:, 0], y)[0, 1]) < 4 / np.sqrt(n)


@pytest.mark.parametrize("step_ns", [10_000_000, 100_000_000, 250_000_000])
def test_drawing_ahead_gives_the_same_values(step_ns):
    """The injector draws each next sample after publishing; the stream must not change."""
    plain = HeldNoise("brown", TS, [1.0, 2.0], seed=4)
    ahead = HeldNoise("brown", TS, [1.0, 2.0], seed=4)
    for k in range(300):
        t = k * step_ns
        assert np.array_equal(plain.at(t), ahead.at(t))
        ahead.draw_ahead()
        ahead.draw_ahead()  # twice is the same as once


def test_time_going_backwards_is_refused():
    noise = HeldNoise("white", TS, [1.0], seed=0)
    noise.at(500_000_000)
    with pytest.raises(ValueError):
        noise.at(0)


def test_psd_plot_command_writes_a_png_and_an_svg(tmp_path):
    png, svg = plot_psds(tmp_path / "psd.png", samples=2**14)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert svg.name == "psd.svg" and b"<svg" in svg.read_bytes()[:500]


def test_the_psd_command_makes_its_folder_and_refuses_in_one_line(tmp_path, monkeypatch, capsys):
    # It printed a traceback for a missing folder (issue 44); plot makes its folder.
    from quadsil import noise_figure
    monkeypatch.setattr(noise_figure, "plot_psds", lambda path, *a, **k: plot_psds(
        path, *a, samples=2**12, **k))
    out = tmp_path / "missing" / "fig.png"
    assert noise_figure.main(["--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.with_suffix(".svg").exists()
    (tmp_path / "file").write_text("")
    assert noise_figure.main(["--out", str(tmp_path / "file" / "fig.png")]) == 2
    [line] = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(f"error: {tmp_path / 'file'}")
    with pytest.raises(SystemExit) as refused:
        noise_figure.main(["--sample-time", "0"])
    assert refused.value.code == 2


def test_held_noise_says_which_times_it_can_still_answer():
    from noise_injector.colored import HeldNoise

    noise = HeldNoise("brown", 0.1, [1.0], seed=0)
    noise.at(250_000_000)                       # sample 2
    assert noise.reaches(200_000_000) and noise.reaches(10**9)
    assert not noise.reaches(199_999_999)       # sample 1: behind the current one


def test_the_noise_colors_are_the_papers_in_its_order():
    from noise_injector.colored import COLOR_EXPONENTS
    from quad_contract.paper import PAPER_NOISES

    assert tuple(COLOR_EXPONENTS) == PAPER_NOISES
