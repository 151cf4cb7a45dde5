"""Helper processes for the record/replay tests (run as scripts, each in its own process).

python bag_test_nodes.py pub [--rate 20]
    publishes sensor_msgs/LaserScan on `scan` (SensorDataQoS, best effort) and
    uav_interfaces/ScanDelta on `scan_delta` (reliable), message i carrying header.stamp.sec = i
    and fields computed by expected_scan(i) / expected_delta(i).
python bag_test_nodes.py sub OUT --topic NAME:TYPE:QOS ... [--clock] [--use-sim-time]
    [--count N] [--timeout SEC]: writes one JSON line per message received (topic, i, wall time,
    the node's clock) and per /clock message; exits after N data messages or SEC seconds.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

BEAMS = 360


def expected_scan(i: int) -> dict:
    return {
        'frame_id': 'laser',
        'angle_min': -math.pi,
        'angle_increment': 2 * math.pi / BEAMS,
        'range_min': 0.06,
        'range_max': 5.0,
        'ranges': [0.5 + ((i + k) % 400) * 0.01 for k in range(BEAMS)],
    }


def expected_delta(i: int) -> dict:
    return {
        'ranges': [1.0 + ((i * 7 + k) % 300) * 0.01 for k in range(BEAMS)],
        'delta': [((i + 3 * k) % 50 - 25) * 0.002 for k in range(BEAMS)],
        'ego_x': i * 0.01,
        'dt': 0.05,
    }


def run_pub(rate: float) -> None:
    import rclpy
    from rclpy.qos import QoSProfile, qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan
    from uav_interfaces.msg import ScanDelta

    rclpy.init()
    node = rclpy.create_node('bag_test_pub')
    scan_pub = node.create_publisher(LaserScan, 'scan', qos_profile_sensor_data)
    delta_pub = node.create_publisher(ScanDelta, 'scan_delta', QoSProfile(depth=10))
    state = {'i': 0}

    def tick():
        i = state['i']
        e = expected_scan(i)
        m = LaserScan()
        m.header.stamp.sec = i
        m.header.frame_id = e['frame_id']
        m.angle_min, m.angle_increment = e['angle_min'], e['angle_increment']
        m.range_min, m.range_max = e['range_min'], e['range_max']
        m.ranges = e['ranges']
        scan_pub.publish(m)
        d = expected_delta(i)
        s = ScanDelta()
        s.header.stamp.sec = i
        s.ranges, s.delta, s.dt = d['ranges'], d['delta'], d['dt']
        s.ego_motion.x = d['ego_x']
        delta_pub.publish(s)
        state['i'] = i + 1

    node.create_timer(1.0 / rate, tick)
    print('ready', flush=True)
    try:
        rclpy.spin(node)
    except BaseException:  # noqa: BLE001  SIGINT / shutdown
        pass


def _cls(name: str):
    import importlib

    pkg, sub, cls = name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{sub}'), cls)


def run_sub(out: str, topics: list[str], clock: bool, use_sim_time: bool, count: int, timeout: float) -> None:
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    rclpy.init()
    node = rclpy.create_node(
        'bag_test_sub', parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, use_sim_time)]
    )
    f = open(out, 'w', encoding='utf-8')
    state = {'n': 0}

    def on_msg(topic):
        def cb(msg):
            f.write(
                json.dumps(
                    {
                        'topic': topic,
                        'i': msg.header.stamp.sec,
                        'wall': time.time(),
                        'mono': time.monotonic(),
                        'now': node.get_clock().now().nanoseconds,
                    }
                )
                + '\n'
            )
            state['n'] += 1

        return cb

    for spec in topics:
        name, mtype, q = spec.split(':')
        qos = QoSProfile(
            depth=100, reliability=ReliabilityPolicy.BEST_EFFORT if q == 'be' else ReliabilityPolicy.RELIABLE
        )
        node.create_subscription(_cls(mtype), name, on_msg(name), qos)
    if clock:
        from rosgraph_msgs.msg import Clock

        def on_clock(msg):
            f.write(
                json.dumps(
                    {'topic': '/clock', 'clock': msg.clock.sec * 10**9 + msg.clock.nanosec, 'mono': time.monotonic()}
                )
                + '\n'
            )

        node.create_subscription(Clock, '/clock', on_clock, 10)
    print('ready', flush=True)
    deadline = time.monotonic() + timeout
    try:
        while rclpy.ok() and time.monotonic() < deadline and (count <= 0 or state['n'] < count):
            rclpy.spin_once(node, timeout_sec=0.05)
    except BaseException:  # noqa: BLE001
        pass
    f.close()


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest='cmd', required=True)
    p = sub.add_parser('pub')
    p.add_argument('--rate', type=float, default=20.0)
    s = sub.add_parser('sub')
    s.add_argument('out')
    s.add_argument('--topic', action='append', default=[])
    s.add_argument('--clock', action='store_true')
    s.add_argument('--use-sim-time', action='store_true')
    s.add_argument('--count', type=int, default=0)
    s.add_argument('--timeout', type=float, default=30.0)
    a = ap.parse_args(argv)
    if a.cmd == 'pub':
        run_pub(a.rate)
    else:
        run_sub(a.out, a.topic, a.clock, a.use_sim_time, a.count, a.timeout)


if __name__ == '__main__':
    main(sys.argv[1:])
