"""Bad input into a running bridge_node (the MAVROS emulation), both sides: setpoints with NaN/inf or far beyond
PX4's limits from ROS, and bad MAVLink from the FCU side (a fake PX4 on loopback UDP: heartbeats from another
system id, bad CRC, garbage, a flood, then silence). What reaches the FCU is checked on the wire."""

import math
import os
import time

import pytest

from graph_helpers import Graph, spin_until
from reliability_helpers import FcuStandIn, free_udp_ports, group_pids, note, udp_binds

os.environ.setdefault("MAVLINK20", "1")


def bridge_and_probe(g, fcu_port: int, bridge_port: int, probe: str, *params: str):
    """A bridge_node pointed at the fake FCU, and a probe node that records mavros/state and can publish cmd_vel."""
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from mavros_msgs.msg import State
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data

    proc = g.start_bridge("-p", f"fcu_url:=udp://127.0.0.1:{bridge_port}@127.0.0.1:{fcu_port}", *params)
    rclpy.init()
    node = Node(probe)
    states: list[State] = []
    node.create_subscription(
        State, "mavros/state", states.append, QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    )
    cmd = node.create_publisher(TwistStamped, "mavros/setpoint_velocity/cmd_vel", qos_profile_sensor_data)
    return proc, node, states, cmd


@pytest.mark.slow
def test_bridge_bad_setpoints_and_bad_fcu_traffic(tmp_path):
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from mavros_msgs.msg import PositionTarget
    from rclpy.qos import qos_profile_sensor_data

    fcu_port, bridge_port = free_udp_ports(2)
    fcu = FcuStandIn(fcu_port, bridge_port)
    with Graph(tmp_path) as g:
        proc, node, states, cmd = bridge_and_probe(g, fcu_port, bridge_port, "probe_bridge", "-p", "conn_timeout:=2.0")
        raw = node.create_publisher(PositionTarget, "mavros/setpoint_raw/local", qos_profile_sensor_data)

        def spin(sec, hb=None):
            end = time.monotonic() + sec
            while time.monotonic() < end:
                if hb is not None:
                    fcu.send(fcu.heartbeat_bytes(hb))
                rclpy.spin_once(node, timeout_sec=0.05)
                fcu.pump()
                time.sleep(0.05)

        try:
            assert spin_until(node, lambda: bool(states), 30), "no mavros/state:\n" + g.log("bridge")[-2000:]
            # the FCU side: heartbeats from system 7 (not our target), bad CRC and garbage, a flood: never connected
            hb = bytearray(fcu.heartbeat_bytes(1))
            hb[-1] ^= 0xFF
            for _ in range(30):
                fcu.send(bytes(hb))
                fcu.send(b"\xfd\x09garbage\x00\x00\x00")
            spin(1.5, hb=7)
            assert not any(s.connected for s in states), "connected to a heartbeat with a bad CRC / another system"
            note("bridge_node", "MAVLink", "heartbeat from unexpected system id 7", 15, "ignored, stays disconnected")
            note("bridge_node", "MAVLink", "bad CRC", 30, "dropped, stays disconnected")
            note("bridge_node", "MAVLink", "garbage datagram", 30, "dropped")
            for _ in range(3000):
                fcu.send(bytes(hb))
            spin(2.0, hb=1)
            assert states[-1].connected and states[-1].mode == "OFFBOARD", states[-1]
            note("bridge_node", "MAVLink", "flood (3000 bad-CRC datagrams)", 3000, "survived; connects to the real FCU")

            # ROS side: NaN / inf setpoints are dropped; far beyond the limits passes on as MAVROS does (PX4 clips)
            fcu.got.clear()
            sent_bad = 0
            for k in range(20):
                m = TwistStamped()
                m.twist.linear.x = float("nan") if k % 2 else float("inf")
                m.twist.angular.z = 0.1
                cmd.publish(m)
                p = PositionTarget(coordinate_frame=1, type_mask=1479)
                p.velocity.x, p.yaw_rate = 1.0, float("nan")
                raw.publish(p)
                sent_bad += 2
                spin(0.02, hb=1)
            big = TwistStamped()
            big.twist.linear.x, big.twist.linear.z, big.twist.angular.z = 1e6, -1e6, 1e3
            for _ in range(5):
                cmd.publish(big)
                spin(0.05, hb=1)
            spin(0.5, hb=1)
            sps = fcu.of_type("SET_POSITION_TARGET_LOCAL_NED")
            for m in sps:
                assert all(math.isfinite(v) for v in (m.vx, m.vy, m.vz, m.yaw_rate, m.x, m.y, m.z, m.yaw)), m
            assert sps and all(abs(m.vy) == 1e6 for m in sps), [(m.vx, m.vy, m.vz) for m in sps]
            note(
                "bridge_node",
                "setpoint",
                "cmd_vel / setpoint_raw with NaN or inf",
                sent_bad,
                "dropped, counted, warning; none reached the FCU",
            )
            log = g.log("bridge")
            assert log.count("with NaN/inf dropped") <= 2, "the NaN warning is rate-limited"

            # the FCU goes silent: connected false after conn_timeout
            t0 = time.monotonic()
            ok = spin_until(node, lambda: not states[-1].connected, 5.0)
            assert ok and time.monotonic() - t0 < 4.0, "connected did not go false after the FCU went silent"
            note(
                "bridge_node",
                "fault",
                "FCU heartbeats stop",
                1,
                f"connected: false after {time.monotonic() - t0:.1f} s (conn_timeout 2 s)",
            )

            # access: the bridge's MAVLink socket is bound to loopback
            binds = udp_binds(group_pids(proc.pid))
            assert ("127.0.0.1", bridge_port) in binds, binds
            assert proc.poll() is None, "bridge died"
        finally:
            node.destroy_node()
            rclpy.shutdown()
            fcu.close()


@pytest.mark.slow
def test_a_command_waiting_for_its_ack_does_not_hold_up_the_setpoints(tmp_path):
    """MAVROS forwards setpoints while an arming call waits for the FCU's COMMAND_ACK. Here the FCU never answers:
    the call waits out command_ack_timeout, and the setpoint stream must reach the FCU all along (a stalled stream
    would trip PX4's offboard-loss failsafe after COM_OF_LOSS_T = 1 s)."""
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from mavros_msgs.srv import CommandBool

    fcu_port, bridge_port = free_udp_ports(2)
    fcu = FcuStandIn(fcu_port, bridge_port)
    with Graph(tmp_path) as g:
        # renamed as `./deltanav up` and launch do (a process-wide __node remap): the services' plugin nodes keep
        # their own names
        _, node, states, cmd = bridge_and_probe(
            g, fcu_port, bridge_port, "probe_ack", "-p", "command_ack_timeout:=3.0", "-r", "__node:=uav_fcu"
        )
        arming = node.create_client(CommandBool, "mavros/cmd/arming")
        try:

            def spin(until, timeout):
                end, next_sp, next_hb = time.monotonic() + timeout, 0.0, 0.0
                while time.monotonic() < end and not until():
                    now = time.monotonic()
                    if now >= next_hb:
                        fcu.send(fcu.heartbeat_bytes(1))
                        next_hb = now + 0.2
                    if now >= next_sp:
                        m = TwistStamped()
                        m.twist.linear.x = 0.5
                        cmd.publish(m)
                        next_sp = now + 0.05
                    rclpy.spin_once(node, timeout_sec=0.01)
                    fcu.pump()
                return until()

            assert spin(lambda: any(s.connected for s in states), 30), "not connected:\n" + g.log("bridge")[-2000:]
            assert arming.wait_for_service(timeout_sec=10)
            spin(lambda: False, 0.5)
            names = [n for n, _ in node.get_node_names_and_namespaces()]
            assert names.count("uav_fcu") == 1 and names.count("cmd") == 1 and names.count("sys") == 1, names
            before = len(fcu.of_type("SET_POSITION_TARGET_LOCAL_NED"))
            t0 = time.monotonic()
            call = arming.call_async(CommandBool.Request(value=True))
            assert spin(lambda: call.done(), 10), "the arming call never returned"
            waited = time.monotonic() - t0
            during = len(fcu.of_type("SET_POSITION_TARGET_LOCAL_NED")) - before
            asked = [m for m in fcu.got if m.get_type() == "COMMAND_LONG" and m.command == 400]
            assert asked, "no MAV_CMD_COMPONENT_ARM_DISARM reached the FCU"
            assert not call.result().success and waited >= 2.5, (call.result(), waited)
            # 20 Hz for `waited` s; allow for the probe's own jitter, but not for a stall of the stream
            assert during >= 0.7 * 20 * waited, (
                f"{during} setpoints reached the FCU in {waited:.1f} s\n" + g.log("bridge")[-3000:]
            )
            note(
                "bridge_node",
                "fault",
                "FCU never acknowledges an arming command",
                1,
                f"call failed after {waited:.1f} s; {during} setpoints forwarded meanwhile (20 Hz stream)",
            )
        finally:
            node.destroy_node()
            rclpy.shutdown()
