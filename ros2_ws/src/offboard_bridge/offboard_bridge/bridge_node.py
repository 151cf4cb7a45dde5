"""``bridge_node``: a MAVROS look-alike over MAVLink (thin rclpy shell around :mod:`offboard_bridge.fcu_link`).

Names, types and QoS as MAVROS (all relative, so a namespace such as ``/uav1`` works):

publishes
  ``mavros/state`` mavros_msgs/State (reliable, transient local, depth 10; on every FCU heartbeat and on
  disconnect), ``mavros/extended_state`` mavros_msgs/ExtendedState, ``mavros/local_position/pose``
  PoseStamped, ``mavros/local_position/odom`` Odometry (map -> base_link, twist in base_link),
  ``mavros/local_position/velocity_local`` TwistStamped (map, ENU), ``mavros/local_position/velocity_body``
  TwistStamped (base_link), ``mavros/imu/data`` sensor_msgs/Imu (SensorDataQoS); the telemetry streams are built
  and sent only while someone subscribes (``uav_common.node.wanted``; the state topics always, they are latched)
subscribes (SensorDataQoS)
  ``mavros/setpoint_velocity/cmd_vel`` TwistStamped, ``mavros/setpoint_velocity/cmd_vel_unstamped`` Twist,
  ``mavros/setpoint_raw/local`` mavros_msgs/PositionTarget
services (on a second node, ``<name>_commands``, in the same process and namespace: they wait for the FCU's
COMMAND_ACK in threads of their own, so the setpoint path keeps a single-threaded executor)
  ``mavros/cmd/arming`` CommandBool, ``mavros/set_mode`` SetMode, ``mavros/cmd/command`` CommandLong,
  ``mavros/cmd/takeoff`` / ``mavros/cmd/land`` CommandTOL

Deviations from MAVROS, documented: header stamps are the receive time on this node's clock (no FCU time
sync), and setpoints with NaN/inf in a used field are dropped here with a throttled warning (MAVROS would
forward them). Setpoints beyond PX4's limits are passed on as MAVROS does; the autopilot (PX4, or the sim's
commander) clips them to MPC_XY_VEL_MAX / MPC_Z_VEL_MAX_* / MC_YAWRATE_MAX. ``imu/data`` has no linear
acceleration (covariance[0] = -1). The default ``fcu_url`` binds loopback only. On shutdown (SIGINT / SIGTERM)
a last ``mavros/state`` with ``connected: false`` goes out; after a SIGKILL nothing can, so clients should
treat a silent ``mavros/state`` (MAVROS publishes on every FCU heartbeat) as a lost link, as policy_node does.
"""

from __future__ import annotations

import math
import sys
import threading
from dataclasses import replace

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from mavros_msgs.msg import ExtendedState, PositionTarget, State
from mavros_msgs.srv import CommandBool, CommandLong, CommandTOL, SetMode
from nav_msgs.msg import Odometry
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu
from uav_common.node import config_check, declare_parameters, run_node, wanted

from . import frames
from .fcu_link import (
    FRAME_BODY_NED,
    FRAME_BODY_OFFSET_NED,
    FRAME_LOCAL_NED,
    FRAME_LOCAL_OFFSET_NED,
    FcuLink,
    FcuState,
    parse_fcu_url,
)
from .parameters import BRIDGE_NODE

_FRAMES = {
    "LOCAL_NED": FRAME_LOCAL_NED,
    "LOCAL_OFFSET_NED": FRAME_LOCAL_OFFSET_NED,
    "BODY_NED": FRAME_BODY_NED,
    "BODY_OFFSET_NED": FRAME_BODY_OFFSET_NED,
}
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22

STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class _RosLogAdapter:
    """Lets the plain-Python core log (printf-style, like `logging`) into the node's ROS logger."""

    def __init__(self, ros_logger):
        self._l = ros_logger

    def _fmt(self, msg, args):
        return msg % args if args else msg

    def debug(self, msg, *args):
        self._l.debug(self._fmt(msg, args))

    def info(self, msg, *args):
        self._l.info(self._fmt(msg, args))

    def warning(self, msg, *args):
        self._l.warning(self._fmt(msg, args))

    def error(self, msg, *args):
        self._l.error(self._fmt(msg, args))


GIL_SWITCH_INTERVAL_S = 1e-4
"""CPython's thread switch interval in this process (default 5 ms). The MAVLink reader thread and the executor
thread take turns on the GIL, and a thread woken by a datagram or a ROS message can wait a whole interval for the
other to yield it. Lockstep topic training with one sim (``./deltanav bench`` topics, N = 1, 2 idle cores):
47 env steps/s and 16.5 ms of bridge CPU per step at 5 ms, 89 at 0.5 ms, 117 and 4.4 ms at 0.1 ms."""


def _finite(*values) -> bool:
    return all(math.isfinite(v) for v in values)


class BridgeNode(Node):
    def __init__(self, **kwargs):
        sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)  # whatever process hosts it (alone, or in a container)
        super().__init__("mavros", **kwargs)
        v = declare_parameters(self, BRIDGE_NODE)
        fcu_url = v["fcu_url"]
        tgt_sys, tgt_comp = v["target_system_id"], v["target_component_id"]
        self.frame_id, self.child_frame_id = v["frame_id"], v["child_frame_id"]
        # MAVROS's time plugin: NONE stamps telemetry with the receive time; PASSTHROUGH uses the FCU's own
        # time_boot_ms as ROS time, which in lockstep (FCU time == /clock) pairs each pose with its scan exactly
        self.timesync_mode = v["time.timesync_mode"]
        self.vel_frame = _FRAMES[v["setpoint_velocity.mav_frame"]]
        with config_check(self):
            try:
                parse_fcu_url(fcu_url)
                self.link = FcuLink(
                    fcu_url,
                    system_id=v["system_id"],
                    component_id=v["component_id"],
                    target_system_id=tgt_sys,
                    target_component_id=tgt_comp,
                    conn_timeout=v["conn_timeout"],
                    heartbeat_rate=v["heartbeat_rate"],
                    command_ack_timeout=v["command_ack_timeout"],
                    logger=_RosLogAdapter(self.get_logger()),
                )
            except (ValueError, OSError) as e:
                reason = getattr(e, "strerror", None) or str(e)
                raise ValueError(reason if fcu_url in reason else f"fcu_url {fcu_url!r}: {reason}") from None
        self.dropped_setpoints = 0

        self.pub_state = self.create_publisher(State, "mavros/state", STATE_QOS)
        self.pub_ext = self.create_publisher(ExtendedState, "mavros/extended_state", STATE_QOS)
        self.pub_pose = self.create_publisher(PoseStamped, "mavros/local_position/pose", qos_profile_sensor_data)
        self.pub_odom = self.create_publisher(Odometry, "mavros/local_position/odom", qos_profile_sensor_data)
        self.pub_vel_local = self.create_publisher(
            TwistStamped, "mavros/local_position/velocity_local", qos_profile_sensor_data
        )
        self.pub_vel_body = self.create_publisher(
            TwistStamped, "mavros/local_position/velocity_body", qos_profile_sensor_data
        )
        self.pub_imu = self.create_publisher(Imu, "mavros/imu/data", qos_profile_sensor_data)

        srv_group = ReentrantCallbackGroup()
        self.create_subscription(
            TwistStamped,
            "mavros/setpoint_velocity/cmd_vel",
            lambda m: self.on_cmd_vel(m.twist),
            qos_profile_sensor_data,
        )
        self.create_subscription(
            Twist, "mavros/setpoint_velocity/cmd_vel_unstamped", self.on_cmd_vel, qos_profile_sensor_data
        )
        self.create_subscription(
            PositionTarget, "mavros/setpoint_raw/local", self.on_raw_local, qos_profile_sensor_data
        )
        # The services block until the FCU's COMMAND_ACK, so they live on a node of their own that main() spins
        # in another thread: the setpoint path stays on a fast single-threaded executor and is never held up.
        # Same namespace and remaps; its own name even under a process-wide `-r __node:=x` (as `./deltanav up` and
        # launch pass), because a node's local arguments are applied before the global ones.
        # In a container this node's own arguments (parameters, remaps) are local ones: the command node gets them
        # too, after its name (rcl applies the first matching name rule), as it would get a process's global ones.
        commands_name = f"{self.get_name()}_commands"
        self.command_node = Node(
            commands_name,
            namespace=self.get_namespace(),
            context=self.context,
            cli_args=["--ros-args", "-r", f"__node:={commands_name}"] + list(kwargs.get("cli_args") or []),
            start_parameter_services=False,
        )
        for srv_type, name, callback in (
            (CommandBool, "mavros/cmd/arming", self.on_arming),
            (SetMode, "mavros/set_mode", self.on_set_mode),
            (CommandLong, "mavros/cmd/command", self.on_command),
            (CommandTOL, "mavros/cmd/takeoff", self.on_takeoff),
            (CommandTOL, "mavros/cmd/land", self.on_land),
        ):
            self.command_node.create_service(srv_type, name, callback, callback_group=srv_group)

        self.link.on_state.append(self.publish_state)
        self.link.on_extended_state.append(self.publish_extended_state)
        self.link.on_local_position.append(self.publish_local_position)
        self.link.on_attitude.append(self.publish_imu)
        self.publish_state(self.link.state)  # latched "not connected" until the first heartbeat
        self.link.start()
        self.get_logger().info(f"MAVROS emulation: fcu_url {fcu_url}, target {tgt_sys}.{tgt_comp}")

    def destroy_node(self):
        try:
            try:
                self.publish_state(replace(self.link.state, connected=False))  # tell subscribers we are gone
            except Exception:  # noqa: BLE001 (shutting down anyway)
                pass
            self.link.close()
        finally:
            self.command_node.destroy_node()
            super().destroy_node()

    # ------------------------------------------------------------------ FCU -> ROS

    def _header(self, msg, frame_id):
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = frame_id
        return msg

    def publish_state(self, s: FcuState) -> None:
        m = self._header(State(), "")
        m.connected, m.armed, m.guided, m.manual_input = s.connected, s.armed, s.guided, s.manual_input
        m.mode, m.system_status = s.mode, int(s.system_status) & 0xFF
        self.pub_state.publish(m)

    def publish_extended_state(self, s: FcuState) -> None:
        m = self._header(ExtendedState(), "")
        m.vtol_state, m.landed_state = int(s.vtol_state) & 0xFF, int(s.landed_state) & 0xFF
        self.pub_ext.publish(m)

    def publish_local_position(self, lp) -> None:
        """odom always (delta and policy read it); pose and the two velocities only when someone listens."""
        att = self.link.attitude
        q = att.orientation if att is not None else frames.quat_from_euler(0, 0, 0)
        w_body = att.angular_velocity if att is not None else [0.0, 0.0, 0.0]
        qx, qy, qz, qw = frames.quat_to_ros(q)
        pose = self._header(PoseStamped(), self.frame_id)
        if self.timesync_mode == "PASSTHROUGH":
            sec = int(lp.stamp)
            pose.header.stamp.sec, pose.header.stamp.nanosec = sec, int(round((lp.stamp - sec) * 1e9)) % 1_000_000_000
        p = pose.pose.position
        p.x, p.y, p.z = (float(v) for v in lp.position)
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = qx, qy, qz, qw

        v_body = frames.rotate_world_to_body(q, lp.velocity)
        odom = self._header(Odometry(), self.frame_id)
        odom.header.stamp = pose.header.stamp
        odom.child_frame_id = self.child_frame_id
        odom.pose.pose = pose.pose
        tl, ta = odom.twist.twist.linear, odom.twist.twist.angular
        tl.x, tl.y, tl.z = (float(v) for v in v_body)
        ta.x, ta.y, ta.z = (float(v) for v in w_body)
        if wanted(self.pub_odom):
            self.pub_odom.publish(odom)  # first: the delta and policy nodes wait for it
        if wanted(self.pub_pose):
            self.pub_pose.publish(pose)

        if wanted(self.pub_vel_local):
            vl = self._header(TwistStamped(), self.frame_id)
            vl.header.stamp = pose.header.stamp
            vl.twist.linear.x, vl.twist.linear.y, vl.twist.linear.z = (float(v) for v in lp.velocity)
            w_world = frames.rotate_body_to_world(q, w_body)
            vl.twist.angular.x, vl.twist.angular.y, vl.twist.angular.z = (float(v) for v in w_world)
            self.pub_vel_local.publish(vl)

        if wanted(self.pub_vel_body):
            vb = self._header(TwistStamped(), self.child_frame_id)
            vb.header.stamp = pose.header.stamp
            vb.twist = odom.twist.twist
            self.pub_vel_body.publish(vb)

    def publish_imu(self, att) -> None:
        if not wanted(self.pub_imu):
            return
        m = self._header(Imu(), self.child_frame_id)
        o = m.orientation
        o.x, o.y, o.z, o.w = frames.quat_to_ros(att.orientation)
        av = m.angular_velocity
        av.x, av.y, av.z = (float(v) for v in att.angular_velocity)
        m.linear_acceleration_covariance[0] = -1.0
        self.pub_imu.publish(m)

    # ------------------------------------------------------------------ ROS -> FCU

    def _drop(self, what: str) -> None:
        self.dropped_setpoints += 1
        self.get_logger().warning(
            f"{what} with NaN/inf dropped ({self.dropped_setpoints} so far)", throttle_duration_sec=5.0
        )

    def on_cmd_vel(self, twist: Twist) -> None:
        lin, az = twist.linear, twist.angular.z
        if not _finite(lin.x, lin.y, lin.z, az):
            return self._drop("cmd_vel")
        self.link.send_velocity([lin.x, lin.y, lin.z], az, frame=self.vel_frame)

    def on_raw_local(self, msg: PositionTarget) -> None:
        tm = int(msg.type_mask)
        used = []
        if not tm & 7:
            used += [msg.position.x, msg.position.y, msg.position.z]
        if not tm & 56:
            used += [msg.velocity.x, msg.velocity.y, msg.velocity.z]
        if not tm & 1024:
            used.append(msg.yaw)
        if not tm & 2048:
            used.append(msg.yaw_rate)
        if not _finite(*used):
            return self._drop("setpoint_raw/local")
        p, v, a = msg.position, msg.velocity, msg.acceleration_or_force
        self.link.send_position_target(
            int(msg.coordinate_frame),
            tm,
            [p.x, p.y, p.z],
            [v.x, v.y, v.z],
            [a.x, a.y, a.z],
            float(msg.yaw),
            float(msg.yaw_rate),
        )

    def on_arming(self, req, resp):
        resp.success, resp.result = self.link.arming(bool(req.value))
        return resp

    def on_set_mode(self, req, resp):
        resp.mode_sent = self.link.set_mode(req.custom_mode, int(req.base_mode))
        return resp

    def on_command(self, req, resp):
        resp.success, resp.result = self.link.command_long(
            int(req.command),
            req.param1,
            req.param2,
            req.param3,
            req.param4,
            req.param5,
            req.param6,
            req.param7,
            confirmation=int(req.confirmation),
        )
        return resp

    def on_takeoff(self, req, resp):
        resp.success, resp.result = self.link.command_long(
            MAV_CMD_NAV_TAKEOFF, req.min_pitch, 0.0, 0.0, req.yaw, req.latitude, req.longitude, req.altitude
        )
        return resp

    def on_land(self, req, resp):
        resp.success, resp.result = self.link.command_long(
            MAV_CMD_NAV_LAND, 0.0, 0.0, 0.0, req.yaw, req.latitude, req.longitude, req.altitude
        )
        return resp

    def start_helpers(self):
        """The setpoint path wants the lowest latency: a single-threaded executor (rclpy's multi-threaded one costs
        ~2 ms more per setpoint here), shared with whatever nodes this process hosts. The services block on
        COMMAND_ACK, so the command node gets a multi-threaded executor of its own in another thread, and a slow or
        silent FCU never stalls the setpoint stream (tests/test_reliability_bridge.py). rclpy's experimental
        EventsExecutor busy-looped at 100 % CPU without dispatching and ignored SIGTERM (rclpy 7.1.6). Returns the
        function that stops it (:func:`uav_common.node.spin_nodes` calls both)."""
        commands = MultiThreadedExecutor(num_threads=2)
        commands.add_node(self.command_node)
        threading.Thread(target=commands.spin, name="mavros-commands", daemon=True).start()
        return lambda: commands.shutdown(timeout_sec=1.0)


COMPONENT = BridgeNode
"""What a container (``uav_bringup container``) builds for ``offboard_bridge bridge_node``."""


def main(args=None) -> int:
    return run_node(BridgeNode, args)


if __name__ == "__main__":
    sys.exit(main())
