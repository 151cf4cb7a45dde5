"""The plugin conversions of :mod:`offboard_bridge.telemetry` against MAVROS's conventions, on pymavlink messages."""

import math
import os

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mav  # noqa: E402

from offboard_bridge import frames, telemetry  # noqa: E402


def test_geodesy_round_trip_near_px4_home():
    lat, lon, alt = 47.397742, 8.545594, 488.0
    origin = telemetry.geodetic_to_ecef(lat, lon, alt)
    north = telemetry.geodetic_to_ecef(lat + math.degrees(10.0 / 6378137.0), lon, alt + 2.0)
    enu = telemetry.ecef_offset_to_enu(north - origin, lat, lon)
    assert enu == pytest.approx([0.0, 10.0, 2.0], abs=0.05)


def test_global_position_and_local_origin():
    m = mav.MAVLink_global_position_int_message(1000, 473977420, 85455940, 490000, 2000, 100, -200, -50, 9000)
    gp = telemetry.global_position(m)
    assert (gp.latitude, gp.longitude, gp.altitude, gp.relative_alt) == pytest.approx((47.397742, 8.545594, 490, 2))
    assert gp.velocity == pytest.approx([-2.0, 1.0, -0.5])  # (vy, vx, vz) / 100, as MAVROS's global_position/local
    assert gp.compass_hdg == pytest.approx(90.0)
    origin = telemetry.MapOrigin()
    assert origin.local(gp, use_relative_alt=True) == pytest.approx([0.0, 0.0, 2.0], abs=1e-6)
    no_hdg = mav.MAVLink_global_position_int_message(0, 0, 0, 0, 0, 0, 0, 0, 0xFFFF)
    assert math.isnan(telemetry.global_position(no_hdg).compass_hdg)


def test_home_position_ned_to_enu():
    m = mav.MAVLink_home_position_message(473977420, 85455940, 488000, 1.0, 2.0, -3.0, [1, 0, 0, 0], 0, 0, 0, 5)
    h = telemetry.home_position(m)
    assert (h.latitude, h.longitude, h.altitude) == pytest.approx((47.397742, 8.545594, 488.0))
    assert h.position == pytest.approx([2.0, 1.0, 3.0])
    # identity in NED is MAVROS's transform_orientation_ned_enu of it: roll pi, yaw pi/2
    assert frames.quat_to_matrix(h.orientation) == pytest.approx(frames.ENU_NED)


def test_battery_and_statustext():
    cells = [4050] * 4 + [0xFFFF] * 6
    m = mav.MAVLink_battery_status_message(0, 0, 1, 2500, cells, 150, -1, -1, 80)
    b = telemetry.battery_from_battery_status(m)
    assert b.voltage == pytest.approx(16.2) and b.cell_voltage == pytest.approx([4.05] * 4)
    assert b.current == pytest.approx(-1.5) and b.percentage == pytest.approx(0.8) and b.temperature == 25.0
    s = mav.MAVLink_sys_status_message(0, 0, 0, 100, 16200, 120, 90, 0, 0, 0, 0, 0, 0)
    b = telemetry.battery_from_sys_status(s)
    assert (b.voltage, b.current, b.percentage) == pytest.approx((16.2, -1.2, 0.9))
    t = mav.MAVLink_statustext_message(4, b"Failsafe")
    assert telemetry.statustext(t) == (4, "Failsafe")


def test_targets_and_attitude_setpoint():
    m = mav.MAVLink_position_target_local_ned_message(10, 1, 2552, 1.0, 2.0, -3.0, 0, 0, 0, 0, 0, 0, 0.0, 0.2)
    t = telemetry.target_local(m)
    assert t["position"] == pytest.approx([2.0, 1.0, 3.0]) and t["type_mask"] == 2552
    assert t["yaw"] == pytest.approx(math.pi / 2) and t["yaw_rate"] == pytest.approx(-0.2)
    q_enu = frames.quat_from_euler(0.1, -0.2, 0.7)
    q_ned, rates, thrust = telemetry.attitude_setpoint(q_enu, [0.1, 0.2, 0.3], 0.8, 1.0)
    assert rates == pytest.approx([0.1, -0.2, -0.3]) and thrust == pytest.approx(0.8)
    back = telemetry.target_attitude(mav.MAVLink_attitude_target_message(5, 0, list(q_ned), *rates, thrust))
    assert abs(float(np.dot(back["orientation"], q_enu))) == pytest.approx(1.0, abs=1e-6)
    assert back["body_rate"] == pytest.approx([0.1, 0.2, 0.3])
    assert telemetry.attitude_setpoint(q_enu, [0, 0, 0], 0.5, None) is None  # thrust without thrust_scaling
    assert telemetry.attitude_setpoint(q_enu, [0, 0, 0], 0.0, None)[2] == 0.0
    assert telemetry.attitude_setpoint(q_enu, [0, 0, 0], 0.9, 2.0)[2] == 1.0  # clipped


def test_param_values_px4_bytewise():
    name, fval = "MPC_XY_VEL_MAX", 12.0
    assert telemetry.param_value(mav.MAVLink_param_value_message(name.encode(), fval, 9, 10, 3)) == (name, 12.0)
    f, ptype = telemetry.param_encode(-7, is_int=True)
    assert ptype == 6
    assert telemetry.param_value(mav.MAVLink_param_value_message(b"COM_RC_IN_MODE", f, ptype, 10, 4))[1] == -7
