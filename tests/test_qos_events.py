"""A subscription whose QoS a publisher cannot serve is reported, though the nodes' publishers carry no default
QoS-event handlers (uav_common.node.lean_publisher): the subscription's side learns of it, and the sim says so
for its sensor topics."""

import pytest

from graph_helpers import Graph, mavlink_args, probe_node, ros_params, spin_until

pytestmark = pytest.mark.slow


def test_an_incompatible_subscription_is_reported_on_both_sides(tmp_path):
    from nav_msgs.msg import Odometry
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import LaserScan

    sim_port, bridge_port = mavlink_args(5)
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    with Graph(tmp_path) as g:
        g.start_sim(*ros_params(seed=3), *sim_port)
        g.start_bridge(*bridge_port)
        with probe_node("probe_qos") as node:
            seen = {"scan": [], "odom": []}
            for topic, msg_type, key in (("scan", LaserScan, "scan"), ("mavros/local_position/odom", Odometry, "odom")):
                events = SubscriptionEventCallbacks(incompatible_qos=lambda e, k=key: seen[k].append(e))
                node.create_subscription(msg_type, topic, lambda m: None, reliable, event_callbacks=events)
            assert spin_until(node, lambda: seen["scan"] and seen["odom"], 30), seen
            # the sim's publisher-side warning for its sensor topics
            assert spin_until(node, lambda: "asked for a QoS this sensor topic does not offer" in g.log("sim"), 10), (
                g.log("sim")[-2000:]
            )
