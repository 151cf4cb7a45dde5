"""``delta_node``: ``scan`` + ``mavros/local_position/odom`` -> ``scan_delta`` (uav_interfaces/ScanDelta); an event
on ``sim/episode_end`` (the vehicle was moved to a new start) starts a new stream.

The node reads no clock: its output carries its input's stamps and its wait for odometry runs on the wall clock,
so it needs no ``use_sim_time`` (the profiles start it without; /clock would only cost a callback per step).

Bad input follows :mod:`lidar_delta.stream` (dropped and counted, or NaN/negative beams read as no return);
each kind of problem gets its own warning, at most one per 5 s, with the counters.
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
import time

import rclpy
from geometry_msgs.msg import Pose2D
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from rclpy.qos import QoSProfile
from uav_common.node import config_check, declare_parameters, guard_parameters, run_node, stamp_seconds
from uav_common.node import float32_field, lean_publisher
from uav_interfaces.msg import EpisodeEvent, ScanDelta

from .parameters import DELTA_NODE
from .registration import ScanGeometry, warm_up
from .stream import DeltaStream


class DeltaNode(Node):
    def __init__(self, **kwargs):
        super().__init__("delta_node", **kwargs)
        v = declare_parameters(self, DELTA_NODE)
        beams = v["num_beams"]
        geometry = ScanGeometry(beams, -math.pi, 2 * math.pi / beams, v["range_max"])
        with config_check(self):
            # wall-time wait of a scan for the odometry of its instant (then: nearest pose, timing-dependent)
            self.stream = DeltaStream(geometry, max_pose_age=v["max_pose_age"], max_wait=v["max_wait"])
        warm_up(geometry)  # the numba kernels, before the first scan arrives
        self._headers: dict[float, tuple] = {}
        self._warned: dict[str, float] = {}
        self.pub = lean_publisher(self, ScanDelta, "scan_delta", qos_profile_sensor_data)
        # sensor QoS (best effort) with a deeper queue: a callback stalled by the machine's load loses no input
        sensor_in = QoSProfile(
            depth=20, reliability=qos_profile_sensor_data.reliability, durability=qos_profile_sensor_data.durability
        )
        self.create_subscription(LaserScan, "scan", self.on_scan, sensor_in)
        self.create_subscription(Odometry, "mavros/local_position/odom", self.on_odom, sensor_in)
        self.create_subscription(EpisodeEvent, "sim/episode_end", self.on_episode, QoSProfile(depth=10))
        self.wall = rclpy.clock.Clock()
        self._flush_timer = None
        self._start_flush_timer()
        guard_parameters(self, DELTA_NODE, self._apply_parameters)

    def _start_flush_timer(self) -> None:
        """The odometry wait is checked at half its length: a faster timer only adds wake-ups on the latency path."""
        if self._flush_timer is not None:
            self.destroy_timer(self._flush_timer)
        self._flush_timer = self.create_timer(max(self.stream.max_wait / 2, 0.005), self.flush, clock=self.wall)

    def _apply_parameters(self, changes: dict) -> None:
        """max_pose_age / max_wait at run time: the changed stream is validated before it is adopted."""
        trial = dataclasses.replace(self.stream, geometry=self.stream.geometry, counters=self.stream.counters)
        for name, value in changes.items():
            setattr(trial, name, value)
        trial.validate()
        self.stream.max_pose_age, self.stream.max_wait = trial.max_pose_age, trial.max_wait
        if "max_wait" in changes:
            self._start_flush_timer()

    def on_odom(self, msg: Odometry) -> None:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        if not self.stream.add_pose(stamp_seconds(msg.header.stamp), p.x, p.y, q.x, q.y, q.z, q.w):
            self.get_logger().warning("dropped odometry with NaN or a non-unit quaternion", throttle_duration_sec=5.0)
        self.flush()

    def on_episode(self, msg: EpisodeEvent) -> None:
        if msg.terminated or msg.truncated:
            # the vehicle is moved to a new start: no delta across episodes (by stamp, for replay parity)
            self.stream.reset_at(stamp_seconds(msg.header.stamp))

    def on_scan(self, msg: LaserScan) -> None:
        self._headers[stamp_seconds(msg.header.stamp)] = (msg.header, msg.range_min)
        self.stream.submit_scan(
            self._wall_s(), stamp_seconds(msg.header.stamp), msg.ranges, msg.angle_min, msg.angle_increment
        )
        self.flush()

    def _wall_s(self) -> float:
        return self.wall.now().nanoseconds * 1e-9

    def flush(self) -> None:
        for result, note in self.stream.ready_results(self._wall_s()):
            self.publish(result, note)

    def _warn(self, note: str, text: str, period: float = 5.0) -> None:
        """Rate-limited per kind of problem (the note with its numbers blanked)."""
        key = re.sub(r"[-+]?\d[\d.e+-]*", "#", note)
        now = time.monotonic()
        if now - self._warned.get(key, -math.inf) >= period:
            self._warned[key] = now
            self.get_logger().warning(text)

    def publish(self, result, note) -> None:
        if note:
            self._warn(note, f"{'dropped scan: ' if result is None else ''}{note} (counters: {self.stream.counters})")
        if result is None:
            return
        header, range_min = self._headers.pop(result.stamp, (None, 0.0))
        for t in [t for t in self._headers if t < result.stamp]:
            del self._headers[t]
        out = ScanDelta()
        if header is not None:
            out.header = header
        g = self.stream.geometry
        out.angle_min, out.angle_increment = float(g.angle_min), float(g.angle_increment)
        out.range_min, out.range_max = float(range_min), float(g.range_max)
        out.ranges = float32_field(result.ranges)
        out.delta = float32_field(result.delta)
        out.ego_motion = Pose2D(
            x=float(result.ego_motion[0]), y=float(result.ego_motion[1]), theta=float(result.ego_motion[2])
        )
        out.dt = float(result.dt)
        self.pub.publish(out)

    def destroy_node(self):
        # what became of every input, for whoever reads the log (the replay parity test does)
        self.get_logger().info(f"counters at exit: {self.stream.counters}")
        super().destroy_node()


COMPONENT = DeltaNode
"""What a container (``uav_bringup container``) builds for ``lidar_delta delta_node``."""


def main(args=None) -> int:
    return run_node(DeltaNode, args)


if __name__ == "__main__":
    sys.exit(main())
