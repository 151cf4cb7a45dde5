"""What a node puts in its executor's wait set: the QoS-event handlers shed_event_handlers removes and keeps, and
float32_field, which fills a message array without a per-element check."""

import array
import math

import numpy as np
import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String
from uav_common.node import accepts_every_publisher, float32_field, shed_event_handlers


@pytest.fixture
def node():
    context = rclpy.Context()
    rclpy.init(context=context)
    n = Node(
        "wait_set_probe",
        context=context,
        parameter_overrides=[Parameter("use_sim_time", value=True)],  # rclpy subscribes /clock
    )
    yield n
    n.destroy_node()
    rclpy.shutdown(context=context)


def handlers(entity) -> int:
    return len(entity.event_handlers)


def test_sheds_what_cannot_fire_and_keeps_what_reports(node):
    sensor = node.create_subscription(LaserScan, "scan", lambda m: None, qos_profile_sensor_data)
    reliable = node.create_subscription(String, "events", lambda m: None, QoSProfile(depth=10))
    latched = node.create_subscription(
        String, "latched", lambda m: None, QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    )
    clock = next(s for s in node.subscriptions if s.topic_name == "/clock")
    param_events = next(p for p in node.publishers if p.topic_name == "/parameter_events")
    assert handlers(sensor) and handlers(clock) and handlers(param_events)  # rclpy's defaults
    kept = handlers(reliable) + handlers(latched)
    assert kept > 0
    before = len(list(node.waitables))

    removed = shed_event_handlers(node)

    assert handlers(sensor) == handlers(clock) == handlers(param_events) == 0
    assert handlers(reliable) + handlers(latched) == kept  # a best-effort publisher never reaches these: they say so
    assert len(list(node.waitables)) == before - removed > 0
    assert shed_event_handlers(node) == 0
    # the entities still go away cleanly (destroy_* walks the handler lists)
    assert node.destroy_subscription(sensor) and node.destroy_subscription(reliable)


@pytest.mark.parametrize(
    "qos, accepts",
    [
        (qos_profile_sensor_data, True),
        (QoSProfile(depth=20, reliability=ReliabilityPolicy.BEST_EFFORT), True),
        (QoSProfile(depth=10), False),  # reliable
        (
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.TRANSIENT_LOCAL),
            False,
        ),
        (
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, deadline=rclpy.duration.Duration(seconds=1)),
            False,
        ),
    ],
)
def test_accepts_every_publisher(qos, accepts):
    assert accepts_every_publisher(qos) is accepts


def test_float32_field_casts_as_numpy_does():
    values = np.array([0.1, -2.5, np.inf, np.nan, 1e39, -1e39, 3.0])
    with np.errstate(over="ignore"):
        expected = values.astype(np.float32)
        field = float32_field(values)
    assert isinstance(field, array.array) and field.typecode == "f"
    assert np.array_equal(np.asarray(field), expected, equal_nan=True)
    assert math.isinf(field[4]) and field[5] == -math.inf
    scan = LaserScan()
    scan.ranges = float32_field(np.ones(360))
    assert len(scan.ranges) == 360 and scan.ranges[0] == 1.0
    assert list(float32_field([1, 2])) == [1.0, 2.0]
