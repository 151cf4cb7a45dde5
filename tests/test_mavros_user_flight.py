"""A flight as a MAVROS user writes it, against bridge_node + sim_node with the ground start (real processes, DDS
and loopback MAVLink): stream setpoint_position/local, switch to OFFBOARD, arm, fly waypoints at 20 Hz, land with
AUTO.LAND, and read the vehicle landed and disarmed, with nothing but MAVROS topics and services."""

import math
import threading
import time

import pytest

from graph_helpers import Graph, call_service, probe_node, ros_params, spin_until
from reliability_helpers import free_udp_ports

pytestmark = pytest.mark.slow
NS = "/mavros_user"
TAKEOFF_ALT = 2.0
"""m above home: the first waypoint, straight up from the landed start."""
REACHED = 0.3
"""m: a waypoint counts as reached this close (the PX4 examples use 0.1-0.5 m)."""


def test_offboard_waypoints_from_the_ground_and_auto_land(tmp_path):
    from geometry_msgs.msg import PoseStamped
    from mavros_msgs.msg import ExtendedState, State
    from mavros_msgs.srv import CommandBool, SetMode
    from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data

    sim_port, bridge_port, gcs_port = free_udp_ports(3)
    with Graph(tmp_path) as g, probe_node("mavros_user_flight") as node:
        g.start_sim(
            "-r",
            f"__ns:={NS}",
            *ros_params(
                mavlink_local_port=sim_port,
                mavlink_remote_port=bridge_port,
                mavlink_gcs_local_port=gcs_port,
                ground_start="true",
                num_dynamic_obstacles=0,
                layout=0,
                max_episode_steps=100_000,
            ),
        )
        g.start_bridge("-r", f"__ns:={NS}", *ros_params(fcu_url=f"udp://127.0.0.1:{bridge_port}@127.0.0.1:{sim_port}"))
        got: dict = {}
        latched = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(State, f"{NS}/mavros/state", lambda m: got.__setitem__("state", m), latched)
        node.create_subscription(
            ExtendedState, f"{NS}/mavros/extended_state", lambda m: got.__setitem__("ext", m), latched
        )
        node.create_subscription(
            PoseStamped,
            f"{NS}/mavros/local_position/pose",
            lambda m: got.__setitem__("pose", m),
            qos_profile_sensor_data,
        )
        setpoint = node.create_publisher(PoseStamped, f"{NS}/mavros/setpoint_position/local", 10)
        set_mode = node.create_client(SetMode, f"{NS}/mavros/set_mode")
        arming = node.create_client(CommandBool, f"{NS}/mavros/cmd/arming")
        target = [None]
        stop = threading.Event()

        def stream():  # the 20 Hz setpoint stream every OFFBOARD example keeps up, before and after the switch
            while not stop.is_set():
                if target[0] is not None:
                    msg = PoseStamped()
                    msg.header.frame_id = "map"
                    msg.header.stamp = node.get_clock().now().to_msg()
                    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = target[0]
                    msg.pose.orientation.w = 1.0
                    setpoint.publish(msg)
                time.sleep(0.05)

        def position():
            p = got["pose"].pose.position
            return p.x, p.y, p.z

        def near(goal):
            return math.dist(position(), goal) < REACHED

        logs = lambda: g.log("bridge")[-2000:] + "\n" + g.log("sim")[-2000:]  # noqa: E731
        streamer = threading.Thread(target=stream, daemon=True)
        streamer.start()
        try:
            assert spin_until(node, lambda: "state" in got and got["state"].connected and "pose" in got, 90), logs()
            assert spin_until(node, lambda: "ext" in got, 10), logs()
            assert got["ext"].landed_state == ExtendedState.LANDED_STATE_ON_GROUND, got["ext"]
            x0, y0, z0 = position()
            assert abs(z0) < 0.2, f"the ground start begins on the ground, z = {z0}"

            waypoints = [
                (x0, y0, z0 + TAKEOFF_ALT),
                (x0 + 2.0, y0, z0 + TAKEOFF_ALT),
                (x0 + 2.0, y0 + 0.5, z0 + TAKEOFF_ALT + 0.5),
            ]
            target[0] = waypoints[0]
            spin_until(node, lambda: False, 1.0)  # PX4 wants the stream first: OFFBOARD is refused without it
            assert call_service(node, set_mode, SetMode.Request(custom_mode="OFFBOARD")).mode_sent, logs()
            assert call_service(node, arming, CommandBool.Request(value=True)).success, logs()
            assert spin_until(node, lambda: got["state"].armed and got["state"].mode == "OFFBOARD", 20), logs()
            for wp in waypoints:
                target[0] = wp
                assert spin_until(node, lambda wp=wp: near(wp), 40), f"waypoint {wp} not reached: {position()}"
            assert got["ext"].landed_state == ExtendedState.LANDED_STATE_IN_AIR, got["ext"]

            assert call_service(node, set_mode, SetMode.Request(custom_mode="AUTO.LAND")).mode_sent, logs()
            assert spin_until(node, lambda: got["state"].mode == "AUTO.LAND", 10), logs()
            assert spin_until(node, lambda: not got["state"].armed, 60), f"not disarmed after landing: {position()}"
            assert got["ext"].landed_state == ExtendedState.LANDED_STATE_ON_GROUND, got["ext"]
            x, y, z = position()
            assert abs(z - z0) < 0.2 and math.hypot(x - waypoints[-1][0], y - waypoints[-1][1]) < 0.5, (x, y, z)
        finally:
            stop.set()
            streamer.join(2.0)
