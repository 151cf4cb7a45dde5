"""A standard MAVLink client (pymavlink) flies sim_node directly, on PX4 SITL's offboard port pair, without our bridge."""

import math
import threading
import time

import pytest

from graph_helpers import Graph, probe_node, ros_params, spin_until

pytestmark = pytest.mark.slow

INSTANCE = 3  # PX4 SITL instance 3: the sim binds 14583 and sends to 14543 (parallel test runs use other ports)
OFFBOARD_MAIN_MODE, POSCTL_MAIN_MODE = 6, 3


def main_mode(custom_mode: int) -> int:
    return (custom_mode >> 16) & 0xFF


def latest(m, msg_type, timeout=2.0):
    """The newest message of a type: drain what is queued in the socket, then wait for a fresh one."""
    while m.recv_match(blocking=False) is not None:
        pass
    return m.recv_match(type=msg_type, blocking=True, timeout=timeout)


def test_pymavlink_flies_the_sim_node_offboard_and_it_fails_safe(tmp_path):
    from pymavlink import mavutil

    with Graph(tmp_path) as g:
        g.start_sim(*ros_params(mavlink_instance=INSTANCE, num_dynamic_obstacles=0, layout=0, seed=3))
        m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{14540 + INSTANCE}", source_system=255, source_component=190)
        hb = m.wait_heartbeat(timeout=30)
        assert hb is not None, g.log("sim")
        assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4 and hb.type == mavutil.mavlink.MAV_TYPE_QUADROTOR
        # faster heartbeats so the mode change is seen within 0.1 s
        m.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 0, 100_000, 0, 0, 0, 0, 0)

        def command(cmd, *params):
            m.mav.command_long_send(1, 1, cmd, 0, *(list(params) + [0] * (7 - len(params))))
            end = time.monotonic() + 5
            while time.monotonic() < end:
                ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
                if ack is not None and ack.command == cmd:
                    return ack.result
            raise AssertionError(f"no COMMAND_ACK for {cmd}")

        set_offboard = (
            mavutil.mavlink.MAV_CMD_DO_SET_MODE,
            mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            OFFBOARD_MAIN_MODE,
        )
        # PX4 refuses OFFBOARD while no setpoint stream is running
        assert command(*set_offboard) != mavutil.mavlink.MAV_RESULT_ACCEPTED

        streaming = threading.Event()
        streaming.set()
        last_sent = [0.0]

        def stream():
            while streaming.is_set():  # vy east = ENU +x, along the corridor; type_mask 1479: velocity + yaw rate
                m.mav.set_position_target_local_ned_send(
                    0, 1, 1, mavutil.mavlink.MAV_FRAME_LOCAL_NED, 1479, 0, 0, 0, 0.0, 1.0, 0.0, 0, 0, 0, 0, 0
                )
                last_sent[0] = time.monotonic()
                time.sleep(0.05)

        t = threading.Thread(target=stream, daemon=True)
        t.start()
        time.sleep(1.0)
        assert command(*set_offboard) == mavutil.mavlink.MAV_RESULT_ACCEPTED
        assert command(mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavutil.mavlink.MAV_RESULT_ACCEPTED
        first = latest(m, "LOCAL_POSITION_NED")
        time.sleep(3.0)
        later = latest(m, "LOCAL_POSITION_NED")
        assert later.y - first.y > 1.5, (first, later)  # flew east (ENU +x)
        assert abs(later.x - first.x) < 0.5

        # stop the stream: after COM_OF_LOSS_T (1 s) the commander falls back to position hold (COM_OBL_RC_ACT 0)
        streaming.clear()
        t.join()
        stopped = last_sent[0]
        switched = None
        end = time.monotonic() + 5
        while time.monotonic() < end:
            hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if hb is not None and hb.get_srcSystem() == 1 and main_mode(hb.custom_mode) == POSCTL_MAIN_MODE:
                switched = time.monotonic()
                break
        assert switched is not None, "no failsafe to POSCTL after the stream stopped"
        # within COM_OF_LOSS_T plus a control period, plus the heartbeat period we observe it through
        assert 0.9 < switched - stopped < 1.0 + 0.05 + 0.1 + 0.1, switched - stopped
        time.sleep(2.0)
        hold = latest(m, "LOCAL_POSITION_NED")
        assert math.hypot(hold.vx, hold.vy) < 0.2  # braked and holding
        m.close()


def test_reliable_subscriber_on_the_scan_topic_is_warned_about(tmp_path):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import LaserScan

    with Graph(tmp_path) as g, probe_node("wrong_qos") as node:
        g.start_sim(*ros_params(mavlink_instance=INSTANCE + 1))
        got = []
        node.create_subscription(
            LaserScan, "scan", got.append, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        )
        assert spin_until(node, lambda: "QoS" in g.log("sim"), 30), g.log("sim")
        assert not got  # the classic silent failure: nothing arrives
        assert "BEST_EFFORT" in g.log("sim")
