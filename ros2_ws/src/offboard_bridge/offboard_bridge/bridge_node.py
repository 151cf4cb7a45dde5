"""``bridge_node``: a MAVROS look-alike over MAVLink (thin rclpy shell around :mod:`offboard_bridge.fcu_link`).

Nodes as MAVROS 2 lays them out: the main node (``mavros`` unless renamed; MAVROS's UAS node) and one node per
plugin in the namespace ``<ns>/mavros`` (``/uav0/mavros/sys``, ``time``, ``cmd``, ``local_position``,
``global_position``, ``imu``, ``setpoint_velocity``, ``setpoint_position``, ``setpoint_raw``, ``home_position``,
``param``), each declaring MAVROS's parameters with MAVROS's defaults (:mod:`offboard_bridge.parameters`), so a
MAVROS ``px4_config.yaml`` loads with ``--params-file``. The plugin nodes host the services and the parameters;
the topics are the main node's, under the same names (all relative, so a namespace such as ``/uav1`` works):

publishes
  ``mavros/state`` mavros_msgs/State and ``mavros/extended_state`` (reliable, transient local, depth 10; state on
  every FCU heartbeat and on disconnect), ``mavros/home_position/home`` HomePosition (latched);
  SensorDataQoS, built and sent only while someone subscribes (``uav_common.node.wanted``):
  ``mavros/local_position/pose`` PoseStamped, ``.../odom`` Odometry (frame_id -> tf.child_frame_id, twist in the
  body frame), ``.../velocity_local`` (ENU) and ``.../velocity_body`` TwistStamped (both in tf.child_frame_id, as
  MAVROS 2 stamps them), ``mavros/imu/data`` and ``mavros/imu/data_raw`` sensor_msgs/Imu,
  ``mavros/global_position/global`` NavSatFix, ``.../local`` Odometry, ``.../rel_alt`` and ``.../compass_hdg``
  Float64, ``mavros/battery`` BatteryState, ``mavros/statustext/recv`` StatusText,
  ``mavros/setpoint_raw/target_local`` PositionTarget and ``.../target_attitude`` AttitudeTarget (what the FCU
  reports as its current setpoint)
subscribes (SensorDataQoS)
  ``mavros/setpoint_velocity/cmd_vel`` TwistStamped, ``.../cmd_vel_unstamped`` Twist,
  ``mavros/setpoint_position/local`` PoseStamped, ``mavros/setpoint_raw/local`` PositionTarget,
  ``mavros/setpoint_raw/attitude`` AttitudeTarget, ``mavros/statustext/send`` StatusText
services (on the plugin nodes, spun by a multi-threaded executor of their own: they wait for the FCU's answer, so
the setpoint path keeps a single-threaded executor)
  ``mavros/cmd/arming`` CommandBool, ``mavros/cmd/command`` CommandLong, ``mavros/cmd/command_int`` CommandInt,
  ``mavros/cmd/takeoff`` / ``mavros/cmd/land`` CommandTOL, ``mavros/set_mode`` SetMode, ``mavros/set_stream_rate``
  StreamRate, ``mavros/set_message_interval`` MessageInterval, ``mavros/home_position/req_update`` Trigger,
  ``mavros/param/pull`` ParamPull, ``mavros/param/set`` ParamSetV2; after a pull the ``mavros/param`` node's ROS
  parameters mirror the FCU's (``ros2 param set`` on one sends PARAM_SET)

Time sync as MAVROS's ``time`` plugin: with ``timesync_mode`` MAVLINK and a ``timesync_rate``, TIMESYNC requests go
out, ``mavros/timesync_status`` reports each answer, and FCU data is stamped with its FCU time plus the estimated
offset once it has converged (:mod:`offboard_bridge.timesync`); PASSTHROUGH stamps with the FCU's time itself; the
rest, and MAVLINK before convergence, with the receive time on this node's clock.

Deviations from MAVROS, documented: the offset estimate has no clock-skew term; no geoid
model, so altitudes are the FCU's AMSL values; ``/tf`` (with ``tf.send`` on) carries only the plugins' own
transforms, built while someone subscribes; setpoints with NaN/inf in a used field are dropped here with a throttled warning
(MAVROS would forward them). Setpoints beyond PX4's limits are passed on as MAVROS does; the autopilot (PX4, or the
sim's commander) clips them to MPC_XY_VEL_MAX / MPC_Z_VEL_MAX_* / MC_YAWRATE_MAX. ``imu/data`` has no linear
acceleration (covariance[0] = -1) until the FCU streams HIGHRES_IMU or SCALED_IMU. The default ``fcu_url`` binds
loopback only. ``fcu_signing_key_file`` (MAVROS has no signing) signs the FCU link with MAVLink 2 signing and drops
whatever the FCU sends unsigned, wrongly signed or replayed (docs/design.md section 10). On shutdown (SIGINT / SIGTERM) a last ``mavros/state`` with ``connected: false`` goes out; after a
SIGKILL nothing can, so clients should treat a silent ``mavros/state`` (MAVROS publishes on every FCU heartbeat) as
a lost link, as policy_node does.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import replace
from functools import partial

from geometry_msgs.msg import PoseStamped, TransformStamped, Twist, TwistStamped
from mavros_msgs.msg import (
    AttitudeTarget,
    ExtendedState,
    HomePosition,
    PositionTarget,
    State,
    StatusText,
    TimesyncStatus,
)
from mavros_msgs.srv import (
    CommandBool,
    CommandInt,
    CommandLong,
    CommandTOL,
    MessageInterval,
    ParamPull,
    ParamSetV2,
    SetMode,
    StreamRate,
)
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, ParameterValue, SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import BatteryState, Imu, NavSatFix
from std_msgs.msg import Float64
from std_srvs.srv import Trigger
from uav_common.mavlink_signing import check_key_file
from uav_common.node import config_check, declare_parameters, guard_parameters, run_node, wanted
from uav_common.node import lean_publisher, stamp_from_seconds

from . import frames, telemetry
from .fcu_link import (
    FRAME_BODY_NED,
    FRAME_BODY_OFFSET_NED,
    FRAME_LOCAL_NED,
    FRAME_LOCAL_OFFSET_NED,
    FcuLink,
    FcuState,
    parse_fcu_url,
)
from .fcu_params import FcuParams
from .parameters import MAVROS_NODE, PLUGIN_NAMESPACE, PLUGIN_NODES
from .timesync import DEFAULTS as TIMESYNC_DEFAULTS

_FRAMES = {
    "LOCAL_NED": FRAME_LOCAL_NED,
    "LOCAL_OFFSET_NED": FRAME_LOCAL_OFFSET_NED,
    "BODY_NED": FRAME_BODY_NED,
    "BODY_OFFSET_NED": FRAME_BODY_OFFSET_NED,
}
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_GET_HOME_POSITION = 410
MAV_CMD_SET_MESSAGE_INTERVAL = 511
_STATUSTEXT_LEVELS = ("error",) * 4 + ("warning",) + ("info",) * 2 + ("debug",)
"""MAV_SEVERITY (0 EMERGENCY .. 7 DEBUG) -> the ROS log level MAVROS logs an FCU's STATUSTEXT at."""

STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
"""tf2's broadcaster QoS (``/tf``)."""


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


def _xyz(vec, values) -> None:
    vec.x, vec.y, vec.z = (float(v) for v in values)


def _quat(msg_q, q) -> None:
    msg_q.x, msg_q.y, msg_q.z, msg_q.w = frames.quat_to_ros(q)


def _cov3(stdev: float) -> list[float]:
    v = float(stdev) ** 2
    return [v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v]


def plugin_namespace(namespace: str) -> str:
    """``/uav0`` -> ``/uav0/mavros``: where the plugin nodes of a main node in ``namespace`` live."""
    return namespace.rstrip("/") + "/" + PLUGIN_NAMESPACE


class BridgeNode(Node):
    def __init__(self, **kwargs):
        sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)  # whatever process hosts it (alone, or in a container)
        super().__init__("mavros", **kwargs)
        v = declare_parameters(self, MAVROS_NODE)
        fcu_url = v["fcu_url"]
        tgt_sys, tgt_comp = v["target_system_id"], v["target_component_id"]
        # Plugin nodes as MAVROS 2 creates them (named as the plugin, in the namespace of the main node's topics).
        # Their names hold even under a process-wide `-r __node:=x` / `-r __ns:=y` (as `./deltanav up` and launch
        # pass), because a node's local arguments are applied before the global ones. In a container this node's
        # own arguments (parameters, remaps) are local ones: the plugin nodes get them too, after their own name
        # and namespace (rcl applies the first matching rule), as they would get a process's global ones.
        self.plugin_nodes: dict[str, Node] = {}
        self.cfg: dict[str, dict] = {}
        for name, params in PLUGIN_NODES.items():
            node = self._plugin_node(name, kwargs)
            self.plugin_nodes[name] = node
            self.cfg[name] = declare_parameters(node, params)
        self.dropped_setpoints = 0
        with config_check(self):
            if v["fcu_signing_key_file"]:  # checked apart, so that its error does not read as fcu_url's
                check_key_file(v["fcu_signing_key_file"], "fcu_signing_key_file", may_be_absent=False)
            try:
                parse_fcu_url(fcu_url)
                self.link = FcuLink(
                    fcu_url,
                    system_id=v["system_id"],
                    component_id=v["component_id"],
                    target_system_id=tgt_sys,
                    target_component_id=tgt_comp,
                    conn_timeout=self.cfg["sys"]["conn_timeout"],
                    heartbeat_rate=self.cfg["sys"]["heartbeat_rate"],
                    command_ack_timeout=self.cfg["cmd"]["command_ack_timeout"],
                    logger=_RosLogAdapter(self.get_logger()),
                    signing_key_file=v["fcu_signing_key_file"],
                    timesync_rate=self._timesync_rate(),
                    timesync=self._timesync_settings(),
                    clock_ns=lambda: self.get_clock().now().nanoseconds,
                )
            except (ValueError, OSError) as e:
                reason = getattr(e, "strerror", None) or str(e)
                raise ValueError(reason if fcu_url in reason else f"fcu_url {fcu_url!r}: {reason}") from None
        for name, params in PLUGIN_NODES.items():
            guard_parameters(self.plugin_nodes[name], params, partial(self._apply, name))
        self.fcu_params = FcuParams(self.link, timeout=self.cfg["cmd"]["command_ack_timeout"])
        self._mirroring = threading.local()
        self.plugin_nodes["param"].add_on_set_parameters_callback(self._on_param_node_set)
        self.fcu_params.on_change.append(self._mirror_param)
        self.map_origin = telemetry.MapOrigin()
        self._battery_status_seen = False
        self._highres_imu_seen = False
        self._linear_acceleration = None
        self.pub_tf = None  # created once a plugin's tf.send is on

        sensor = qos_profile_sensor_data

        def pub(msg_type, topic, qos):
            return lean_publisher(self, msg_type, topic, qos)

        self.pub_state = pub(State, "mavros/state", STATE_QOS)
        self.pub_ext = pub(ExtendedState, "mavros/extended_state", STATE_QOS)
        self.pub_home = pub(HomePosition, "mavros/home_position/home", STATE_QOS)
        self.pub_pose = pub(PoseStamped, "mavros/local_position/pose", sensor)
        self.pub_odom = pub(Odometry, "mavros/local_position/odom", sensor)
        self.pub_vel_local = pub(TwistStamped, "mavros/local_position/velocity_local", sensor)
        self.pub_vel_body = pub(TwistStamped, "mavros/local_position/velocity_body", sensor)
        self.pub_imu = pub(Imu, "mavros/imu/data", sensor)
        self.pub_imu_raw = pub(Imu, "mavros/imu/data_raw", sensor)
        self.pub_gp_fix = pub(NavSatFix, "mavros/global_position/global", sensor)
        self.pub_gp_local = pub(Odometry, "mavros/global_position/local", sensor)
        self.pub_gp_rel_alt = pub(Float64, "mavros/global_position/rel_alt", sensor)
        self.pub_gp_hdg = pub(Float64, "mavros/global_position/compass_hdg", sensor)
        self.pub_battery = pub(BatteryState, "mavros/battery", sensor)
        self.pub_statustext = pub(StatusText, "mavros/statustext/recv", sensor)
        self.pub_target_local = pub(PositionTarget, "mavros/setpoint_raw/target_local", sensor)
        self.pub_target_attitude = pub(AttitudeTarget, "mavros/setpoint_raw/target_attitude", sensor)
        self.pub_timesync = lean_publisher(self.plugin_nodes["time"], TimesyncStatus, "timesync_status", sensor)

        sub = self.create_subscription
        sub(TwistStamped, "mavros/setpoint_velocity/cmd_vel", lambda m: self.on_cmd_vel(m.twist), sensor)
        sub(Twist, "mavros/setpoint_velocity/cmd_vel_unstamped", self.on_cmd_vel, sensor)
        sub(PoseStamped, "mavros/setpoint_position/local", self.on_position_local, sensor)
        sub(PositionTarget, "mavros/setpoint_raw/local", self.on_raw_local, sensor)
        sub(AttitudeTarget, "mavros/setpoint_raw/attitude", self.on_raw_attitude, sensor)
        sub(StatusText, "mavros/statustext/send", self.on_statustext_send, sensor)

        group = ReentrantCallbackGroup()
        for plugin, srv_type, name, callback in (
            ("cmd", CommandBool, "~/arming", self.on_arming),
            ("cmd", CommandLong, "~/command", self.on_command),
            ("cmd", CommandInt, "~/command_int", self.on_command_int),
            ("cmd", CommandTOL, "~/takeoff", self.on_takeoff),
            ("cmd", CommandTOL, "~/land", self.on_land),
            ("sys", SetMode, "set_mode", self.on_set_mode),
            ("sys", StreamRate, "set_stream_rate", self.on_set_stream_rate),
            ("sys", MessageInterval, "set_message_interval", self.on_set_message_interval),
            ("home_position", Trigger, "~/req_update", self.on_home_req_update),
            ("param", ParamPull, "~/pull", self.on_param_pull),
            ("param", ParamSetV2, "~/set", self.on_param_set),
        ):
            self.plugin_nodes[plugin].create_service(srv_type, name, callback, callback_group=group)

        self.link.on_state.append(self._while_up(self.publish_state))
        self.link.on_extended_state.append(self._while_up(self.publish_extended_state))
        self.link.on_local_position.append(self._while_up(self.publish_local_position))
        self.link.on_attitude.append(self._while_up(self.publish_imu))
        self.link.on_message.append(self._while_up(self.on_fcu_message))
        self.link.on_timesync.append(self._while_up(self.publish_timesync_status))
        self.publish_state(self.link.state)  # latched "not connected" until the first heartbeat
        self.link.start()
        self.get_logger().info(
            f"MAVROS emulation: fcu_url {fcu_url}, target {tgt_sys}.{tgt_comp}"
            + (f", MAVLink signing on (key {v['fcu_signing_key_file']})" if self.link.signing else "")
        )

    def _plugin_node(self, name: str, kwargs: dict) -> Node:
        ns = plugin_namespace(self.get_namespace())
        return Node(
            name,
            namespace=ns,
            context=self.context,
            cli_args=["--ros-args", "-r", f"__ns:={ns}", "-r", f"__node:={name}"] + list(kwargs.get("cli_args") or []),
            # the system clock: a plugin node stamps nothing, and with use_sim_time each of them would take every
            # /clock message (every lockstep step) on the services' executor
            parameter_overrides=list(kwargs.get("parameter_overrides") or [])
            + [Parameter("use_sim_time", value=False)],
            use_global_arguments=kwargs.get("use_global_arguments", True),
        )

    def _apply(self, plugin: str, changes: dict) -> None:
        """A run-time change of a plugin parameter (already checked against its declaration)."""
        self.cfg[plugin].update(changes)
        if plugin == "sys":
            self.link.conn_timeout = float(self.cfg["sys"]["conn_timeout"])
            self.link.heartbeat_rate = float(self.cfg["sys"]["heartbeat_rate"])
        elif plugin == "cmd":
            self.link.command_ack_timeout = float(self.cfg["cmd"]["command_ack_timeout"])
        elif plugin == "time":
            self.link.timesync_rate = self._timesync_rate()
            self.link.timesync.configure(**self._timesync_settings())

    def _timesync_rate(self) -> float:
        """TIMESYNC requests go out only in MAVLINK mode (MAVROS keeps its timer and sends nothing otherwise)."""
        t = self.cfg["time"]
        return float(t["timesync_rate"]) if t["timesync_mode"] == "MAVLINK" else 0.0

    def _timesync_settings(self) -> dict:
        """The estimator's settings from the ``time`` node's parameters of the same names."""
        return {k: v for k, v in self.cfg["time"].items() if k in TIMESYNC_DEFAULTS}

    def _while_up(self, callback):
        """``callback`` for the FCU reader, quiet once the context is shut down: a signal shuts it down before the
        spin ends and the reader is stopped, and what comes in between cannot be published anyway."""

        def from_fcu(value) -> None:
            try:
                callback(value)
            except RCLError:
                if self.context.ok():
                    raise

        return from_fcu

    def destroy_node(self):
        try:
            try:
                self.publish_state(replace(self.link.state, connected=False))  # tell subscribers we are gone
            except Exception:  # noqa: BLE001 (shutting down anyway)
                pass
            self.link.close()
        finally:
            for node in self.plugin_nodes.values():
                node.destroy_node()
            super().destroy_node()

    # ------------------------------------------------------------------ FCU -> ROS

    def _header(self, msg, frame_id, fcu_seconds: float | None = None):
        """Stamp and frame. PASSTHROUGH stamps with the FCU's own time since boot (in lockstep that is the sim
        time, which pairs each pose with its scan exactly); MAVLINK with the FCU's time moved onto this node's clock
        by the TIMESYNC offset, once it has converged; otherwise the receive time on this node's clock."""
        mode = self.cfg["time"]["timesync_mode"]
        if fcu_seconds is not None and mode == "MAVLINK":
            fcu_seconds = self.link.timesync.to_local_seconds(fcu_seconds)
        if fcu_seconds is not None and mode in ("PASSTHROUGH", "MAVLINK"):
            msg.header.stamp = stamp_from_seconds(fcu_seconds)
        else:
            msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = frame_id
        return msg

    def publish_timesync_status(self, sample) -> None:
        if not wanted(self.pub_timesync):
            return
        m = self._header(TimesyncStatus(), "")
        m.remote_timestamp_ns = max(0, sample.remote_ns)
        m.observed_offset_ns, m.estimated_offset_ns = sample.observed_offset_ns, sample.estimated_offset_ns
        m.round_trip_time_ms = sample.rtt_ns / 1e6
        self.pub_timesync.publish(m)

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
        """odom first (delta and policy read it); pose and the two velocities only when someone listens."""
        lcfg = self.cfg["local_position"]
        body = lcfg["tf.child_frame_id"]
        att = self.link.attitude
        q = att.orientation if att is not None else frames.quat_from_euler(0, 0, 0)
        w_body = att.angular_velocity if att is not None else [0.0, 0.0, 0.0]
        pose = self._header(PoseStamped(), lcfg["frame_id"], lp.stamp)
        _xyz(pose.pose.position, lp.position)
        _quat(pose.pose.orientation, q)

        v_body = frames.rotate_world_to_body(q, lp.velocity)
        if wanted(self.pub_odom):
            odom = Odometry()
            odom.header = pose.header
            odom.child_frame_id = body
            odom.pose.pose = pose.pose
            _xyz(odom.twist.twist.linear, v_body)
            _xyz(odom.twist.twist.angular, w_body)
            self.pub_odom.publish(odom)
        if wanted(self.pub_pose):
            self.pub_pose.publish(pose)
        if wanted(self.pub_vel_local):
            vl = TwistStamped()
            vl.header.stamp, vl.header.frame_id = pose.header.stamp, body
            _xyz(vl.twist.linear, lp.velocity)
            _xyz(vl.twist.angular, frames.rotate_body_to_world(q, w_body))
            self.pub_vel_local.publish(vl)
        if wanted(self.pub_vel_body):
            vb = TwistStamped()
            vb.header.stamp, vb.header.frame_id = pose.header.stamp, body
            _xyz(vb.twist.linear, v_body)
            _xyz(vb.twist.angular, w_body)
            self.pub_vel_body.publish(vb)
        self._broadcast_tf("local_position", pose.header.stamp, lp.position, q)

    def _broadcast_tf(self, plugin: str, stamp, position, orientation) -> None:
        """The plugin's tf.frame_id -> tf.child_frame_id transform on ``/tf`` while its ``tf.send`` is on."""
        c = self.cfg[plugin]
        if not c["tf.send"]:
            return
        if self.pub_tf is None:
            from tf2_msgs.msg import TFMessage  # only a node that broadcasts needs it

            self._tf_message = TFMessage
            self.pub_tf = lean_publisher(self, TFMessage, "/tf", TF_QOS)
        if not wanted(self.pub_tf):
            return
        t = TransformStamped()
        t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, c["tf.frame_id"], c["tf.child_frame_id"]
        _xyz(t.transform.translation, position)
        _quat(t.transform.rotation, orientation)
        self.pub_tf.publish(self._tf_message(transforms=[t]))

    def publish_imu(self, att) -> None:
        if not wanted(self.pub_imu):
            return
        icfg = self.cfg["imu"]
        m = self._header(Imu(), icfg["frame_id"], att.stamp)
        _quat(m.orientation, att.orientation)
        _xyz(m.angular_velocity, att.angular_velocity)
        m.orientation_covariance = _cov3(icfg["orientation_stdev"])
        m.angular_velocity_covariance = _cov3(icfg["angular_velocity_stdev"])
        if self._linear_acceleration is not None:
            _xyz(m.linear_acceleration, self._linear_acceleration)
            m.linear_acceleration_covariance = _cov3(icfg["linear_acceleration_stdev"])
        else:
            m.linear_acceleration_covariance[0] = -1.0
        self.pub_imu.publish(m)

    def on_fcu_message(self, msg) -> None:
        """The plugin telemetry beyond state, local position and attitude (on the link's thread)."""
        handler = self._MESSAGE_HANDLERS.get(msg.get_type())
        if handler is not None:
            handler(self, msg)

    def _on_home_position(self, msg) -> None:
        h = telemetry.home_position(msg)
        self.map_origin.set(h.latitude, h.longitude, h.altitude, from_home=True)
        m = self._header(HomePosition(), "", h.time_usec / 1e6)
        m.geo.latitude, m.geo.longitude, m.geo.altitude = h.latitude, h.longitude, h.altitude
        _xyz(m.position, h.position)
        _quat(m.orientation, h.orientation)
        _xyz(m.approach, h.approach)
        self.pub_home.publish(m)

    def _on_global_position(self, msg) -> None:
        g = self.cfg["global_position"]
        pubs = (self.pub_gp_fix, self.pub_gp_local, self.pub_gp_rel_alt, self.pub_gp_hdg)
        if not g["tf.send"] and not any(wanted(p) for p in pubs):
            return
        gp = telemetry.global_position(msg)
        fix = self._header(NavSatFix(), g["child_frame_id"], gp.time_boot_ms / 1e3)
        fix.latitude, fix.longitude, fix.altitude = gp.latitude, gp.longitude, gp.altitude
        fix.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN
        if wanted(self.pub_gp_fix):
            self.pub_gp_fix.publish(fix)
        local = self.map_origin.local(gp, g["use_relative_alt"])
        att = self.link.attitude
        orientation = att.orientation if att is not None else [1.0, 0.0, 0.0, 0.0]
        if wanted(self.pub_gp_local):
            odom = Odometry()
            odom.header.stamp, odom.header.frame_id = fix.header.stamp, g["frame_id"]
            odom.child_frame_id = g["child_frame_id"]
            _xyz(odom.pose.pose.position, local)
            _quat(odom.pose.pose.orientation, orientation)
            for i in (21, 28, 35):
                odom.pose.covariance[i] = float(g["rot_covariance"])
            _xyz(odom.twist.twist.linear, gp.velocity)
            odom.twist.covariance[0] = -1.0
            self.pub_gp_local.publish(odom)
        if wanted(self.pub_gp_rel_alt):
            self.pub_gp_rel_alt.publish(Float64(data=gp.relative_alt))
        if wanted(self.pub_gp_hdg):
            self.pub_gp_hdg.publish(Float64(data=gp.compass_hdg))
        self._broadcast_tf("global_position", fix.header.stamp, local, orientation)

    def _publish_battery(self, b: telemetry.Battery) -> None:
        m = self._header(BatteryState(), "")
        m.voltage, m.current, m.percentage, m.temperature = b.voltage, b.current, b.percentage, b.temperature
        m.charge = m.capacity = m.design_capacity = math.nan
        m.cell_voltage = [float(v) for v in b.cell_voltage]
        m.power_supply_status = BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
        m.present = True
        self.pub_battery.publish(m)

    def _on_sys_status(self, msg) -> None:
        if not self._battery_status_seen and wanted(self.pub_battery):
            self._publish_battery(telemetry.battery_from_sys_status(msg))

    def _on_battery_status(self, msg) -> None:
        if int(msg.id) != 0:
            return
        self._battery_status_seen = True
        if wanted(self.pub_battery):
            self._publish_battery(telemetry.battery_from_battery_status(msg))

    def _on_statustext(self, msg) -> None:
        severity, text = telemetry.statustext(msg)
        level = _STATUSTEXT_LEVELS[severity] if 0 <= severity < len(_STATUSTEXT_LEVELS) else "info"
        # one call site per level: rclpy refuses a call site whose severity changes between calls
        log = self.get_logger()
        if level == "error":
            log.error(f"FCU: {text}")
        elif level == "warning":
            log.warning(f"FCU: {text}")
        elif level == "debug":
            log.debug(f"FCU: {text}")
        else:
            log.info(f"FCU: {text}")
        m = self._header(StatusText(), "")
        m.severity, m.text = severity, text
        self.pub_statustext.publish(m)

    def _on_imu(self, msg) -> None:
        if msg.get_type() == "HIGHRES_IMU":
            self._highres_imu_seen = True
        elif self._highres_imu_seen:
            return
        raw = telemetry.imu_raw(msg)
        if raw is None:
            return
        gyro, acc = raw
        self._linear_acceleration = acc
        if not wanted(self.pub_imu_raw):
            return
        icfg = self.cfg["imu"]
        stamp = msg.time_usec / 1e6 if hasattr(msg, "time_usec") else msg.time_boot_ms / 1e3
        m = self._header(Imu(), icfg["frame_id"], stamp)
        _xyz(m.angular_velocity, gyro)
        _xyz(m.linear_acceleration, acc)
        m.orientation_covariance[0] = -1.0
        m.angular_velocity_covariance = _cov3(icfg["angular_velocity_stdev"])
        m.linear_acceleration_covariance = _cov3(icfg["linear_acceleration_stdev"])
        self.pub_imu_raw.publish(m)

    def _on_position_target(self, msg) -> None:
        if not wanted(self.pub_target_local):
            return
        t = telemetry.target_local(msg)
        m = self._header(PositionTarget(), "", t["time_boot_ms"] / 1e3)
        m.coordinate_frame, m.type_mask = t["coordinate_frame"] & 0xFF, t["type_mask"] & 0xFFFF
        _xyz(m.position, t["position"])
        _xyz(m.velocity, t["velocity"])
        _xyz(m.acceleration_or_force, t["acceleration"])
        m.yaw, m.yaw_rate = t["yaw"], t["yaw_rate"]
        self.pub_target_local.publish(m)

    def _on_attitude_target(self, msg) -> None:
        if not wanted(self.pub_target_attitude):
            return
        t = telemetry.target_attitude(msg)
        m = self._header(AttitudeTarget(), "", t["time_boot_ms"] / 1e3)
        m.type_mask = t["type_mask"] & 0xFF
        _quat(m.orientation, t["orientation"])
        _xyz(m.body_rate, t["body_rate"])
        m.thrust = t["thrust"]
        self.pub_target_attitude.publish(m)

    _MESSAGE_HANDLERS = {
        "HOME_POSITION": _on_home_position,
        "GLOBAL_POSITION_INT": _on_global_position,
        "SYS_STATUS": _on_sys_status,
        "BATTERY_STATUS": _on_battery_status,
        "STATUSTEXT": _on_statustext,
        "HIGHRES_IMU": _on_imu,
        "SCALED_IMU": _on_imu,
        "POSITION_TARGET_LOCAL_NED": _on_position_target,
        "ATTITUDE_TARGET": _on_attitude_target,
    }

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
        self.link.send_velocity([lin.x, lin.y, lin.z], az, frame=_FRAMES[self.cfg["setpoint_velocity"]["mav_frame"]])

    def on_position_local(self, msg: PoseStamped) -> None:
        """setpoint_position/local: SET_POSITION_TARGET_LOCAL_NED with position and yaw (type mask 2552)."""
        p, o = msg.pose.position, msg.pose.orientation
        if not _finite(p.x, p.y, p.z, o.x, o.y, o.z, o.w) or (o.x, o.y, o.z, o.w) == (0.0, 0.0, 0.0, 0.0):
            return self._drop("setpoint_position/local")
        yaw = telemetry.yaw_of(frames.quat_from_ros(o.x, o.y, o.z, o.w))
        self.link.send_position_target(
            _FRAMES[self.cfg["setpoint_position"]["mav_frame"]],
            telemetry.TYPE_MASK_POSITION_YAW,
            [p.x, p.y, p.z],
            yaw=yaw,
        )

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

    def on_raw_attitude(self, msg: AttitudeTarget) -> None:
        """setpoint_raw/attitude: SET_ATTITUDE_TARGET (orientation and body rates to NED/FRD, thrust scaled by
        setpoint_raw's thrust_scaling and clipped to [0, 1])."""
        o, r = msg.orientation, msg.body_rate
        if not _finite(o.x, o.y, o.z, o.w, r.x, r.y, r.z, msg.thrust):
            return self._drop("setpoint_raw/attitude")
        q = frames.quat_from_ros(o.x, o.y, o.z, o.w)
        if not msg.type_mask & AttitudeTarget.IGNORE_ATTITUDE and not any(q):
            return self._drop("setpoint_raw/attitude (zero quaternion)")
        if not any(q):
            q = frames.quat_from_euler(0.0, 0.0, 0.0)
        out = telemetry.attitude_setpoint(
            q, [r.x, r.y, r.z], float(msg.thrust), self.cfg["setpoint_raw"]["thrust_scaling"]
        )
        if out is None:
            self.get_logger().error(
                "setpoint_raw/attitude with thrust but thrust_scaling unset (setpoint_raw node): ignored",
                throttle_duration_sec=5.0,
            )
            return
        q_ned, rates_frd, thrust = out
        mav = self.link.mavlink
        self.link.send_message(
            mav.set_attitude_target_encode(
                int(time.monotonic() * 1000) & 0xFFFFFFFF,  # time_boot_ms of this end, as for the other setpoints
                self.link.target_system_id,
                self.link.target_component_id,
                int(msg.type_mask) & 0xFF,
                [float(c) for c in q_ned],
                *(float(c) for c in rates_frd),
                float(thrust),
            )
        )

    def on_statustext_send(self, msg: StatusText) -> None:
        text = msg.text.encode("utf-8", "replace")
        if len(text) > 50:
            self.get_logger().warning("statustext/send: text longer than 50 bytes, truncated")
        self.link.send_message(self.link.mavlink.statustext_encode(int(msg.severity), text[:50]))

    # ------------------------------------------------------------------ services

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

    def on_command_int(self, req, resp):
        resp.success, _ = self.link.command_int(
            int(req.command),
            int(req.frame),
            (req.param1, req.param2, req.param3, req.param4),
            int(req.x),
            int(req.y),
            float(req.z),
            current=int(req.current),
            autocontinue=int(req.autocontinue),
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

    def on_set_stream_rate(self, req, resp):
        """REQUEST_DATA_STREAM, as MAVROS sends it (PX4 ignores it; set_message_interval is what it honours)."""
        mav = self.link.mavlink
        self.link.send_message(
            mav.request_data_stream_encode(
                self.link.target_system_id,
                self.link.target_component_id,
                int(req.stream_id),
                int(req.message_rate),
                1 if req.on_off else 0,
            )
        )
        return resp

    def on_set_message_interval(self, req, resp):
        """MAV_CMD_SET_MESSAGE_INTERVAL: rate < 0 stops the message, 0 restores its default, else 1e6 / rate us."""
        rate = float(req.message_rate)
        interval_us = -1.0 if rate < 0 else 0.0 if rate == 0 else 1e6 / rate
        resp.success, _ = self.link.command_long(MAV_CMD_SET_MESSAGE_INTERVAL, float(req.message_id), interval_us)
        return resp

    def on_home_req_update(self, req, resp):
        resp.success, result = self.link.command_long(MAV_CMD_GET_HOME_POSITION)
        resp.message = "" if resp.success else f"MAV_RESULT {result}"
        return resp

    # ------------------------------------------------------------------ FCU parameters

    def on_param_pull(self, req, resp):
        resp.success, resp.param_received = self.fcu_params.pull(force=bool(req.force_pull))
        for name, value in sorted(self.fcu_params.values.items()):
            self._mirror_param(name, value)
        return resp

    def on_param_set(self, req, resp):
        t = req.value.type
        if t == ParameterType.PARAMETER_INTEGER:
            value = int(req.value.integer_value)
        elif t == ParameterType.PARAMETER_DOUBLE:
            value = float(req.value.double_value)
        else:
            self.plugin_nodes["param"].get_logger().error(f"param/set {req.param_id}: only integer or double values")
            resp.success = False
            return resp
        resp.success, now = self.fcu_params.set(req.param_id, value)
        resp.value = _parameter_value(now)
        return resp

    def _mirror_param(self, name: str, value) -> None:
        """Show an FCU parameter as a ROS parameter of the ``param`` node (declared on first sight)."""
        node = self.plugin_nodes["param"]
        self._mirroring.active = True
        try:
            if node.has_parameter(name):
                if node.get_parameter(name).value != value:
                    node.set_parameters([Parameter(name, value=value)])
            else:
                node.declare_parameter(name, value, ParameterDescriptor(description="FCU parameter"))
        except Exception as exc:  # noqa: BLE001 (a name ROS refuses; the FCU table keeps it)
            node.get_logger().debug(f"FCU parameter {name} not mirrored: {exc}")
        finally:
            self._mirroring.active = False

    def _on_param_node_set(self, parameters) -> SetParametersResult:
        """``ros2 param set <ns>/mavros/param NAME value``: PARAM_SET to the FCU, accepted once the FCU echoes it."""
        if getattr(self._mirroring, "active", False):
            return SetParametersResult(successful=True)
        for p in parameters:
            if p.name not in self.fcu_params.values:
                continue
            if p.type_ not in (Parameter.Type.INTEGER, Parameter.Type.DOUBLE):
                return SetParametersResult(successful=False, reason=f"{p.name}: an integer or a double")
            ok, now = self.fcu_params.set(p.name, p.value)
            if not ok:
                return SetParametersResult(successful=False, reason=f"{p.name}: the FCU holds {now}")
        return SetParametersResult(successful=True)

    def start_helpers(self):
        """The setpoint path wants the lowest latency: a single-threaded executor (rclpy's multi-threaded one costs
        ~2 ms more per setpoint here), shared with whatever nodes this process hosts. The services block on the
        FCU's answer, so the plugin nodes get a multi-threaded executor of their own in another thread, and a slow
        or silent FCU never stalls the setpoint stream (tests/test_reliability_bridge.py). rclpy's experimental
        EventsExecutor busy-looped at 100 % CPU without dispatching and ignored SIGTERM (rclpy 7.1.6). Returns the
        function that stops it and the FCU reader (:func:`uav_common.node.spin_nodes` calls both when the spin
        ends): a signal has shut the context down by then, and a reader still running would fail on every message
        while the other nodes of a container are destroyed."""
        services = MultiThreadedExecutor(num_threads=4)
        for node in self.plugin_nodes.values():
            services.add_node(node)
        serving = threading.Event()
        serving.set()

        def serve() -> None:
            while serving.is_set() and services.context.ok():
                services.spin_once(timeout_sec=0.2)

        thread = threading.Thread(target=serve, name="mavros-plugins", daemon=True)
        thread.start()

        def stop() -> None:
            # out of the wait first: rclpy's shutdown() destroys the executor's guard conditions without waiting
            # for a thread still spinning it, which then fails on the destroyed guard
            serving.clear()
            services.wake()
            thread.join(timeout=2.0)
            services.shutdown(timeout_sec=1.0)
            self.link.stop_reading()

        return stop


def _parameter_value(value) -> ParameterValue:
    if isinstance(value, int) and not isinstance(value, bool):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    if isinstance(value, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    return ParameterValue(type=ParameterType.PARAMETER_NOT_SET)


COMPONENT = BridgeNode
"""What a container (``uav_bringup container``) builds for ``offboard_bridge bridge_node``."""


def main(args=None) -> int:
    return run_node(BridgeNode, args)


if __name__ == "__main__":
    sys.exit(main())
