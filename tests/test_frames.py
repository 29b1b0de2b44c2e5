import math

import numpy as np
import pytest

from quad_contract import frames

ANGLES = [(0.0, 0.0, 0.0), (0.1, -0.2, 0.3), (-0.5, 0.4, -2.9), (1.0, 1.2, 3.0)]


@pytest.mark.parametrize("rpy", ANGLES)
def test_quaternion_round_trip(rpy):
    q = frames.euler_to_quaternion(*rpy)
    assert math.isclose(sum(c * c for c in q), 1.0, rel_tol=1e-12)
    assert frames.quaternion_to_euler(*q) == pytest.approx(rpy, abs=1e-12)


@pytest.mark.parametrize("rpy", ANGLES)
def test_rotation_matrix_third_column_is_eqs_17_to_19(rpy):
    f, t, p = rpy
    r = np.array(frames.body_to_world_matrix(*rpy))
    bracket = [math.cos(f) * math.sin(t) * math.cos(p) + math.sin(f) * math.sin(p),
               math.sin(t) * math.sin(p) * math.cos(f) - math.sin(f) * math.cos(p),
               math.cos(f) * math.cos(t)]
    assert r[:, 2] == pytest.approx(bracket, abs=1e-12)
    assert r @ r.T == pytest.approx(np.eye(3), abs=1e-12)


@pytest.mark.parametrize("rpy", ANGLES)
def test_body_and_euler_rates_are_inverse(rpy):
    rates = (0.3, -0.7, 1.1)
    pqr = frames.euler_rates_to_body_rates(rpy[0], rpy[1], *rates)
    assert frames.body_rates_to_euler_rates(rpy[0], rpy[1], *pqr) == pytest.approx(rates)


def test_world_body_vector_round_trip():
    v = (1.0, -2.0, 0.5)
    b = frames.world_to_body(v, 0.2, -0.1, 0.7)
    assert frames.body_to_world(b, 0.2, -0.1, 0.7) == pytest.approx(v)


def test_near_hover_rates_are_equal_eq8():
    assert frames.euler_rates_to_body_rates(0.0, 0.0, 0.1, 0.2, 0.3) == pytest.approx((0.1, 0.2, 0.3))


def test_wrap_angle():
    assert frames.wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert frames.wrap_angle(-0.1) == pytest.approx(-0.1)
