"""Offboard setpoints beyond velocity: acceleration, attitude + thrust and body rates, in the commander and over
MAVLink (SET_POSITION_TARGET_LOCAL_NED type masks, SET_ATTITUDE_TARGET) as PX4's mavlink_receiver reads them."""

import math
import os
import time

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.quaternion import QuaternionBase  # noqa: E402

from kinematic_sitl import KinematicSitl, free_udp_port, wait_for  # noqa: E402
from uav_sim.px4_commander import (  # noqa: E402
    STANDARD_GRAVITY,
    AttitudeSetpoint,
    NavMode,
    Px4Commander,
    Setpoint,
)
from uav_sim.setpoints import VehicleState  # noqa: E402

G = STANDARD_GRAVITY


def offboard_commander(first_setpoint, vel=(0.0, 0.0, 0.0), yaw=0.0):
    c = Px4Commander()
    state = VehicleState(position=np.array([1.5, 0.0, 1.5]), velocity=np.array(vel, float), yaw=yaw)
    c.reset(state)
    assert c.submit_setpoint(first_setpoint, 0.0)
    c.handle_set_mode(NavMode.OFFBOARD, 0.0)
    c.handle_arm(True, 0.0)
    return c, state


def test_acceleration_only_is_flown_as_a_velocity_demand():
    sp = Setpoint.from_type_mask(0b110000111111, acceleration=[1.0, -2.0, 0.5])  # use afx, afy, afz only
    c, state = offboard_commander(sp, vel=(0.5, 0.0, 0.0))
    fsp = c.update(0.05, state)
    lead = c.params.ACCEL_LEAD
    assert fsp.position is None and fsp.velocity.tolist() == pytest.approx([0.5 + lead, -2 * lead, 0.5 * lead])


def test_acceleration_beside_a_velocity_is_feed_forward_and_dropped():
    sp = Setpoint.from_type_mask(0b110000000111, velocity=[1.0, 0.0, 0.0], acceleration=[3.0, 3.0, 3.0])
    c, state = offboard_commander(sp)
    assert c.update(0.05, state).velocity.tolist() == pytest.approx([1.0, 0.0, 0.0])


def test_attitude_and_thrust_map_to_acceleration():
    # nose down 10 deg facing +x, hover thrust: forward acceleration g tan(10 deg), height held
    sp = AttitudeSetpoint(roll=0.0, pitch=math.radians(10.0), yaw=0.0, thrust=0.5)
    c, state = offboard_commander(sp)
    fsp = c.update(0.05, state)
    a = G * math.tan(math.radians(10.0))
    assert fsp.velocity.tolist() == pytest.approx([a * c.params.ACCEL_LEAD, 0.0, 0.0])
    assert fsp.yaw == pytest.approx(0.0)
    # facing +y (ENU yaw 90 deg), rolled right 10 deg: acceleration to the right, world +x (east)
    c.submit_setpoint(AttitudeSetpoint(roll=math.radians(10.0), pitch=0.0, yaw=math.pi / 2, thrust=0.5), 0.1)
    state.yaw = math.pi / 2
    fsp = c.update(0.1, state)
    assert fsp.velocity.tolist() == pytest.approx([a * c.params.ACCEL_LEAD, 0.0, 0.0], abs=1e-9)
    # more thrust than hover climbs; none descends (clipped to the PX4 limits)
    c.submit_setpoint(AttitudeSetpoint(roll=0.0, pitch=0.0, yaw=0.0, thrust=0.6), 0.15)
    assert c.update(0.15, state).velocity[2] == pytest.approx(G * (0.6 / 0.5 - 1.0) * c.params.ACCEL_LEAD)
    c.submit_setpoint(AttitudeSetpoint(roll=0.0, pitch=0.0, yaw=0.0, thrust=None), 0.2)
    assert c.update(0.2, state).velocity[2] == pytest.approx(-c.params.MPC_Z_VEL_MAX_DN)
    # tilt beyond MPC_TILTMAX_AIR is limited
    c.submit_setpoint(AttitudeSetpoint(roll=0.0, pitch=1.4, yaw=0.0, thrust=0.5), 0.25)
    state.yaw = 0.0
    lim = G * math.tan(math.radians(c.params.MPC_TILTMAX_AIR)) * c.params.ACCEL_LEAD
    assert c.update(0.25, state).velocity[0] == pytest.approx(lim)


def test_body_rates_turn_the_tilt_and_fly_the_yaw_rate():
    c, state = offboard_commander(AttitudeSetpoint(roll_rate=0.0, pitch_rate=0.2, yaw_rate=0.3, thrust=0.5))
    fsp = c.update(0.0, state)
    assert fsp.velocity.tolist() == pytest.approx([0.0, 0.0, 0.0]) and fsp.yaw is None
    assert fsp.yaw_rate == pytest.approx(0.3)
    t = 0.0
    for _ in range(20):  # 1 s of pitch rate 0.2 rad/s
        t += 0.05
        c.submit_setpoint(AttitudeSetpoint(roll_rate=0.0, pitch_rate=0.2, yaw_rate=0.3, thrust=0.5), t)
        fsp = c.update(t, state)
    assert fsp.velocity[0] == pytest.approx(G * math.tan(0.2) * c.params.ACCEL_LEAD, rel=1e-6)
    # a velocity setpoint in between ends the rate mode: the tilt starts from the attitude again
    c.submit_setpoint(Setpoint.velocity_yaw_rate([0, 0, 0]), t + 0.05)
    c.update(t + 0.05, state)
    c.submit_setpoint(AttitudeSetpoint(roll_rate=0.0, pitch_rate=0.2, yaw_rate=0.0, thrust=0.5), t + 0.1)
    assert c.update(t + 0.1, state).velocity[0] == pytest.approx(0.0)


def test_attitude_setpoint_problems():
    c = Px4Commander()
    assert not c.submit_setpoint(AttitudeSetpoint(thrust=0.5), 0.0)  # neither attitude nor rates
    assert not c.submit_setpoint(AttitudeSetpoint(roll=math.nan, pitch=0.0, yaw=0.0), 0.0)
    assert not c.submit_setpoint(AttitudeSetpoint(roll_rate=0.1, yaw_rate=0.1), 0.0)  # pitch rate needed too
    assert c.counters["setpoints_rejected_empty"] == 2 and c.counters["setpoints_rejected_nan"] == 1


# ------------------------------------------------------------------ over MAVLink


def quaternion_ned(roll, pitch, yaw):
    """[w, x, y, z] of the FRD -> NED rotation of these Euler angles, from pymavlink (apart from the endpoint's)."""
    return [float(v) for v in QuaternionBase([roll, pitch, yaw]).q]


@pytest.fixture
def link():
    port = free_udp_port()
    sitl = KinematicSitl(local_port=0, remote_port=port).start()
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
    assert m.wait_heartbeat(timeout=5.0) is not None
    yield sitl, m
    m.close()
    sitl.stop()


def test_set_attitude_target_in_ned_arrives_in_enu_flu(link):
    sitl, m = link
    c = sitl.commander
    q = quaternion_ned(math.radians(5.0), math.radians(-10.0), 0.0)  # FRD: right wing down, nose down, facing north
    n0 = c.counters["setpoints"]
    m.mav.set_attitude_target_send(0, 1, 1, 0b111, q, 0.0, 0.0, 0.0, 0.62)
    assert wait_for(lambda: c.counters["setpoints"] > n0, 3.0)
    sp = c.last_setpoint
    assert isinstance(sp, AttitudeSetpoint) and sp.uses_attitude
    assert (sp.roll, sp.pitch, sp.yaw) == pytest.approx((math.radians(5.0), math.radians(10.0), math.pi / 2))
    assert sp.thrust == pytest.approx(0.62) and sp.roll_rate is None and sp.yaw_rate is None
    # body rates (attitude ignored), FRD -> FLU
    m.mav.set_attitude_target_send(0, 1, 1, 128, [1, 0, 0, 0], 0.1, 0.2, 0.3, 0.5)
    assert wait_for(lambda: c.last_setpoint.uses_rates, 3.0)
    sp = c.last_setpoint
    assert (sp.roll_rate, sp.pitch_rate, sp.yaw_rate) == pytest.approx((0.1, -0.2, -0.3))


def test_offboard_attitude_flight_accelerates_where_the_vehicle_tilts(link):
    sitl, m = link
    c = sitl.commander
    q = quaternion_ned(0.0, math.radians(-8.0), 0.0)  # nose down, facing north

    def stream(seconds, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            m.mav.set_attitude_target_send(0, 1, 1, 0b111, q, 0.0, 0.0, 0.0, c.params.MPC_THR_HOVER)
            if until is not None and until():
                return True
            time.sleep(0.05)
        return until is None or until()

    stream(0.3)
    m.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0)  # OFFBOARD
    m.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    assert stream(3.0, until=lambda: c.armed and c.mode is NavMode.OFFBOARD)
    y0 = sitl.snapshot().position[1]
    stream(1.0)
    st = sitl.snapshot()
    assert st.position[1] - y0 > 0.1 and st.velocity[1] > 0.3  # north is ENU +y
    assert abs(st.velocity[2]) < 0.05  # hover thrust: the height holds


def test_attitude_target_echoes_the_attitude_setpoint_and_highres_imu_the_specific_force(link):
    sitl, m = link
    q = quaternion_ned(math.radians(5.0), math.radians(-10.0), math.radians(30.0))
    m.mav.set_attitude_target_send(0, 1, 1, 0b111, q, 0.0, 0.0, 0.0, 0.62)
    deadline = time.monotonic() + 5.0
    echo = None
    while time.monotonic() < deadline and echo is None:
        msg = m.recv_match(type="ATTITUDE_TARGET", blocking=True, timeout=1.0)
        if msg is not None and msg.thrust > 0.0:
            echo = msg
    assert echo is not None, "no ATTITUDE_TARGET after a SET_ATTITUDE_TARGET"
    assert echo.type_mask == 0b111 and echo.thrust == pytest.approx(0.62)
    sign = 1.0 if echo.q[0] * q[0] >= 0 else -1.0  # q and -q are the same rotation
    assert [sign * v for v in echo.q] == pytest.approx(q, abs=1e-5)

    imu = m.recv_match(type="HIGHRES_IMU", blocking=True, timeout=3.0)
    assert imu is not None, "no HIGHRES_IMU on the offboard link"
    assert imu.fields_updated & 0x3F == 0x3F
    # disarmed, level and still on the stand: the accelerometer reads gravity's reaction only, up in FRD is -z
    assert (imu.xacc, imu.yacc, imu.zacc) == pytest.approx((0.0, 0.0, -9.80665), abs=1e-3)
    assert (imu.xgyro, imu.ygyro, imu.zgyro) == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)
