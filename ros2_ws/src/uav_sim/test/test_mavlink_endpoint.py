"""Loopback tests of the PX4-SITL-like MAVLink endpoint with a pymavlink (mavutil) client."""

import os
import socket
import sys
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from kinematic_sitl import KinematicSitl, free_udp_port  # noqa: E402
from uav_sim.mavlink_endpoint import MavlinkEndpoint  # noqa: E402
from uav_sim.px4_commander import NavMode, Px4Commander  # noqa: E402

mavutil.set_dialect("common")
TM_VEL_YAWRATE = 1479


class Client:
    """A pymavlink mavutil client with a non-blocking pump that keeps the setpoint stream alive."""

    def __init__(self, port):
        self.m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
        self.latest = {}
        self.acks = []
        self.statustext = []
        self.velocity_ned = None  # (vx, vy, vz) or None: no stream

    def close(self):
        self.m.close()

    def wait_hb(self, timeout=5.0):
        hb = self.m.wait_heartbeat(timeout=timeout)
        if hb is not None:
            self.latest["HEARTBEAT"] = hb
        return hb

    def _drain(self):
        while True:
            msg = self.m.recv_match(blocking=False)
            if msg is None:
                return
            t = msg.get_type()
            self.latest[t] = msg
            if t == "COMMAND_ACK":
                self.acks.append(msg)
            elif t == "STATUSTEXT":
                self.statustext.append(msg.text)

    def pump(self, duration, until=None):
        end = time.monotonic() + duration
        next_sp = 0.0
        while time.monotonic() < end:
            if self.velocity_ned is not None and time.monotonic() >= next_sp:
                vx, vy, vz = self.velocity_ned
                self.m.mav.set_position_target_local_ned_send(
                    0, 1, 1, mavutil.mavlink.MAV_FRAME_LOCAL_NED, TM_VEL_YAWRATE, 0, 0, 0, vx, vy, vz, 0, 0, 0, 0, 0
                )
                next_sp = time.monotonic() + 0.05
            self._drain()
            if until is not None and until():
                return True
            time.sleep(0.005)
        return until() if until is not None else True

    def command(self, cmd, *params, target_system=1, timeout=2.0):
        p = list(params) + [0.0] * (7 - len(params))
        n0 = len(self.acks)
        self.m.mav.command_long_send(target_system, 1, cmd, 0, *p)
        ok = self.pump(timeout, until=lambda: any(a.command == cmd for a in self.acks[n0:]))
        if not ok:
            return None
        return next(a for a in self.acks[n0:] if a.command == cmd).result


@pytest.fixture
def sitl_and_client():
    port = free_udp_port()
    sitl = KinematicSitl(local_port=0, remote_port=port).start()
    client = Client(port)
    yield sitl, client
    client.close()
    sitl.stop()


def test_default_ports_are_px4_sitl_instance_pairs():
    c = Px4Commander()
    try:
        ep = MavlinkEndpoint(c, instance=3, local_port=0)
    except OSError:
        pytest.skip("cannot bind")
    try:
        assert ep.remote_address == ("127.0.0.1", 14543)
        assert ep.local_address[0] == "127.0.0.1"
    finally:
        ep.close()
    import inspect

    sig = inspect.signature(MavlinkEndpoint.__init__)
    assert sig.parameters["bind_host"].default == "127.0.0.1"
    from uav_sim.mavlink_endpoint import PX4_OFFBOARD_LOCAL_PORT, PX4_OFFBOARD_REMOTE_PORT

    assert (PX4_OFFBOARD_LOCAL_PORT, PX4_OFFBOARD_REMOTE_PORT) == (14580, 14540)


@pytest.mark.skipif(
    not sys.platform.startswith("linux"),
    reason="kernel receive stamps (SO_TIMESTAMPNS) are Linux-only; elsewhere the arrival is the read time",
)
def test_setpoint_arrival_is_the_datagrams_receive_time_not_the_poll_time():
    """The graph's latency figure is measured against setpoint arrivals: they must be when the datagram came in,
    not when the sim next polled its socket (every 2 ms in realtime; here 100 ms later)."""
    from uav_sim.setpoints import VehicleState

    ep = MavlinkEndpoint(Px4Commander(), local_port=0, remote_port=free_udp_port())
    tx = mavutil.mavlink_connection(f"udpout:127.0.0.1:{ep.local_address[1]}", source_system=255, source_component=190)
    try:
        sent = []
        for _ in range(3):
            sent.append(time.time())
            tx.mav.set_position_target_local_ned_send(
                0, 1, 1, mavutil.mavlink.MAV_FRAME_LOCAL_NED, TM_VEL_YAWRATE, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0, 0
            )
            time.sleep(0.02)
        time.sleep(0.1)
        polled = time.time()
        ep.poll(1.0, VehicleState())
        arrivals = list(ep.setpoint_arrivals)
        assert len(arrivals) == 3, ep.stats
        assert arrivals == sorted(arrivals)
        for t_sent, t_arrived in zip(sent, arrivals):
            assert t_sent - 0.001 <= t_arrived < polled - 0.05, (sent, arrivals, polled)
    finally:
        tx.close()
        ep.close()


def test_time_boot_ms_is_the_sim_step_time_exactly():
    """In lockstep the bridge stamps odometry with time_boot_ms (PASSTHROUGH): a step's pose must carry that step's
    time, not 1 ms less (16.15 s is 16.1499... in binary, and truncation gave 16149 ms)."""
    ep = MavlinkEndpoint(Px4Commander(), local_port=0, remote_port=free_udp_port())
    try:
        ep._t0 = 0.0
        wrong = []
        for k in range(4000):
            ep._now = round(k * 0.05, 9)  # as SimRunner advances its time
            if ep._time_boot_ms() != 50 * k:
                wrong.append((k, ep._time_boot_ms()))
        assert not wrong, wrong[:5]
    finally:
        ep.close()


def test_offboard_velocity_flight_with_mavutil(sitl_and_client):
    sitl, cl = sitl_and_client
    hb = cl.wait_hb()
    assert hb is not None
    assert hb.autopilot == mavlink2.MAV_AUTOPILOT_PX4 and hb.type == mavlink2.MAV_TYPE_QUADROTOR
    assert cl.m.target_system == 1 and hb.get_srcComponent() == 1
    assert hb.base_mode & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED

    # OFFBOARD refused before the stream runs
    assert cl.command(mavlink2.MAV_CMD_DO_SET_MODE, 1, 6, 0) == mavlink2.MAV_RESULT_TEMPORARILY_REJECTED

    cl.velocity_ned = (0.0, 0.0, 0.0)
    cl.pump(0.5)
    assert cl.command(mavlink2.MAV_CMD_DO_SET_MODE, 1, 6, 0) == mavlink2.MAV_RESULT_ACCEPTED
    assert cl.command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink2.MAV_RESULT_ACCEPTED
    assert cl.pump(
        2.0,
        until=lambda: (
            "HEARTBEAT" in cl.latest
            and cl.latest["HEARTBEAT"].base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
            and cl.latest["HEARTBEAT"].custom_mode == NavMode.OFFBOARD.custom_mode
        ),
    )
    assert cl.latest["EXTENDED_SYS_STATE"].landed_state == mavlink2.MAV_LANDED_STATE_IN_AIR

    # fly +x ENU (= east = NED y) at 1 m/s for 2 s
    p0 = cl.latest["LOCAL_POSITION_NED"]
    s0 = sitl.snapshot()
    cl.velocity_ned = (0.0, 1.0, 0.0)
    cl.pump(2.0)
    p1 = cl.latest["LOCAL_POSITION_NED"]
    s1 = sitl.snapshot()
    assert s1.position[0] - s0.position[0] == pytest.approx(2.0, abs=0.35)  # ENU x moved
    assert abs(s1.position[1] - s0.position[1]) < 0.05
    assert p1.y - p0.y == pytest.approx(2.0, abs=0.4)  # NED east
    assert abs(p1.x - p0.x) < 0.05 and abs(p1.z - p0.z) < 0.05
    assert p1.z == pytest.approx(-1.5, abs=0.05)  # NED down = -altitude
    assert p1.vy == pytest.approx(1.0, abs=0.1)
    att = cl.latest["ATTITUDE"]
    assert att.yaw == pytest.approx(1.5707963, abs=1e-3)  # ENU yaw 0 (facing east) = NED yaw +90 deg

    # stop the stream -> COM_OF_LOSS_T later the vehicle falls back to POSCTL and holds
    cl.velocity_ned = None
    assert cl.pump(3.0, until=lambda: cl.latest["HEARTBEAT"].custom_mode == NavMode.POSCTL.custom_mode)
    cl.pump(1.5)
    assert abs(cl.latest["LOCAL_POSITION_NED"].vy) < 0.1
    assert cl.latest["HEARTBEAT"].base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    assert any("offboard" in t.lower() for t in cl.statustext)
    assert sitl.commander.counters["offboard_loss"] == 1


def test_bad_crc_wrong_target_and_unknown_command(sitl_and_client):
    sitl, cl = sitl_and_client
    assert cl.wait_hb() is not None
    ep_addr = ("127.0.0.1", sitl.endpoint.local_address[1])
    raw = mavlink2.MAVLink(None, srcSystem=200, srcComponent=1)
    good = raw.command_long_encode(1, 1, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(raw)
    bad = bytearray(good)
    bad[-1] ^= 0xFF  # break the CRC
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(bytes(bad), ep_addr)
        s.sendto(b"\x00garbage\xfd\x01", ep_addr)
        time.sleep(0.3)
    assert sitl.endpoint.stats["bad_crc"] >= 1
    assert not sitl.commander.armed

    n_ack = len(cl.acks)
    assert cl.command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1, target_system=42, timeout=0.5) is None
    assert sitl.endpoint.stats["wrong_target"] >= 1
    assert not sitl.commander.armed
    assert len(cl.acks) == n_ack

    assert cl.command(31337, 1) == mavlink2.MAV_RESULT_UNSUPPORTED
    assert cl.command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0.5) == mavlink2.MAV_RESULT_DENIED
    # REQUEST_MESSAGE AUTOPILOT_VERSION is answered with an ACK and the message
    assert cl.command(mavlink2.MAV_CMD_REQUEST_MESSAGE, mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == 0
    assert cl.pump(1.0, until=lambda: "AUTOPILOT_VERSION" in cl.latest)
    # SET_MESSAGE_INTERVAL changes a stream rate
    assert cl.command(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 100000) == 0
    assert sitl.endpoint._interval["LOCAL_POSITION_NED"] == pytest.approx(0.1)


def test_set_mode_message_params_and_nan_setpoint(sitl_and_client):
    sitl, cl = sitl_and_client
    assert cl.wait_hb() is not None
    # SET_MODE (what MAVROS' set_mode sends) with a PX4 custom mode
    cl.m.mav.set_mode_send(1, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, NavMode.POSCTL.custom_mode)
    assert cl.pump(2.0, until=lambda: cl.latest["HEARTBEAT"].custom_mode == NavMode.POSCTL.custom_mode)
    # a NaN velocity setpoint is dropped and counted, and does not enable OFFBOARD
    nan = float("nan")
    for _ in range(5):
        cl.m.mav.set_position_target_local_ned_send(0, 1, 1, 1, TM_VEL_YAWRATE, 0, 0, 0, nan, 0, 0, 0, 0, 0, 0, 0)
    cl.pump(0.3)
    assert sitl.commander.counters["setpoints_rejected_nan"] == 5
    assert cl.command(mavlink2.MAV_CMD_DO_SET_MODE, 1, 6, 0) == mavlink2.MAV_RESULT_TEMPORARILY_REJECTED
    # parameters: read and set COM_OF_LOSS_T
    cl.m.mav.param_set_send(1, 1, b"COM_OF_LOSS_T", 0.5, mavlink2.MAV_PARAM_TYPE_REAL32)
    assert cl.pump(
        1.0, until=lambda: "PARAM_VALUE" in cl.latest and cl.latest["PARAM_VALUE"].param_id == "COM_OF_LOSS_T"
    )
    assert cl.latest["PARAM_VALUE"].param_value == pytest.approx(0.5)
    assert sitl.commander.params.COM_OF_LOSS_T == pytest.approx(0.5)


def test_flood_is_bounded():
    c = Px4Commander()
    ep = MavlinkEndpoint(c, local_port=0, remote_port=free_udp_port(), max_datagrams_per_poll=50)
    try:
        raw = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        hb = raw.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(raw)
        from uav_sim.setpoints import VehicleState

        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for _ in range(500):
                s.sendto(hb, ep.local_address)
        time.sleep(0.1)
        ep.poll(0.0, VehicleState())
        assert ep.stats["datagrams"] == 50
        assert ep.stats["flood_dropped"] > 0
        ep.poll(0.01, VehicleState())  # the rest is drained over the next polls, never an exception
    finally:
        ep.close()


def _drain_type(cl, mtype, n, timeout=3.0):
    got = []
    end = time.monotonic() + timeout
    while len(got) < n and time.monotonic() < end:
        msg = cl.m.recv_match(type=mtype, blocking=True, timeout=0.1)
        if msg is not None:
            got.append(msg)
    return got


def test_parameters_under_px4_names_and_deltanav_ones_apart(sitl_and_client):
    from uav_sim.px4_commander import DELTANAV_PARAM_IDS, Px4Params

    sitl, cl = sitl_and_client
    assert cl.wait_hb() is not None
    cl.m.mav.param_request_list_send(1, 1)
    values = _drain_type(cl, "PARAM_VALUE", len(Px4Params.names()))
    ids = [v.param_id for v in sorted(values, key=lambda v: v.param_index)]
    assert len(ids) == len(Px4Params.names()) == values[0].param_count
    px4 = [n for n in Px4Params.names() if n not in DELTANAV_PARAM_IDS]
    assert ids == px4 + list(DELTANAV_PARAM_IDS.values())  # PX4's first, deltanav's after them
    assert all(len(i) <= 16 for i in ids) and not set(DELTANAV_PARAM_IDS) & set(ids)
    assert all(i.startswith("DN_") for i in ids[len(px4) :]) and not any(i.startswith("DN_") for i in px4)
    types = {v.param_id: v.param_type for v in values}
    assert types["COM_OBL_RC_ACT"] == mavlink2.MAV_PARAM_TYPE_INT32
    assert types["MIS_TAKEOFF_ALT"] == types["COM_OF_LOSS_T"] == mavlink2.MAV_PARAM_TYPE_REAL32
    # a deltanav parameter read and set under its own name
    cl.m.mav.param_set_send(1, 1, b"DN_LANDED_HGT", 0.4, mavlink2.MAV_PARAM_TYPE_REAL32)
    echo = [v for v in _drain_type(cl, "PARAM_VALUE", 1) if v.param_id == "DN_LANDED_HGT"]
    assert echo and echo[0].param_value == pytest.approx(0.4)
    assert sitl.commander.params.LANDED_HEIGHT == pytest.approx(0.4)
    cl.m.mav.param_request_read_send(1, 1, b"LANDED_HEIGHT", -1)  # the field's own name is no parameter
    assert _drain_type(cl, "PARAM_VALUE", 1, timeout=0.5) == []


def test_mission_protocol_as_px4_with_no_mission(sitl_and_client):
    _, cl = sitl_and_client
    assert cl.wait_hb() is not None
    for kind in (mavlink2.MAV_MISSION_TYPE_MISSION, mavlink2.MAV_MISSION_TYPE_FENCE, mavlink2.MAV_MISSION_TYPE_RALLY):
        cl.m.mav.mission_request_list_send(1, 1, kind)
        count = _drain_type(cl, "MISSION_COUNT", 1)
        assert count and (count[0].count, count[0].mission_type) == (0, kind)
        assert (count[0].target_system, count[0].target_component) == (255, 190)
    cl.m.mav.mission_clear_all_send(1, 1)
    ack = _drain_type(cl, "MISSION_ACK", 1)
    assert ack and ack[0].type == mavlink2.MAV_MISSION_ACCEPTED
    cl.m.mav.mission_count_send(1, 1, 3)
    ack = _drain_type(cl, "MISSION_ACK", 1)
    assert ack and ack[0].type == mavlink2.MAV_MISSION_UNSUPPORTED
    cl.m.mav.mission_request_int_send(1, 1, 0)
    ack = _drain_type(cl, "MISSION_ACK", 1)
    assert ack and ack[0].type == mavlink2.MAV_MISSION_INVALID_SEQUENCE
