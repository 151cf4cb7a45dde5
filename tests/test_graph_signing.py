"""sim_node and bridge_node with MAVLink 2 signing on (each its own copy of the key), over real DDS and loopback
MAVLink: a ROS client flies the MAVROS OFFBOARD handshake through the signed link (setpoints, set_mode, arming) and the
vehicle moves; an unsigned arm sent to the sim meanwhile is dropped and counted in its stats_file, and the signing
timestamps of the link are kept next to each key."""

import json
import os
import socket
import threading
import time

import pytest

from graph_helpers import Graph, call_service, ros_params, spin_until
from reliability_helpers import free_udp_ports

pytestmark = pytest.mark.slow
os.environ.setdefault("MAVLINK20", "1")
NS = "/signed_link"


def key_copy(folder, key: bytes) -> str:
    folder.mkdir()
    path = folder / "uav.key"
    path.write_bytes(key)
    path.chmod(0o600)
    return str(path)


def test_the_bridge_flies_the_sim_through_the_signed_link(tmp_path):
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from mavros_msgs.msg import State
    from mavros_msgs.srv import CommandBool, SetMode
    from nav_msgs.msg import Odometry
    from pymavlink.dialects.v20 import common as mav
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data

    key = os.urandom(32)
    sim_key, bridge_key = key_copy(tmp_path / "sim", key), key_copy(tmp_path / "bridge", key)
    sim_port, bridge_port = free_udp_ports(2)
    stats = tmp_path / "sim_stats.json"
    with Graph(tmp_path) as g:
        g.start_sim(
            "-r",
            f"__ns:={NS}",
            *ros_params(
                mavlink_local_port=sim_port,
                mavlink_remote_port=bridge_port,
                mavlink_gcs="false",
                num_dynamic_obstacles=0,
                layout=0,
                mavlink_signing_key_file=sim_key,
                stats_file=stats,
            ),
        )
        g.start_bridge(
            "-r",
            f"__ns:={NS}",
            *ros_params(fcu_url=f"udp://127.0.0.1:{bridge_port}@127.0.0.1:{sim_port}", fcu_signing_key_file=bridge_key),
        )
        rclpy.init()
        node = Node("probe_signed_link")
        got: dict = {}
        latched = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(State, f"{NS}/mavros/state", lambda m: got.__setitem__("state", m), latched)
        node.create_subscription(
            Odometry, f"{NS}/sim/ground_truth/odom", lambda m: got.__setitem__("truth", m), qos_profile_sensor_data
        )
        cmd_vel = node.create_publisher(TwistStamped, f"{NS}/mavros/setpoint_velocity/cmd_vel", qos_profile_sensor_data)
        forward = [0.0]
        stop = threading.Event()

        def stream():
            while not stop.is_set():
                msg = TwistStamped()
                msg.header.frame_id = "map"
                msg.twist.linear.x = forward[0]
                cmd_vel.publish(msg)
                time.sleep(0.05)

        streamer = threading.Thread(target=stream, daemon=True)
        streamer.start()
        try:
            logs = lambda: g.log("bridge")[-2000:] + "\n" + g.log("sim")[-2000:]  # noqa: E731
            assert spin_until(node, lambda: got.get("state") is not None and got["state"].connected, 90), logs()
            assert "signing on" in g.log("sim") and "MAVLink signing on" in g.log("bridge")

            # an unsigned arm from a socket of its own: dropped before the commander sees it
            packer = mav.MAVLink(None, srcSystem=255, srcComponent=190)
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                for _ in range(3):
                    s.sendto(
                        mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(packer),
                        ("127.0.0.1", sim_port),
                    )
            spin_until(node, lambda: False, 1.0)
            assert not got["state"].armed

            # the handshake through the signed link: OFFBOARD, armed, and it flies
            set_mode = node.create_client(SetMode, f"{NS}/mavros/set_mode")
            arming = node.create_client(CommandBool, f"{NS}/mavros/cmd/arming")
            assert call_service(node, set_mode, SetMode.Request(custom_mode="OFFBOARD")).mode_sent
            assert call_service(node, arming, CommandBool.Request(value=True)).success, logs()
            assert spin_until(node, lambda: got["state"].armed and got["state"].mode == "OFFBOARD", 20), logs()
            assert spin_until(node, lambda: got.get("truth") is not None, 20), logs()
            x0 = got["truth"].pose.pose.position.x
            forward[0] = 1.0
            assert spin_until(node, lambda: got["truth"].pose.pose.position.x - x0 > 1.0, 20), logs()
        finally:
            stop.set()
            streamer.join(2.0)
            node.destroy_node()
            rclpy.try_shutdown()
        g.stop()
        sim_stats = json.loads(stats.read_text())
    mv, signing = sim_stats["mavlink"], sim_stats["signing"]
    assert mv["signing_unsigned"] >= 3, mv  # the injected arms (the bridge's heartbeats are signed)
    assert mv["signing_bad_signature"] == 0 and mv["signing_replayed"] == 0, mv
    assert signing["signed_accepted"] > 50 and signing["unsigned"] == mv["signing_unsigned"], signing
    for path in (sim_key, bridge_key):  # each end's timestamp bound, next to its key
        assert int(open(path + ".timestamp").read()) > 0
