"""``delta_node``: ``scan`` + ``mavros/local_position/odom`` -> ``scan_delta`` (uav_interfaces/ScanDelta)."""

from __future__ import annotations

import math

import rclpy
from geometry_msgs.msg import Pose2D
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from uav_interfaces.msg import ScanDelta

from .registration import ScanGeometry
from .stream import DeltaStream


def stamp_seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class DeltaNode(Node):
    def __init__(self):
        super().__init__("delta_node")
        beams = self.declare_parameter("num_beams", 360).value
        range_max = self.declare_parameter("range_max", 5.0).value
        self.declare_parameter("max_pose_age", 0.1)
        geometry = ScanGeometry(beams, -math.pi, 2 * math.pi / beams, range_max)
        self.stream = DeltaStream(geometry, max_pose_age=self.get_parameter("max_pose_age").value)
        self.pub = self.create_publisher(ScanDelta, "scan_delta", qos_profile_sensor_data)
        self.create_subscription(LaserScan, "scan", self.on_scan, qos_profile_sensor_data)
        self.create_subscription(Odometry, "mavros/local_position/odom", self.on_odom, qos_profile_sensor_data)

    def on_odom(self, msg: Odometry) -> None:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        if not self.stream.add_pose(stamp_seconds(msg.header.stamp), p.x, p.y, q.x, q.y, q.z, q.w):
            self.get_logger().warning("dropped odometry with NaN or a non-unit quaternion",
                                      throttle_duration_sec=5.0)

    def on_scan(self, msg: LaserScan) -> None:
        result, note = self.stream.add_scan(stamp_seconds(msg.header.stamp), msg.ranges, msg.angle_min,
                                            msg.angle_increment)
        if note:
            self.get_logger().warning(f"{'dropped scan: ' if result is None else ''}{note} "
                                      f"(counters: {self.stream.counters})", throttle_duration_sec=5.0)
        if result is None:
            return
        out = ScanDelta()
        out.header = msg.header
        g = self.stream.geometry
        out.angle_min, out.angle_increment = float(g.angle_min), float(g.angle_increment)
        out.range_min, out.range_max = float(msg.range_min), float(g.range_max)
        out.ranges = result.ranges.astype("float32").tolist()
        out.delta = result.delta.astype("float32").tolist()
        out.ego_motion = Pose2D(x=float(result.ego_motion[0]), y=float(result.ego_motion[1]),
                                theta=float(result.ego_motion[2]))
        out.dt = float(result.dt)
        self.pub.publish(out)


def main(args=None):
    rclpy.init(args=args)
    node = DeltaNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
