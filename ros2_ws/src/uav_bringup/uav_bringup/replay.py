"""replay: play a rosbag2 bag back onto ROS 2 topics (like ``ros2 bag play``), for a machine without rosbag2.

    ./deltanav run uav_bringup replay BAG [--rate R] [--loop] [--start-offset SEC] [--topics T ...]
        [--remap FROM:=TO ...] [--clock [HZ]] [--delay SEC] [--wait-for-subscribers SEC] [--ros-args ...]

Messages are published as the recorded serialized CDR bytes (no deserialization), at their recorded
receive times scaled by ``1/rate``, each topic with the QoS its publishers offered when it was recorded
(reliability, durability and liveliness of the recorded offer; keep-last history). With ``--clock`` the
bag time is published on ``/clock`` (rosgraph_msgs/Clock, default 40 Hz as ``ros2 bag play``), so nodes
started with ``use_sim_time:=true`` follow the bag. A bag left unfinished by a crashed recorder is
repaired first (see :func:`uav_bringup.bag_io.reindex`). Exits 0 at the end of the bag (unless --loop).

A path that is not a readable bag (missing, a file instead of the bag directory, no metadata.yaml, a corrupt
metadata.yaml, empty / truncated / foreign storage files) ends the process with one line on stderr,
``replay: error: ...``, and exit status 2 (1 if the bag turns out damaged while playing); never a traceback.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from uav_bringup import bag_io
from uav_common.cli import ArgumentParser, float_range, nonempty
from uav_bringup.record import import_message_class, split_ros_args


def _abs(name: str) -> str:
    return name if name.startswith('/') else '/' + name


def parse_remaps(items) -> dict[str, str]:
    out = {}
    for item in items or ():
        if ':=' not in item:
            raise argparse.ArgumentTypeError(f'--remap expects FROM:=TO, got {item!r}')
        src, dst = item.split(':=', 1)
        out[_abs(src)] = _abs(dst)
    return out


def playback_qos(offers) -> QoSProfile:
    """QoS to offer on replay from the recorded offers (rosbag2's rule: the common offer, else defaults)."""
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10)
    if not offers:
        return qos
    key = {(o.reliability.name, o.durability.name, o.liveliness.name) for o in offers}
    if len(key) != 1:
        return qos  # publishers offered different profiles: default reliable/volatile
    rel, dur, live = key.pop()
    if rel in ('RELIABLE', 'BEST_EFFORT'):
        qos.reliability = ReliabilityPolicy[rel]
    if dur in ('VOLATILE', 'TRANSIENT_LOCAL'):
        qos.durability = DurabilityPolicy[dur]
    if live in ('AUTOMATIC', 'MANUAL_BY_TOPIC'):
        qos.liveliness = LivelinessPolicy[live]
    depth = max(o.depth for o in offers)
    qos.depth = max(10, depth)
    return qos


class ReplayNode(Node):
    def __init__(
        self,
        reader: bag_io.BagReader,
        topics,
        remaps: dict[str, str],
        clock_hz: float | None,
        node_name: str = 'deltanav_replay',
    ):
        super().__init__(node_name)
        self.stopped = False  # set by SIGINT/SIGTERM
        self.reader = reader
        self.pubs = {}
        for name, t in reader.topics.items():
            if topics and name not in topics:
                continue
            try:
                cls = import_message_class(t.msgtype)
            except Exception as exc:  # noqa: BLE001
                self.get_logger().warning(f'{name}: type {t.msgtype} is not available here ({exc}); skipped')
                continue
            out = remaps.get(name, name)
            qos = playback_qos(t.offered_qos)
            self.pubs[name] = self.create_publisher(cls, out, qos)
            self.get_logger().info(
                f'{name} -> {out} [{t.msgtype}] {t.count} msgs '
                f'({qos.reliability.name.lower()}, {qos.durability.name.lower()})'
            )
        self.clock_pub = None
        self.clock_period = None
        if clock_hz:
            from rosgraph_msgs.msg import Clock

            self._Clock = Clock
            self.clock_pub = self.create_publisher(Clock, '/clock', QoSProfile(depth=10))
            self.clock_period = 1.0 / clock_hz

    def publish_clock(self, bag_ns: int) -> None:
        msg = self._Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
        self.clock_pub.publish(msg)

    def wait_for_subscribers(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not self.stopped:
            if all(p.get_subscription_count() > 0 for p in self.pubs.values()):
                return
            time.sleep(0.05)
        missing = [n for n, p in self.pubs.items() if p.get_subscription_count() == 0]
        self.get_logger().warning(f'no subscriber after {timeout:.1f} s on {missing}; playing anyway')

    def play_once(self, rate: float, start_offset: float, topics) -> int:
        rd = self.reader
        t_bag0 = rd.start_time + int(start_offset * 1e9)
        wall0 = time.monotonic()
        next_clock = wall0
        n = 0

        def bag_now():
            return t_bag0 + int((time.monotonic() - wall0) * rate * 1e9)

        for topic, _msgtype, data, ts in rd.messages(topics=list(self.pubs), start=t_bag0):
            if self.stopped:
                break
            target = wall0 + (ts - t_bag0) / 1e9 / rate
            while True:
                now = time.monotonic()
                if self.clock_pub is not None and now >= next_clock:
                    self.publish_clock(min(bag_now(), ts))
                    next_clock += self.clock_period
                    if next_clock < now:
                        next_clock = now + self.clock_period
                if now >= target or self.stopped:
                    break
                wake = target if self.clock_pub is None else min(target, next_clock)
                time.sleep(max(0.0, min(wake - now, 0.1)))
            if self.stopped:
                break
            if self.clock_pub is not None:
                self.publish_clock(ts)
            self.pubs[topic].publish(data)
            n += 1
        return n


class BagError(Exception):
    """The path given to replay is not a readable bag (the message says why and what to do)."""


REINDEX_HINT = 'rebuild it with: ./deltanav run uav_bringup record --reindex {bag}'


def _one_line(exc: BaseException) -> str:
    text = ' '.join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 300 else text[:297] + '...'


def check_bag(path: str) -> None:
    """Raise :class:`BagError` unless ``path`` looks like a rosbag2 bag directory with valid metadata."""
    import yaml

    p = os.path.abspath(path)
    if not os.path.exists(p):
        raise BagError(f'no such bag: {path}')
    if os.path.isfile(p):
        hint = (
            ' (a storage file: give the bag directory that holds it and its metadata.yaml)'
            if p.endswith(('.mcap', '.db3'))
            else ''
        )
        raise BagError(f'{path} is a file, not a rosbag2 bag directory{hint}')
    if not os.path.isdir(p):
        raise BagError(f'{path} is not a rosbag2 bag directory')
    meta = os.path.join(p, 'metadata.yaml')
    storage = [f for f in os.listdir(p) if f.endswith(('.mcap', '.db3'))]
    if not os.path.exists(meta):
        if not storage:
            raise BagError(f'{path} is not a rosbag2 bag: no metadata.yaml and no .mcap/.db3 files')
        raise BagError(f'{path} has no metadata.yaml; ' + REINDEX_HINT.format(bag=path))
    try:
        with open(meta, encoding='utf-8') as f:
            info = yaml.safe_load(f)
        info = info['rosbag2_bagfile_information']
        if not isinstance(info, dict) or not isinstance(info.get('relative_file_paths', []), list):
            raise ValueError('rosbag2_bagfile_information is not a mapping with relative_file_paths')
        int(info['version'])
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        what = f'missing key {exc}' if isinstance(exc, KeyError) else _one_line(exc)
        raise BagError(
            f'{path}/metadata.yaml is not valid rosbag2 metadata ({what}); ' + REINDEX_HINT.format(bag=path)
        ) from None
    if not storage:
        raise BagError(f'{path}: metadata.yaml lists no storage file that exists here (no .mcap/.db3 files)')


def open_bag(path: str) -> bag_io.BagReader:
    """:func:`check_bag`, then open it (a crashed recording is repaired first); any failure is a BagError."""
    check_bag(path)
    try:
        reader = bag_io.BagReader(path)
        reader.start_time, reader.end_time  # noqa: B018 - touch the index: an unreadable file fails here
    except Exception as exc:  # noqa: BLE001 - rosbags / sqlite3 / mcap raise many kinds; one line for all
        raise BagError(
            f'cannot read bag {path}: {_one_line(exc)} (empty, truncated or not a rosbag2 storage '
            f'file? after a crash: ./deltanav run uav_bringup record --reindex {path})'
        ) from None
    return reader


def build_parser() -> argparse.ArgumentParser:
    ap = ArgumentParser(prog='replay', description='Play a rosbag2 bag back onto ROS 2 topics.')
    ap.add_argument('bag', help='bag directory (metadata.yaml + storage files)')

    def add_seconds(flag: str, default: float, help: str) -> None:
        ap.add_argument(flag, type=float_range(0.0), default=default, metavar='SEC', help=help)

    ap.add_argument(
        '-r',
        '--rate',
        type=float_range(0.0, lo_open=True),
        default=1.0,
        help='playback speed factor (2.0: twice as fast)',
    )
    ap.add_argument('-l', '--loop', action='store_true', help='play the bag again and again')
    add_seconds('--start-offset', 0.0, 'skip the first SEC of the bag')
    ap.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    ap.add_argument('--remap', '-m', nargs='+', default=[], metavar='FROM:=TO', help='publish FROM on TO')
    ap.add_argument(
        '--clock',
        nargs='?',
        type=float_range(0.0, 10_000.0, lo_open=True),
        const=40.0,
        default=None,
        metavar='HZ',
        help='publish the bag time on /clock (default 40 Hz)',
    )
    add_seconds('--delay', 0.5, 'wait after creating the publishers (discovery) before playing')
    add_seconds('--wait-for-subscribers', 0.0, 'wait up to SEC until every topic has a subscriber')
    ap.add_argument('--node-name', default='deltanav_replay', type=nonempty)
    return ap


def main(args=None) -> int:
    argv = list(sys.argv if args is None else ['replay', *args])
    ap = build_parser()
    ours, ros_argv = split_ros_args(argv)
    opts = ap.parse_args(ours)
    if opts.rate <= 0:
        ap.error('--rate must be > 0')
    try:
        remaps = parse_remaps(opts.remap)
    except argparse.ArgumentTypeError as exc:
        ap.error(str(exc))
    try:
        reader = open_bag(opts.bag)
    except BagError as exc:
        sys.stderr.write(f'replay: error: {exc}\n')
        return 2
    topics = [_abs(t) for t in opts.topics] if opts.topics else None
    if topics:
        unknown = [t for t in topics if t not in reader.topics]
        if unknown:
            sys.stderr.write(f'[replay] warning: not in the bag: {unknown}\n')
    rclpy.init(args=ros_argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    code = 0

    early_stop = []

    def on_signal(signum, _frame):
        early_stop.append(signum)
        if node is not None:
            node.stopped = True

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        node = ReplayNode(reader, topics, remaps, opts.clock, node_name=opts.node_name)
        node.stopped = bool(early_stop)
        dur = (reader.end_time - reader.start_time) / 1e9 if reader.message_count else 0.0
        sys.stderr.write(f'[replay] {opts.bag}: {reader.message_count} msgs, {dur:.2f} s, rate {opts.rate}\n')
        time.sleep(max(0.0, opts.delay))
        if opts.wait_for_subscribers > 0:
            node.wait_for_subscribers(opts.wait_for_subscribers)
        total = 0
        while True:
            try:
                total += node.play_once(opts.rate, opts.start_offset, topics)
            except Exception as exc:  # noqa: BLE001 - a storage file damaged past its index
                sys.stderr.write(
                    f'replay: error: bag {opts.bag} is damaged: {_one_line(exc)} '
                    f'(repair: ./deltanav run uav_bringup record --reindex {opts.bag})\n'
                )
                code = 1
                break
            if not opts.loop or node.stopped or not rclpy.ok():
                break
        time.sleep(0.3)  # let the middleware deliver the last messages before the publishers go
        sys.stderr.write(f'[replay] done: published {total} msgs\n')
    finally:
        reader.close()
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        for s, h in old.items():
            signal.signal(s, h)
    return code


if __name__ == '__main__':
    sys.exit(main())
