"""Unit tests of the PX4 commander emulation (no sockets, no ROS)."""

import math

import numpy as np
import pytest

from uav_sim.px4_commander import (
    MAV_LANDED_STATE_IN_AIR,
    MAV_LANDED_STATE_ON_GROUND,
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED,
    MAV_RESULT_TEMPORARILY_REJECTED,
    NavMode,
    Px4Commander,
    Px4Params,
    Setpoint,
    decode_custom_mode,
    encode_custom_mode,
    mavros_mode_string,
)
from uav_sim.setpoints import VehicleState

DT = 0.02


def hover_state(t=0.0, pos=(1.5, 0.0, 1.5), vel=(0.0, 0.0, 0.0), yaw=0.0):
    return VehicleState(position=np.array(pos, float), velocity=np.array(vel, float), yaw=yaw, time=t)


class Stand:
    """A stand-in vehicle: integrates the commanded velocity (or P-loops to a position)."""

    def __init__(self, pos=(1.5, 0.0, 1.5)):
        self.pos = np.array(pos, float)
        self.vel = np.zeros(3)
        self.yaw = 0.0

    def step(self, fsp, dt=DT):
        if not fsp.armed:
            self.vel = np.zeros(3)
        elif fsp.velocity is not None:
            self.vel = np.array(fsp.velocity, float)
        else:
            self.vel = 0.95 * (np.array(fsp.position) - self.pos)
        self.pos = self.pos + self.vel * dt
        if fsp.yaw is not None:
            self.yaw = fsp.yaw
        else:
            self.yaw += fsp.yaw_rate * dt

    def state(self, t):
        return VehicleState(position=self.pos.copy(), velocity=self.vel.copy(), yaw=self.yaw, time=t)


def run(cmd, veh, t0, t1, setpoint=None):
    t = t0
    fsp = None
    while t < t1 - 1e-9:
        if setpoint is not None:
            cmd.submit_setpoint(setpoint, t)
        fsp = cmd.update(t, veh.state(t))
        veh.step(fsp)
        t += DT
    return t, fsp


# ------------------------------------------------------------------ encodings


def test_custom_mode_encoding_matches_px4():
    assert NavMode.OFFBOARD.custom_mode == 6 << 16 == 393216
    assert NavMode.POSCTL.custom_mode == 3 << 16
    assert NavMode.AUTO_LOITER.custom_mode == (4 << 16) | (3 << 24)
    assert NavMode.AUTO_LAND.custom_mode == (4 << 16) | (6 << 24)
    assert NavMode.AUTO_TAKEOFF.custom_mode == (4 << 16) | (2 << 24)
    assert NavMode.AUTO_RTL.custom_mode == (4 << 16) | (5 << 24)
    for m in NavMode:
        assert NavMode.from_custom_mode(m.custom_mode) is m
        assert NavMode.from_mavros(m.mavros_name) is m
        assert mavros_mode_string(m.custom_mode) == m.mavros_name
    assert decode_custom_mode(encode_custom_mode(4, 3)) == (4, 3)
    assert mavros_mode_string(99 << 16) == f"CMODE({99 << 16})"
    assert NavMode.from_mavros("offboard") is NavMode.OFFBOARD
    # non-AUTO main modes ignore the sub mode (and the reserved bits)
    assert NavMode.from_custom_mode((6 << 16) | (3 << 24) | 0x1234) is NavMode.OFFBOARD


def test_heartbeat_base_mode_flags():
    c = Px4Commander()
    assert c.base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not c.base_mode & MAV_MODE_FLAG_SAFETY_ARMED
    c.update(0.0, hover_state())
    assert c.handle_arm(True, 0.0) == MAV_RESULT_ACCEPTED
    assert c.base_mode & MAV_MODE_FLAG_SAFETY_ARMED


# ------------------------------------------------------------------ offboard contract


def test_offboard_refused_without_stream():
    c = Px4Commander()
    c.update(0.0, hover_state())
    assert c.handle_set_mode("OFFBOARD", 0.0) == MAV_RESULT_TEMPORARILY_REJECTED
    assert c.mode is NavMode.MANUAL
    # one old setpoint is not a stream
    c.submit_setpoint(Setpoint.velocity_yaw_rate([0, 0, 0]), 0.0)
    c.update(2.0, hover_state(2.0))
    assert c.handle_set_mode("OFFBOARD", 2.0) == MAV_RESULT_TEMPORARILY_REJECTED


def test_offboard_accepted_with_stream_then_arm_and_fly():
    c, veh = Px4Commander(), Stand()
    sp = Setpoint.velocity_yaw_rate([1.0, 0.0, 0.0])
    t, _ = run(c, veh, 0.0, 0.5, sp)
    assert c.handle_set_mode("OFFBOARD", t) == MAV_RESULT_ACCEPTED
    assert c.mode is NavMode.OFFBOARD
    assert c.handle_arm(True, t) == MAV_RESULT_ACCEPTED
    x0 = veh.pos[0]
    t, fsp = run(c, veh, t, t + 2.0, sp)
    assert fsp.armed and np.allclose(fsp.velocity, [1.0, 0.0, 0.0])
    assert veh.pos[0] - x0 == pytest.approx(2.0, abs=0.05)
    assert c.landed_state == MAV_LANDED_STATE_IN_AIR


def test_stream_loss_falls_back_to_position_hold_after_timeout():
    c, veh = Px4Commander(), Stand()
    sp = Setpoint.velocity_yaw_rate([1.0, 0.0, 0.0])
    t, _ = run(c, veh, 0.0, 0.5, sp)
    c.handle_set_mode("OFFBOARD", t)
    c.handle_arm(True, t)
    t, _ = run(c, veh, t, t + 1.0, sp)
    t_stop = t
    # stream stops: still OFFBOARD (last setpoint held) until COM_OF_LOSS_T has passed
    t, fsp = run(c, veh, t, t_stop + 0.9)
    assert c.mode is NavMode.OFFBOARD
    t, fsp = run(c, veh, t, t_stop + 1.2)
    assert c.mode is NavMode.POSCTL
    assert c.counters["offboard_loss"] == 1
    # it brakes then holds: after a while the vehicle is still and a position setpoint is given
    t, fsp = run(c, veh, t, t + 3.0)
    assert fsp.position is not None and fsp.armed
    assert np.linalg.norm(veh.vel) < 0.05
    # the stream coming back does not return to OFFBOARD by itself
    t, fsp = run(c, veh, t, t + 0.5, sp)
    assert c.mode is NavMode.POSCTL
    assert c.handle_set_mode("OFFBOARD", t) == MAV_RESULT_ACCEPTED


@pytest.mark.parametrize(
    "action,mode,armed",
    [
        (1, NavMode.ALTCTL, True),
        (3, NavMode.AUTO_RTL, True),
        (4, NavMode.AUTO_LAND, True),
        (5, NavMode.AUTO_LOITER, True),
        (7, NavMode.OFFBOARD, False),
        (6, NavMode.MANUAL, False),
    ],
)
def test_offboard_loss_actions(action, mode, armed):
    c, veh = Px4Commander(Px4Params(COM_OBL_RC_ACT=action)), Stand()
    sp = Setpoint.velocity_yaw_rate([0.5, 0.0, 0.0])
    t, _ = run(c, veh, 0.0, 0.3, sp)
    c.handle_set_mode("OFFBOARD", t)
    c.handle_arm(True, t)
    t, _ = run(c, veh, t, t + 0.5, sp)
    t, fsp = run(c, veh, t, t + 1.5)
    assert c.mode is mode
    assert c.armed is armed and fsp.armed is armed
    if action == 6:
        assert c.terminated and c.handle_arm(True, t) == MAV_RESULT_TEMPORARILY_REJECTED


def test_land_action_lands_and_disarms():
    c = Px4Commander(Px4Params(COM_OBL_RC_ACT=4))
    veh = Stand(pos=(0.0, 0.0, 1.0))
    sp = Setpoint.velocity_yaw_rate([0.0, 0.0, 0.0])
    t, _ = run(c, veh, 0.0, 0.3, sp)
    c.handle_set_mode("OFFBOARD", t)
    c.handle_arm(True, t)
    t, _ = run(c, veh, t, t + 0.3, sp)
    # vehicle ground: clamp at z = 0 by the loop below
    for _ in range(int(6.0 / DT)):
        fsp = c.update(t, veh.state(t))
        veh.step(fsp)
        if veh.pos[2] < 0.0:
            veh.pos[2] = 0.0
            veh.vel[:] = 0.0
        t += DT
    assert c.mode is NavMode.AUTO_LAND
    assert c.landed and not c.armed
    assert c.counters["auto_disarm_land"] == 1


# ------------------------------------------------------------------ arming


def test_arming_on_the_stand_counts_as_in_air():
    c, veh = Px4Commander(), Stand()
    c.update(0.0, veh.state(0.0))
    assert c.landed_state == MAV_LANDED_STATE_ON_GROUND  # disarmed: reported landed
    assert c.handle_arm(True, 0.0) == MAV_RESULT_ACCEPTED
    run(c, veh, 0.0, 12.0)  # hovering in MANUAL with centred sticks, far past COM_DISARM_PRFLT
    assert c.armed and c.landed_state == MAV_LANDED_STATE_IN_AIR
    # disarming in the air is allowed in MANUAL, denied in POSCTL unless forced
    c.handle_set_mode("POSCTL", 12.0)
    assert c.handle_arm(False, 12.0) == MAV_RESULT_TEMPORARILY_REJECTED and c.armed
    assert c.handle_arm(False, 12.0, force=True) == MAV_RESULT_ACCEPTED and not c.armed


def test_auto_disarm_when_not_taking_off():
    c = Px4Commander()
    veh = Stand(pos=(0.0, 0.0, 0.0))  # really on the ground
    c.update(0.0, veh.state(0.0))
    c.handle_set_mode("POSCTL", 0.0)
    assert c.handle_arm(True, 0.0) == MAV_RESULT_ACCEPTED
    run(c, veh, 0.0, 9.5)
    assert c.armed
    t, fsp = run(c, veh, 9.5, 10.5)
    assert not c.armed and not fsp.armed
    assert c.counters["auto_disarm_preflight"] == 1


def test_arming_refused_in_land_and_rtl_and_offboard_without_signal():
    c = Px4Commander()
    c.update(0.0, hover_state())
    for mode in ("AUTO.LAND", "AUTO.RTL"):
        assert c.handle_set_mode(mode, 0.0) == MAV_RESULT_ACCEPTED
        assert c.handle_arm(True, 0.0) == MAV_RESULT_TEMPORARILY_REJECTED
    c.submit_setpoint(Setpoint.velocity_yaw_rate([0, 0, 0]), 0.0)
    assert c.handle_set_mode("OFFBOARD", 0.1) == MAV_RESULT_ACCEPTED
    c.update(3.0, hover_state(3.0))
    assert c.handle_arm(True, 3.0) == MAV_RESULT_TEMPORARILY_REJECTED
    assert c.handle_set_mode("ACRO", 3.0) == MAV_RESULT_TEMPORARILY_REJECTED
    assert c.handle_set_mode("NOPE", 3.0) == MAV_RESULT_DENIED
    assert c.counters["arm_denied"] == 3


# ------------------------------------------------------------------ setpoints


def test_nan_setpoint_rejected_and_counted():
    c = Px4Commander()
    assert not c.submit_setpoint(Setpoint.velocity_yaw_rate([math.nan, 0, 0]), 0.0)
    assert not c.submit_setpoint(Setpoint.velocity_yaw_rate([0, 0, 0], yaw_rate=math.inf), 0.0)
    assert c.counters["setpoints_rejected_nan"] == 2
    assert c.last_setpoint is None
    assert c.handle_set_mode("OFFBOARD", 0.1) == MAV_RESULT_TEMPORARILY_REJECTED
    # NaN in an *ignored* field is fine (type_mask says ignore position)
    sp = Setpoint.from_type_mask(1479, position=[math.nan] * 3, velocity=[1, 0, 0], yaw=math.nan, yaw_rate=0.1)
    assert c.submit_setpoint(sp, 0.2)


def test_velocity_clipped_to_px4_limits():
    c = Px4Commander()
    assert c.submit_setpoint(Setpoint.velocity_yaw_rate([30.0, 40.0, 10.0], yaw_rate=20.0), 0.0)
    v = c.last_setpoint.velocity
    assert np.hypot(v[0], v[1]) == pytest.approx(12.0)
    assert v[0] / v[1] == pytest.approx(0.75)
    assert v[2] == pytest.approx(3.0)
    assert c.last_setpoint.yaw_rate == pytest.approx(math.radians(200.0))
    c.submit_setpoint(Setpoint.velocity_yaw_rate([0.0, 0.0, -9.0]), 0.1)
    assert c.last_setpoint.velocity[2] == pytest.approx(-1.5)
    assert c.counters["setpoints_clipped"] == 2


def test_type_mask_semantics_position_and_mixed():
    c, veh = Px4Commander(), Stand(pos=(0.0, 0.0, 1.5))
    # position only -> FlightSetpoint.position
    sp = Setpoint.from_type_mask(0b110111111000, position=[2.0, 1.0, 1.5])  # use px,py,pz only
    assert sp.uses_position and not sp.uses_velocity and sp.yaw is None and sp.yaw_rate is None
    t, _ = run(c, veh, 0.0, 0.2, sp)
    c.handle_set_mode("OFFBOARD", t)
    c.handle_arm(True, t)
    t, fsp = run(c, veh, t, t + 0.1, sp)
    assert fsp.velocity is None and np.allclose(fsp.position, [2.0, 1.0, 1.5])
    # xy velocity + z position (altitude hold) -> composed velocity
    tm = 1 | 2 | 32 | 64 | 128 | 256 | 1024  # use vx, vy, pz, yaw_rate
    sp2 = Setpoint.from_type_mask(tm, position=[0, 0, 2.0], velocity=[0.5, -0.5, 0], yaw_rate=0.3)
    t, fsp = run(c, veh, t, t + 0.1, sp2)
    assert fsp.position is None
    assert fsp.velocity[0] == pytest.approx(0.5) and fsp.velocity[1] == pytest.approx(-0.5)
    assert fsp.velocity[2] > 0.3  # climbing towards z = 2
    assert fsp.yaw is None and fsp.yaw_rate == pytest.approx(0.3)
    # absolute yaw overrides yaw rate
    sp3 = Setpoint.from_type_mask(0b000111000111, velocity=[0, 0, 0], yaw=1.0, yaw_rate=0.5)
    t, fsp = run(c, veh, t, t + 0.1, sp3)
    assert fsp.yaw == pytest.approx(1.0)


def test_empty_and_force_setpoints_rejected():
    """As PX4's mavlink_receiver: nothing in use is invalid; the force bit is refused with an acceleration only."""
    c = Px4Commander()
    assert not c.submit_setpoint(Setpoint.from_type_mask(0xFFF & ~512, position=[0, 0, 0]), 0.0)
    force_accel = Setpoint.from_type_mask(512 | 0b111, velocity=[0, 0, 0], acceleration=[0, 0, 1])
    assert not c.submit_setpoint(force_accel, 0.0)
    assert c.counters["setpoints_rejected_empty"] == 1
    assert c.counters["setpoints_rejected_unsupported"] == 1
    force_velocity = Setpoint.from_type_mask(512 | 0b111000111, velocity=[0, 0, 0], acceleration=[0, 0, 1])
    assert c.submit_setpoint(force_velocity, 0.0)


def test_clock_jump_back_keeps_ages():
    c = Px4Commander()
    c.submit_setpoint(Setpoint.velocity_yaw_rate([0, 0, 0]), 100.0)
    c.update(100.5, hover_state(100.5))
    c.update(0.5, hover_state(0.5))  # clock jumps back by 100 s
    assert c.counters["clock_backwards"] == 1
    assert c.offboard_signal_ok(0.6) and not c.offboard_signal_ok(1.2)


def test_takeoff_and_hold():
    c = Px4Commander(Px4Params(MIS_TAKEOFF_ALT=2.5))
    veh = Stand(pos=(0.0, 0.0, 0.0))
    c.update(0.0, veh.state(0.0))
    assert c.handle_takeoff(0.0) == MAV_RESULT_ACCEPTED
    assert c.handle_arm(True, 0.0) == MAV_RESULT_ACCEPTED
    run(c, veh, 0.0, 6.0)
    assert c.mode is NavMode.AUTO_LOITER
    assert veh.pos[2] == pytest.approx(2.5, abs=0.15)
    assert c.armed and not c.landed
