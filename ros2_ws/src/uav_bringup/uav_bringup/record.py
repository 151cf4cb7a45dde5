"""record: write ROS 2 topics to a rosbag2 bag (like ``ros2 bag record``), for a machine without rosbag2.

    ./deltanav run uav_bringup record [-a | TOPIC ...] [-o OUT] [-s mcap|sqlite3]
        [-b MAX_BAG_SIZE_BYTES] [-d MAX_BAG_DURATION_SEC] [--ros-args ...]
    ./deltanav run uav_bringup record --reindex BAG      # repair a bag after a crash / kill -9

Messages are taken as serialized CDR (raw subscriptions, nothing is deserialized) and stamped with
their receive time. Each topic is subscribed when a publisher appears, with a QoS compatible with all
its publishers' offered QoS (best effort unless every publisher is reliable, transient local only when
every publisher is), and those offered profiles are stored in the bag for replay. The bag format and
the crash-safety design are described in :mod:`uav_bringup.bag_io`.

Before anything is subscribed, the output's folder must take ``--min-free-mb`` (default 8) MiB: a probe of that
size is written and removed there, so a read-only folder, a full disk or a file-size limit give a clear error
and exit status 2 with no bag started (nothing half-written to repair later).
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import signal
import sys
import time

from rclpy.node import Node

from uav_bringup import bag_io
from uav_common.cli import ArgumentParser, check_free_space, float_range, int_range, nonempty, output_dir

DEFAULT_EXCLUDED = ('/rosout', '/parameter_events')


def import_message_class(msgtype: str):
    """'pkg/msg/Name' -> the generated Python class."""
    pkg, sub, name = bag_io.normalize_msgtype(msgtype).split('/')
    return getattr(importlib.import_module(f'{pkg}.{sub}'), name)


def qos_from_endpoint(profile) -> 'bag_io.Qos':
    """An rclpy QoSProfile (as reported for a discovered publisher) -> a rosbags Qos."""

    def ns(d):
        return d.nanoseconds if d is not None else None

    return bag_io.make_qos(
        int(profile.history),
        int(profile.depth),
        int(profile.reliability),
        int(profile.durability),
        ns(profile.deadline),
        ns(profile.lifespan),
        int(profile.liveliness),
        ns(profile.liveliness_lease_duration),
        bool(profile.avoid_ros_namespace_conventions),
    )


def request_qos_for(endpoints, depth: int = 100):
    """Subscription QoS that connects to every publisher (rosbag2's adaptation rule)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    profiles = [e.qos_profile for e in endpoints]
    reliable = bool(profiles) and all(p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
    transient = bool(profiles) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )


class RecorderNode(Node):
    """Subscribes (raw) to the requested topics as they appear and writes them to a BagWriter."""

    def __init__(
        self,
        writer: bag_io.BagWriter,
        topics=(),
        *,
        all_topics: bool = False,
        exclude: str | None = None,
        include_hidden: bool = False,
        progress_interval: float = 1.0,
        discovery_interval: float = 0.5,
        node_name: str = 'deltanav_recorder',
        **kwargs,
    ):
        super().__init__(node_name, **kwargs)
        self.writer = writer
        self.all_topics = all_topics
        self.wanted = [self.resolve_topic_name(t) for t in topics]
        self.exclude = re.compile(exclude) if exclude else None
        self.include_hidden = include_hidden
        self.subs = {}
        self.received = 0
        self._t0 = time.monotonic()
        self._warned = set()
        self._use_sim_time = self.get_parameter('use_sim_time').value
        self._isatty = sys.stderr.isatty()
        self.create_timer(discovery_interval, self.discover)
        self.create_timer(0.25, self.writer.poll)
        if progress_interval > 0:
            self.create_timer(progress_interval, self.progress)
        self.discover()

    # -- discovery
    def _is_wanted(self, name: str) -> bool:
        if not self.all_topics:
            return name in self.wanted
        if name in DEFAULT_EXCLUDED:
            return False
        if not self.include_hidden and any(part.startswith('_') for part in name.split('/')):
            return False
        return not (self.exclude and self.exclude.search(name))

    def _warn_once(self, key, text):
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    def discover(self):
        for name, types in self.get_topic_names_and_types():
            if name in self.subs or not self._is_wanted(name):
                continue
            pubs = [p for p in self.get_publishers_info_by_topic(name)]
            if not pubs:
                continue  # subscribe once a publisher offers its QoS
            msgtype = pubs[0].topic_type or types[0]
            if len({p.topic_type for p in pubs}) > 1 or len(types) > 1:
                self._warn_once(('types', name), f'{name}: several types {types}; recording {msgtype}')
            try:
                cls = import_message_class(msgtype)
                msgdef, thash = (self.writer.registry or bag_io.default_registry()).definition(msgtype)
            except Exception as exc:  # noqa: BLE001
                self._warn_once(('type', name), f'{name}: cannot record type {msgtype}: {exc}')
                continue
            offered = str(pubs[0].topic_type_hash)
            if offered.startswith('RIHS01_') and offered != thash:
                self._warn_once(
                    ('hash', name),
                    f'{name}: publisher type hash {offered} differs from the '
                    f'.msg definition ({thash}); recording the publisher\'s hash',
                )
                thash = offered
            self.writer.add_topic(
                name, msgtype, [qos_from_endpoint(p.qos_profile) for p in pubs], msgdef=msgdef, type_hash=thash
            )
            qos = request_qos_for(pubs)
            self.subs[name] = self.create_subscription(
                cls, name, lambda data, topic=name: self.on_message(topic, data), qos, raw=True
            )
            self.get_logger().info(
                f'recording {name} [{msgtype}] ({qos.reliability.name.lower()}, {qos.durability.name.lower()})'
            )

    # -- messages
    def on_message(self, topic: str, data: bytes):
        stamp = self.get_clock().now().nanoseconds if self._use_sim_time else time.time_ns()
        self.writer.write(topic, stamp, data)
        self.received += 1

    def progress(self):
        line = (
            f'[record] {self.writer.message_count} msgs, {self.writer.size_bytes / 1e6:.2f} MB, '
            f'{self.writer.duration_ns / 1e9:.1f} s, {len(self.subs)} topic(s), '
            f'{len(self.writer.files)} file(s)'
        )
        sys.stderr.write(line + ('\r' if self._isatty else '\n'))
        sys.stderr.flush()


def split_ros_args(argv):
    """(our arguments, rclpy.init arguments): the ``--ros-args ... [--]`` sections go to rclpy only.

    Unlike rclpy's remove_ros_args this leaves ``FROM:=TO`` words outside --ros-args to us."""
    ours, ros, inside = [], [argv[0]] if argv else [], False
    for word in argv[1:]:
        if word == '--ros-args':
            inside = True
            ros.append(word)
        elif inside and word == '--':
            inside = False
            ros.append(word)
        elif inside:
            ros.append(word)
        else:
            ours.append(word)
    return ours, ros


def build_parser() -> argparse.ArgumentParser:
    ap = ArgumentParser(prog='record', description='Record ROS 2 topics into a rosbag2 bag (version 9).')
    ap.add_argument('topics', nargs='*', help='topics to record (relative names resolve in the node namespace)')
    ap.add_argument(
        '-a',
        '--all',
        action='store_true',
        help='record every topic, also those that appear later (except /rosout, /parameter_events and hidden topics)',
    )
    ap.add_argument('-e', '--exclude', metavar='REGEX', help='with -a: skip topics matching REGEX')
    ap.add_argument('--include-hidden-topics', action='store_true')
    ap.add_argument(
        '-o', '--output', metavar='OUT', type=output_dir, help='bag directory to create (default rosbag2_<date>-<time>)'
    )
    ap.add_argument(
        '--min-free-mb',
        type=float_range(0.0),
        default=8.0,
        help='refuse to start unless the output folder takes this many MiB (default 8)',
    )
    ap.add_argument('-s', '--storage', choices=sorted(bag_io.STORAGES), default='mcap')
    ap.add_argument(
        '-b', '--max-bag-size', type=int_range(0), default=0, metavar='BYTES', help='split at this file size'
    )
    ap.add_argument(
        '-d',
        '--max-bag-duration',
        type=float_range(0.0),
        default=0.0,
        metavar='SEC',
        help='split after this many seconds',
    )
    ap.add_argument('--compression-format', choices=['zstd', 'lz4'], help='mcap chunk compression')
    ap.add_argument(
        '--flush-interval',
        type=float_range(0.0, lo_open=True),
        default=1.0,
        metavar='SEC',
        help='at most this much recorded data is lost on a crash (default 1 s)',
    )
    ap.add_argument(
        '--progress-interval', type=float_range(0.0), default=1.0, metavar='SEC', help='0: no progress line'
    )
    ap.add_argument('--node-name', default='deltanav_recorder', type=nonempty)
    ap.add_argument(
        '--reindex', metavar='BAG', help='repair BAG after a crash and rebuild its metadata.yaml, then exit'
    )
    return ap


def main(args=None) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    argv = list(sys.argv if args is None else ['record', *args])
    ours, ros_argv = split_ros_args(argv)
    opts = build_parser().parse_args(ours)
    if opts.reindex:
        bag_io.reindex(opts.reindex)
        return 0
    if not opts.all and not opts.topics:
        build_parser().error('give topics to record, or -a')
    out = opts.output or bag_io.default_bag_name()
    try:
        folder = os.path.dirname(os.path.abspath(out))
        check_free_space(folder, int(opts.min_free_mb * 2**20), label='folder', refusal='not recording')
        writer = bag_io.BagWriter(
            out,
            opts.storage,
            max_bag_size=opts.max_bag_size,
            max_bag_duration=opts.max_bag_duration,
            flush_interval=opts.flush_interval,
            compression=opts.compression_format,
            custom_data={'recorded_with': 'uav_bringup record'},
        )
    except OSError as exc:
        sys.stderr.write(f'[record] cannot record to {os.path.abspath(out)}: {exc}\n')
        return 2
    sys.stderr.write(f'[record] recording to {os.path.abspath(out)} ({opts.storage}); Ctrl-C to stop\n')
    # Our own SIGINT/SIGTERM handler only sets a flag: rclpy's default one raises KeyboardInterrupt
    # wherever the main thread is, possibly inside a half-written mcap chunk.
    stop = {'sig': None}

    def on_signal(signum, _frame):
        stop['sig'] = signum

    rclpy.init(args=ros_argv, signal_handler_options=SignalHandlerOptions.NO)
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        node = RecorderNode(
            writer,
            opts.topics,
            all_topics=opts.all,
            exclude=opts.exclude,
            include_hidden=opts.include_hidden_topics,
            progress_interval=opts.progress_interval,
            node_name=opts.node_name,
        )
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while stop['sig'] is None and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    finally:
        writer.close()
        if node is not None:
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001
                pass
        if rclpy.ok():
            rclpy.shutdown()
        for s, h in old.items():
            signal.signal(s, h)
        sys.stderr.write(
            f'\n[record] closed {out}: {writer.message_count} msgs in {len(writer.files)} file(s), '
            f'{writer.duration_ns / 1e9:.2f} s\n'
        )
    return 0


if __name__ == '__main__':
    sys.exit(main())
