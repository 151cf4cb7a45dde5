"""Bad MAVLink into a running sim_node's PX4-like endpoint, over real UDP: bad CRC, a target system that is not
us, unknown message ids, garbage, a flood, NaN setpoints and setpoints far beyond PX4's limits. The endpoint
drops and counts (its counters land in ``stats_file`` at shutdown), the vehicle only ever flies clipped
setpoints, the sim keeps publishing at 20 Hz, and its sockets are bound to loopback."""

import ipaddress
import json
import math
import os
import signal
import socket
import threading
import time

import pytest

from graph_helpers import Graph, ros_params, spin_until
from reliability_helpers import free_udp_ports, group_pids, note, udp_binds

os.environ.setdefault("MAVLINK20", "1")
pytestmark = pytest.mark.slow  # about 25 s


def test_sim_endpoint_bad_mavlink_flood_limits_and_loopback(tmp_path):
    import rclpy
    from nav_msgs.msg import Odometry
    from pymavlink import mavutil
    from pymavlink.dialects.v20 import common as mav
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan

    local, remote = free_udp_ports(2)
    stats_path = tmp_path / "sim_stats.json"
    with Graph(tmp_path) as g:
        proc = g.start_sim(
            *ros_params(
                mavlink_local_port=local,
                mavlink_remote_port=remote,
                num_dynamic_obstacles=0,
                layout=0,
                stats_file=stats_path,
            )
        )
        m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{remote}", source_system=255, source_component=190)
        assert m.wait_heartbeat(timeout=40) is not None, g.log("sim")
        rclpy.init()
        node = Node("probe_sim")
        scans, odom = [], []
        node.create_subscription(LaserScan, "scan", lambda s: scans.append(time.monotonic()), qos_profile_sensor_data)
        node.create_subscription(Odometry, "sim/ground_truth/odom", odom.append, qos_profile_sensor_data)
        raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        target = ("127.0.0.1", local)
        packer = mav.MAVLink(None, srcSystem=255, srcComponent=190)

        def frame(msg) -> bytes:
            return bytes(msg.pack(packer))

        try:
            # --- bad frames
            good = bytearray(frame(mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)))
            bad_crc = bytearray(good)
            bad_crc[-2] ^= 0x5A
            for _ in range(50):
                raw.sendto(bytes(bad_crc), target)
            wrong_target = frame(mav.MAVLink_command_long_message(42, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
            for _ in range(20):
                raw.sendto(wrong_target, target)
            # an unknown message id (v2 frame, id 0xABCDE, 4 payload bytes, any CRC: unknown ids cannot be checked)
            unknown = bytes([0xFD, 4, 0, 0, 1, 255, 190, 0xDE, 0xBC, 0x0A, 1, 2, 3, 4, 0x12, 0x34])
            for _ in range(20):
                raw.sendto(unknown, target)
            for _ in range(20):
                raw.sendto(b"\x00garbage that is not MAVLink\xff" * 3, target)
            time.sleep(0.5)
            hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=3)
            assert hb is not None and not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED, "armed by a bad frame"

            # --- a flood: 30 000 datagrams as fast as we can; the sim keeps its 20 Hz and its heartbeat
            def flood():
                for _ in range(30000):
                    raw.sendto(bytes(bad_crc), target)

            th = threading.Thread(target=flood)
            scans.clear()
            th.start()
            spin_until(node, lambda: not th.is_alive(), 30)
            th.join()
            scans.clear()
            spin_until(node, lambda: False, 2.0)
            rate = (len(scans) - 1) / (scans[-1] - scans[0])
            assert rate > 15.0, f"scan rate after the flood {rate:.1f} Hz"
            assert m.recv_match(type="HEARTBEAT", blocking=True, timeout=3) is not None

            # --- NaN setpoints never refresh the offboard signal; beyond-limit ones are clipped to PX4's limits
            def sp(vx, vy, vz, yr=0.0):
                m.mav.set_position_target_local_ned_send(0, 1, 1, 1, 1479, 0, 0, 0, vx, vy, vz, 0, 0, 0, 0, yr)

            for _ in range(20):
                sp(float("nan"), 0.0, 0.0)
                time.sleep(0.02)
            m.mav.command_long_send(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0)
            ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=3)
            assert ack is not None and ack.result != mav.MAV_RESULT_ACCEPTED, "OFFBOARD on a NaN-only stream"
            stop = threading.Event()

            def stream():  # climb "at 100 m/s" (NED vz = -100), yaw rate 1000 rad/s: PX4 limits 3 m/s, 200 deg/s
                while not stop.is_set():
                    sp(0.0, 0.0, -100.0, 1000.0)
                    time.sleep(0.05)

            st = threading.Thread(target=stream, daemon=True)
            st.start()
            time.sleep(0.6)
            for cmd, p1, p2 in ((mav.MAV_CMD_DO_SET_MODE, 1, 6), (mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0)):
                m.mav.command_long_send(1, 1, cmd, 0, p1, p2, 0, 0, 0, 0, 0)
                ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=3)
                assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED, (cmd, ack)
            odom.clear()
            spin_until(node, lambda: False, 5.0)
            stop.set()
            vz = [o.twist.twist.linear.z for o in odom]
            wz = [o.twist.twist.angular.z for o in odom]
            # (the sim's altitude band, 1.3-1.7 m, stops the climb early; the yaw rate shows the clip)
            assert vz and max(vz) > 0.3 and max(vz) <= 3.0 + 0.05, f"climb {max(vz):.2f} m/s, MPC_Z_VEL_MAX_UP is 3"
            wmax = max(abs(w) for w in wz)
            assert 0.5 < wmax <= math.radians(200) + 0.05, (
                f"yaw rate peaked at {wmax:.2f} rad/s; MC_YAWRATE_MAX is 200 deg/s = 3.49 rad/s"
            )
            # (the vehicle model's own yaw-rate limit is lower still; the commander's clip counter is checked below)
            for o in odom:
                assert all(math.isfinite(v) for v in (o.pose.pose.position.x, o.pose.pose.position.z))

            # --- access: the MAVLink socket is bound to loopback, and so are Fast DDS's under ./deltanav's default
            # profile (config/fastdds_loopback.xml): 127.0.0.1, or a multicast group joined on loopback only
            binds = udp_binds(group_pids(proc.pid))
            assert ("127.0.0.1", local) in binds, binds
            assert [b for b in binds if b[1] == local] == [("127.0.0.1", local)], binds
            dds = sorted({f"{a}:{p}" for a, p in binds if p != local})
            if os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE", "").endswith("fastdds_loopback.xml"):
                exposed = [b for b in binds if b[0] != "127.0.0.1" and not ipaddress.ip_address(b[0]).is_multicast]
                assert not exposed, f"sockets off loopback: {exposed} (all: {binds})"
            note(
                "sim_node",
                "access",
                "UDP sockets bound",
                len(binds),
                f"MAVLink on 127.0.0.1:{local} only; the rest are Fast DDS's ({', '.join(dds)})",
            )
            assert proc.poll() is None, "sim_node died"
        finally:
            node.destroy_node()
            rclpy.shutdown()
            m.close()
            raw.close()
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
                proc.wait(15)
    stats = json.loads(stats_path.read_text())
    mv, cm = stats["mavlink"], stats["commander"]
    assert mv["bad_crc"] >= 50 and mv["wrong_target"] >= 20 and mv["unknown"] >= 20 and mv["flood_dropped"] > 0, mv
    assert cm["setpoints_rejected_nan"] >= 20 and cm["setpoints_clipped"] > 0, cm
    assert cm["arm_requests"] == 1, "the wrong-target arm commands must not reach the commander"
    log = g.log("sim")
    assert 0 < log.count("MAVLink flood") <= 8, "the flood warning is rate-limited"
    note(
        "sim_node",
        "MAVLink",
        "bad CRC (50, then 30 000 in the flood)",
        50 + 30000,
        f"dropped: {mv['bad_crc']} parsed and counted as bad CRC, the rest dropped unparsed by the flood limit "
        "or lost in the socket buffer; nothing armed or flown",
    )
    note("sim_node", "MAVLink", "target system 42 (not us)", 20, f"dropped, counted ({mv['wrong_target']}); not armed")
    note("sim_node", "MAVLink", "unknown message id", 20, f"ignored, counted ({mv['unknown']})")
    note("sim_node", "MAVLink", "garbage datagrams", 20, "dropped, counted (bad_data)")
    note(
        "sim_node",
        "MAVLink",
        "flood (30 000 datagrams)",
        30000,
        f"{mv['flood_dropped']} dropped unparsed, scans still {rate:.0f} Hz, heartbeat on",
    )
    note(
        "sim_node",
        "setpoint",
        "NaN velocity setpoint",
        20,
        f"rejected ({cm['setpoints_rejected_nan']}), no offboard signal, OFFBOARD refused",
    )
    note(
        "sim_node",
        "setpoint",
        "vz 100 m/s up, yaw rate 1000 rad/s",
        cm["setpoints_clipped"],
        f"clipped to PX4 limits: yaw rate peaked {wmax:.2f} rad/s (limit 3.49), climb {max(vz):.2f} m/s (limit 3)",
    )
