"""fcu_url parsing and the OFFBOARD velocity flight through FcuLink (our MAVROS core) against the
kinematic PX4 SITL stand-in of uav_sim."""

import socket
import time

import pytest

from offboard_bridge.fcu_link import FcuLink, parse_fcu_url, px4_custom_mode, px4_mode_name


def test_parse_fcu_url_mavros_syntax():
    u = parse_fcu_url("udp://:14540@127.0.0.1:14557")
    assert (u.scheme, u.bind_host, u.bind_port, u.remote_host, u.remote_port) == (
        "udp",
        "0.0.0.0",
        14540,
        "127.0.0.1",
        14557,
    )
    u = parse_fcu_url("udp://@")
    assert (u.bind_host, u.bind_port, u.remote_host, u.remote_port) == ("0.0.0.0", 14555, "", 14550)
    u = parse_fcu_url("udp://127.0.0.1:14540@/?ids=2,191")
    assert u.bind_host == "127.0.0.1" and u.ids == (2, 191)
    u = parse_fcu_url("udp-b://:14555@:14550")
    assert u.broadcast and u.remote_host == "255.255.255.255" and u.remote_port == 14550
    u = parse_fcu_url("tcp://localhost")
    assert (u.scheme, u.remote_host, u.remote_port) == ("tcp", "localhost", 5760)
    u = parse_fcu_url("tcp-l://:5761")
    assert (u.bind_host, u.bind_port) == ("0.0.0.0", 5761)
    u = parse_fcu_url("serial:///dev/ttyACM0:921600")
    assert (u.scheme, u.device, u.baudrate) == ("serial", "/dev/ttyACM0", 921600)
    u = parse_fcu_url("/dev/ttyUSB0")
    assert (u.device, u.baudrate) == ("/dev/ttyUSB0", 57600)
    u = parse_fcu_url("serial-hwfc:///dev/ttyS1:115200?ids=1,240")
    assert u.scheme == "serial-hwfc" and u.baudrate == 115200 and u.ids == (1, 240)
    for bad in ("udp://:14540", "foo://x", "udp://:abc@:1"):
        with pytest.raises(ValueError):
            parse_fcu_url(bad)


def test_mode_names():
    assert px4_mode_name(6 << 16) == "OFFBOARD"
    assert px4_mode_name((4 << 16) | (3 << 24)) == "AUTO.LOITER"
    assert px4_custom_mode("auto.land") == (4 << 16) | (6 << 24)
    assert px4_mode_name(123) == "CMODE(123)"


def free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_offboard_velocity_flight_through_fcu_link():
    ks = pytest.importorskip("kinematic_sitl")
    port = free_udp_port()
    sitl = ks.KinematicSitl(local_port=0, remote_port=port).start()
    # the same fcu_url shape MAVROS' px4 launch uses (bind our port, remote 14557 unused: we learn the sender)
    link = FcuLink(f"udp://:{port}@127.0.0.1:14557").start()
    states = []
    link.on_state.append(states.append)
    try:
        assert link.wait_connected(5.0)
        st = link.state
        assert st.connected and not st.armed and st.mode == "MANUAL" and st.system_status == 3

        def stream(v, yaw_rate, dur):
            end = time.monotonic() + dur
            while time.monotonic() < end:
                link.send_velocity(v, yaw_rate)
                time.sleep(0.05)

        assert link.arming(True, timeout=2.0) == (True, 0)
        stream([0, 0, 0], 0.0, 0.4)
        assert link.set_mode("OFFBOARD") is True
        stream([0, 0, 0], 0.0, 0.6)
        assert link.state.mode == "OFFBOARD" and link.state.armed and link.state.guided
        assert link.state.landed_state == 2  # IN_AIR

        p0 = link.local_position.position.copy()
        stream([1.0, 0.0, 0.0], 0.0, 2.0)  # +x ENU (east)
        lp = link.local_position
        assert lp.position[0] - p0[0] == pytest.approx(2.0, abs=0.4)
        assert abs(lp.position[1] - p0[1]) < 0.05 and lp.position[2] == pytest.approx(1.5, abs=0.05)
        assert lp.velocity[0] == pytest.approx(1.0, abs=0.1)
        pos, q, v_body, w_body = link.odometry()
        assert v_body[0] == pytest.approx(1.0, abs=0.1)  # facing east (yaw 0): body x = ENU x

        # turn left (yaw rate +0.5 ENU) while flying: body velocity stays forward-ish, yaw grows
        stream([0.0, 0.0, 0.0], 0.5, 1.0)
        sim_yaw = sitl.snapshot().yaw
        assert sim_yaw == pytest.approx(0.5, abs=0.15)
        assert link.attitude.angular_velocity[2] == pytest.approx(0.5, abs=0.05)

        # stream stops -> POSCTL hold
        t0 = time.monotonic()
        while link.state.mode != "POSCTL" and time.monotonic() - t0 < 3.0:
            time.sleep(0.05)
        assert link.state.mode == "POSCTL" and link.state.armed
        assert 0.9 <= time.monotonic() - t0 <= 2.5
        # disarm in the air in POSCTL is refused, as by PX4
        ok, result = link.arming(False, timeout=2.0)
        assert not ok and result == 1
        assert sitl.endpoint.stats["bad_crc"] == 0 and sitl.endpoint.stats["gcs_heartbeats"] >= 1
        assert states and states[-1].connected
    finally:
        link.close()
        sitl.stop()


def test_connection_timeout_publishes_disconnect():
    ks = pytest.importorskip("kinematic_sitl")
    port = free_udp_port()
    sitl = ks.KinematicSitl(local_port=0, remote_port=port).start()
    link = FcuLink(f"udp://127.0.0.1:{port}@", conn_timeout=0.5).start()
    states = []
    link.on_state.append(states.append)
    try:
        assert link.wait_connected(5.0)
        sitl.stop()
        time.sleep(1.8)
        assert not link.state.connected
        assert states[-1].connected is False
        assert link.arming(True, timeout=0.3) == (False, 4)
    finally:
        link.close()
