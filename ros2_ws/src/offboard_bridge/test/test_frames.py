"""Property and known-case tests of the ENU/NED and FLU/FRD conversions."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from offboard_bridge import frames as F

finite = st.floats(-1e3, 1e3, allow_nan=False)
vec3 = st.tuples(finite, finite, finite).map(np.array)
angle = st.floats(-math.pi, math.pi, allow_nan=False)
unit_quat = (
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
    .filter(lambda q: np.linalg.norm(q) > 0.1)
    .map(lambda q: np.array(q) / np.linalg.norm(q))
)


def same_rotation(a, b, tol=1e-9):
    return min(np.linalg.norm(a - b), np.linalg.norm(a + b)) < tol


def test_known_vectors():
    assert np.allclose(F.enu_to_ned([1, 2, 3]), [2, 1, -3])  # east 1, north 2, up 3
    assert np.allclose(F.ned_to_enu([0, 1, 0]), [1, 0, 0])  # NED east = ENU x
    assert np.allclose(F.flu_to_frd([1, 2, 3]), [1, -2, -3])


def test_known_yaw():
    assert F.yaw_enu_to_ned(0.0) == pytest.approx(math.pi / 2)  # facing east
    assert F.yaw_enu_to_ned(math.pi / 2) == pytest.approx(0.0)  # facing north
    assert abs(F.yaw_enu_to_ned(math.pi)) == pytest.approx(math.pi / 2)  # west = NED -90
    assert F.yaw_enu_to_ned(math.pi) == pytest.approx(-math.pi / 2)
    assert F.yaw_rate_enu_to_ned(0.3) == pytest.approx(-0.3)


def test_known_attitude():
    # level, facing north in NED (yaw 0) == level, facing north in ENU (yaw pi/2)
    q = F.quat_ned_frd_to_enu_flu(F.quat_from_euler(0, 0, 0))
    r, p, y = F.quat_to_euler(q)
    assert (r, p) == pytest.approx((0, 0), abs=1e-12) and y == pytest.approx(math.pi / 2)
    # nose up (NED pitch +0.2) is nose up in FLU too, which is a negative pitch about +y(left)
    _, p, _ = F.quat_to_euler(F.quat_ned_frd_to_enu_flu(F.quat_from_euler(0, 0.2, 0)))
    assert p == pytest.approx(-0.2)


@given(vec3)
def test_vector_round_trips(v):
    assert np.allclose(F.ned_to_enu(F.enu_to_ned(v)), v)
    assert np.allclose(F.frd_to_flu(F.flu_to_frd(v)), v)
    assert np.linalg.norm(F.enu_to_ned(v)) == pytest.approx(np.linalg.norm(v))


@given(angle, st.floats(-10, 10))
def test_yaw_round_trips(y, rate):
    assert F.wrap_pi(F.yaw_ned_to_enu(F.yaw_enu_to_ned(y)) - y) == pytest.approx(0.0, abs=1e-9)
    assert F.yaw_rate_ned_to_enu(F.yaw_rate_enu_to_ned(rate)) == rate


@settings(max_examples=200)
@given(unit_quat)
def test_quaternion_round_trip_and_vector_consistency(q):
    q2 = F.quat_enu_flu_to_ned_frd(F.quat_ned_frd_to_enu_flu(q))
    assert same_rotation(q2, q, 1e-7)
    # rotating a body vector then converting == converting then rotating
    v_frd = np.array([0.3, -1.2, 2.0])
    lhs = F.ned_to_enu(F.rotate_body_to_world(q, v_frd))
    rhs = F.rotate_body_to_world(F.quat_ned_frd_to_enu_flu(q), F.frd_to_flu(v_frd))
    assert np.allclose(lhs, rhs, atol=1e-9)


@settings(max_examples=200)
@given(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), angle)
def test_euler_mapping_matches_quaternion_mapping(r, p, y):
    er, ep, ey = F.quat_to_euler(F.quat_ned_frd_to_enu_flu(F.quat_from_euler(r, p, y)))
    xr, xp, xy = F.euler_ned_frd_to_enu_flu(r, p, y)
    assert F.wrap_pi(er - xr) == pytest.approx(0, abs=1e-7)
    assert F.wrap_pi(ep - xp) == pytest.approx(0, abs=1e-7)
    assert F.wrap_pi(ey - xy) == pytest.approx(0, abs=1e-7)


def test_ros_order():
    q = np.array([0.5, 0.1, 0.2, 0.3])
    assert F.quat_to_ros(q) == (0.1, 0.2, 0.3, 0.5)
    assert np.allclose(F.quat_from_ros(*F.quat_to_ros(q)), q)
    with pytest.raises(ValueError):
        F.quat_normalize([0, 0, 0, 0])
