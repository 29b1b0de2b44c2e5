"""quadsil.linearize: margins of loops worked by hand, and the PID linearised as derived."""

import math
import subprocess
import sys

import numpy as np
import pytest

from quad_contract.params import resolve
from quad_contract.vehicle import VEHICLE_PARAMS, quad_params
from quad_controllers.laws import LAWS
from quadsil.linearize import frequencies, linearize, margins, responses

T = 0.01
VEHICLE = quad_params({p.name: p.default for p in VEHICLE_PARAMS})


def test_a_discrete_integrator_loop_has_its_margins_worked_by_hand():
    """L(z) = K T / (z - 1): |L| = K T / (2 sin(w T / 2)), angle L = -90 deg - w T / 2.
    Gain crossover at w T = 2 asin(K T / 2), phase margin 90 deg - w T / 2 there; the
    phase reaches -180 deg at the Nyquist frequency, where |L| = K T / 2."""
    k = 20.0
    f = np.linspace(0.01, 60.0, 240001)   # past Nyquist, so that the phase falls through
    z = np.exp(2j * math.pi * f * T)
    m = margins(f, k * T / (z - 1.0))
    wc = 2 / T * math.asin(k * T / 2)
    assert m.gain_crossover_hz == pytest.approx(wc / (2 * math.pi), rel=1e-4)
    assert m.phase_margin_deg == pytest.approx(90.0 - math.degrees(wc * T / 2), abs=1e-3)
    assert m.phase_crossover_hz == pytest.approx(50.0, abs=1e-3)
    assert m.gain_margin_db == pytest.approx(-20 * math.log10(k * T / 2), abs=1e-3)


def test_a_loop_that_never_crosses_has_infinite_margins():
    f = np.linspace(0.1, 10.0, 100)
    m = margins(f, np.full(f.shape, 0.5 + 0j))
    assert math.isinf(m.gain_margin_db) and math.isinf(m.phase_margin_deg)


def test_the_pid_s_roll_law_linearises_to_its_gains_with_the_integrator():
    """Eq. 25 with the backward-rectangle integral and the derivative on the measured
    rate: u_k = Kp e_k + Ki T sum e - Kd rate_k, e = reference - roll."""
    gains = resolve(LAWS["pid"].PARAMS, {})
    kp, ki, kd = (gains[f"pid.{n}"][1] for n in ("kp", "ki", "kd"))
    roll = responses(lambda: LAWS["pid"](gains, VEHICLE), T, steps=50)["roll"]
    assert roll["q"].h[0] == pytest.approx(-kp, rel=1e-5)
    assert roll["q"].c == pytest.approx(-ki * T, rel=1e-5)
    assert np.allclose(roll["q"].h[1:], 0.0, atol=1e-9)
    assert roll["rate"].h[0] == pytest.approx(-kd, rel=1e-5) and roll["rate"].c == 0.0
    assert roll["reference"].h[0] == pytest.approx(kp, rel=1e-5)
    assert roll["reference"].c == pytest.approx(ki * T, rel=1e-5)


def test_the_pid_roll_loop_crosses_over_where_its_pd_on_a_double_integrator_does():
    """|Kp + Kd j w| = Ix w^2 at crossover when the integral and the hold are small there."""
    gains = resolve(LAWS["pid"].PARAMS, {})
    kp, kd = gains["pid.kp"][1], gains["pid.kd"][1]
    ix = VEHICLE.inertia_x
    w2 = (kd ** 2 + math.sqrt(kd ** 4 + 4 * ix ** 2 * kp ** 2)) / (2 * ix ** 2)
    roll = linearize("pid")["roll"]["margins"]
    assert roll.gain_crossover_hz == pytest.approx(math.sqrt(w2) / (2 * math.pi), rel=0.03)
    assert 60.0 < roll.phase_margin_deg < math.degrees(math.atan(kd * math.sqrt(w2) / kp))


def test_every_built_in_law_is_stable_at_hover_and_follows_a_slow_reference():
    """At 0.01 Hz each closed loop is near 1 (Lyapunov's yaw, the slowest, at 0.9)."""
    for law in LAWS:
        for axis, r in linearize(law).items():
            assert r["margins"].phase_margin_deg > 30.0, (law, axis)
            assert abs(r["closed_loop"][0]) == pytest.approx(1.0, abs=0.15), (law, axis)
    assert frequencies(T)[-1] < 50.0


def test_an_unknown_law_is_refused_in_one_line_with_exit_2():
    result = subprocess.run([sys.executable, "-m", "quadsil", "linearize", "nonesuch"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and result.stdout == ""
    assert len(result.stderr.strip().splitlines()) == 1 and "nonesuch" in result.stderr
