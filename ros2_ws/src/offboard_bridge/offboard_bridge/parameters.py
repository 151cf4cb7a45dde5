"""The parameters of ``bridge_node`` (plain data: read by the node, the supervisor, the docs and the tests).

The layout is MAVROS 2's: the main node (MAVROS's ``mavros`` UAS node, plus ``fcu_url`` and ``gcs_url`` of its
``mavros_node`` container) and one node per plugin, named as the plugin and living in the namespace ``<ns>/mavros``
(``/uav0/mavros/setpoint_velocity``), each declaring MAVROS's parameter names with MAVROS's defaults, so a MAVROS
``px4_config.yaml`` (``/**/time: ros__parameters: timesync_mode: ...``) loads unchanged. ``fcu_url`` is parsed by
:func:`offboard_bridge.fcu_link.parse_fcu_url`. The bridge honours the parameters marked "honoured"; the others are
declared for compatibility and have no effect here.
"""

from dataclasses import replace

from uav_common.parameters import Param

DEFAULT_FCU_URL = "udp://127.0.0.1:14540@127.0.0.1:14557"
"""MAVROS' px4.launch default (``udp://:14540@127.0.0.1:14557``) but bound to loopback only; reaches PX4 SITL
instance 0 and deltanav's sim endpoint alike. Give ``udp://:14540@...`` (all interfaces) to accept an FCU on
another machine."""

MAV_FRAMES = ("LOCAL_NED", "LOCAL_OFFSET_NED", "BODY_NED", "BODY_OFFSET_NED")
TIMESYNC_MODES = ("NONE", "MAVLINK", "ONBOARD", "PASSTHROUGH")
MAV_TYPES = ("ONBOARD_CONTROLLER", "GCS", "GENERIC")

PLUGIN_NAMESPACE = "mavros"
"""Plugin nodes live in ``<the main node's namespace>/mavros``, the prefix of every MAVROS topic."""

MAVROS_NODE = (
    Param(
        "fcu_url",
        DEFAULT_FCU_URL,
        "the autopilot's MAVLink endpoint, MAVROS syntax (udp://, udp-b://, udp-pb://, "
        "tcp://, tcp-l://, serial://, serial-hwfc://)",
        nonempty=True,
    ),
    Param("gcs_url", "", "accepted for MAVROS compatibility; no GCS bridge"),
    Param("fcu_protocol", "v2.0", "MAVLink version to speak (MAVLink 2 is always used)", choices=("v1.0", "v2.0")),
    Param("system_id", 1, "this end's MAVLink system id", min=1, max=255),
    Param("component_id", 191, "this end's MAVLink component id (MAV_COMP_ID_ONBOARD_COMPUTER)", min=1, max=255),
    Param("target_system_id", 1, "the autopilot's system id", min=0, max=255),
    Param("target_component_id", 1, "the autopilot's component id", min=0, max=255),
    Param(
        "fcu_signing_key_file",
        "",
        "MAVLink 2 signing key (32 bytes or 64 hex digits, mode 0600) of the FCU link; everything sent is "
        "signed, nothing unsigned is accepted (not in MAVROS; docs/design.md section 10); '': no signing",
    ),
    Param("base_link_frame_id", "base_link", "accepted for MAVROS compatibility (frames: the plugins' frame_id)"),
    Param("odom_frame_id", "odom", "accepted for MAVROS compatibility"),
    Param("map_frame_id", "map", "accepted for MAVROS compatibility"),
)

PLUGIN_NODES = {
    "sys": (
        Param("conn_timeout", 10.0, "s without a heartbeat before the FCU counts as disconnected", min=0.1, max=3600.0),
        Param("heartbeat_rate", 1.0, "Hz of this end's heartbeat to the FCU; 0: none", min=0.0, max=100.0),
        Param(
            "heartbeat_mav_type",
            "ONBOARD_CONTROLLER",
            "accepted for MAVROS compatibility (the heartbeat is ONBOARD_CONTROLLER's)",
            choices=MAV_TYPES,
        ),
        Param("min_voltage", [10.0], "V per battery for diagnostics (no diagnostics here)", type="double_array"),
        Param("disable_diag", False, "accepted for MAVROS compatibility (no diagnostics here)"),
    ),
    "time": (
        Param(
            "timesync_mode",
            "MAVLINK",
            "stamps of FCU data: MAVLINK: FCU time plus the TIMESYNC offset once it has converged (the receive time "
            "before); PASSTHROUGH: the FCU's time since boot as ROS time; NONE, ONBOARD: the receive time",
            choices=TIMESYNC_MODES,
        ),
        Param("time_ref_source", "fcu", "accepted for MAVROS compatibility"),
        Param("system_time_rate", 0.0, "accepted for MAVROS compatibility (no SYSTEM_TIME sent)", min=0.0, max=100.0),
        Param("timesync_rate", 0.0, "Hz of TIMESYNC requests in MAVLINK mode (0: none, no offset)", min=0.0, max=100.0),
        Param("convergence_window", 500, "TIMESYNC samples accepted before the offset is used", min=1, max=1_000_000),
        Param("max_rtt_sample", 10, "ms: TIMESYNC samples with a longer round trip are refused", min=1, max=60_000),
        Param("max_deviation_sample", 10, "ms: converged, samples this far off the offset are refused", min=1),
        Param("max_consecutive_high_rtt", 10, "round-trip refusals in a row before a warning", min=0),
        Param("max_consecutive_high_deviation", 10, "deviation refusals in a row before the offset resets", min=0),
    ),
    "cmd": (
        Param("command_ack_timeout", 5.0, "s a command waits for its COMMAND_ACK", min=0.1, max=600.0),
        Param("use_comp_id_system_control", False, "accepted for MAVROS compatibility"),
    ),
    "local_position": (
        Param("frame_id", "map", "frame of local_position/pose and odom", nonempty=True),
        Param("tf.send", False, "broadcast the tf.frame_id -> tf.child_frame_id transform (the local pose) on /tf"),
        Param("tf.frame_id", "map", "parent frame of that transform", nonempty=True),
        Param(
            "tf.child_frame_id",
            "base_link",
            "body frame: that transform's child, odom's child_frame_id and the frame of both velocities",
            nonempty=True,
        ),
        Param("tf.send_fcu", False, "accepted for MAVROS compatibility"),
    ),
    "global_position": (
        Param("frame_id", "map", "frame of global_position/local", nonempty=True),
        Param("child_frame_id", "base_link", "frame of global_position/global and local's child", nonempty=True),
        Param("rot_covariance", 99999.0, "attitude covariance of global_position/local", min=0.0),
        Param("gps_uere", 1.0, "accepted for MAVROS compatibility", min=0.0),
        Param("use_relative_alt", True, "global_position/local's z: altitude above home (else above the origin)"),
        Param("tf.send", False, "broadcast tf.frame_id -> tf.child_frame_id (global_position/local's pose) on /tf"),
        Param("tf.frame_id", "map", "parent frame of that transform", nonempty=True),
        Param("tf.global_frame_id", "earth", "accepted for MAVROS compatibility", nonempty=True),
        Param("tf.child_frame_id", "base_link", "child frame of that transform", nonempty=True),
    ),
    "imu": (
        Param("frame_id", "base_link", "frame of imu/data and imu/data_raw", nonempty=True),
        Param("linear_acceleration_stdev", 0.0003, "m/s^2, the covariance of imu/data_raw", min=0.0),
        Param("angular_velocity_stdev", 0.02 * 3.141592653589793 / 180.0, "rad/s, the covariances", min=0.0),
        Param("orientation_stdev", 1.0, "rad, the covariance of imu/data's orientation", min=0.0),
        Param("magnetic_stdev", 0.0, "accepted for MAVROS compatibility", min=0.0),
    ),
    "setpoint_velocity": (
        Param("mav_frame", "LOCAL_NED", "MAVLink frame of setpoint_velocity/cmd_vel", choices=MAV_FRAMES),
    ),
    "setpoint_position": (
        Param("mav_frame", "LOCAL_NED", "MAVLink frame of setpoint_position/local", choices=MAV_FRAMES),
        Param("tf.listen", False, "accepted for MAVROS compatibility (no TF listener: topics only)"),
        Param("tf.frame_id", "map", "accepted for MAVROS compatibility", nonempty=True),
        Param("tf.child_frame_id", "target_position", "accepted for MAVROS compatibility", nonempty=True),
        Param("tf.rate_limit", 50.0, "accepted for MAVROS compatibility", min=0.0),
    ),
    "setpoint_raw": (
        Param(
            "thrust_scaling",
            None,
            "factor on setpoint_raw/attitude's thrust (the result clipped to [0, 1])",
            type="double",
            unset="a nonzero thrust is refused, as MAVROS does",
        ),
    ),
    "home_position": (),
    "param": (),
}
"""Plugin node name -> its parameters (``param`` holds the FCU's parameters once pulled)."""

HONOURED = {
    "sys": ("conn_timeout", "heartbeat_rate"),
    "time": (
        "timesync_mode",
        "timesync_rate",
        "convergence_window",
        "max_rtt_sample",
        "max_deviation_sample",
        "max_consecutive_high_rtt",
        "max_consecutive_high_deviation",
    ),
    "cmd": ("command_ack_timeout",),
    "local_position": ("frame_id", "tf.send", "tf.frame_id", "tf.child_frame_id"),
    "global_position": (
        "frame_id",
        "child_frame_id",
        "rot_covariance",
        "use_relative_alt",
        "tf.send",
        "tf.frame_id",
        "tf.child_frame_id",
    ),
    "imu": ("frame_id", "linear_acceleration_stdev", "angular_velocity_stdev", "orientation_stdev"),
    "setpoint_velocity": ("mav_frame",),
    "setpoint_position": ("mav_frame",),
    "setpoint_raw": ("thrust_scaling",),
}
"""The plugin parameters the bridge acts on; they can be changed at run time (``ros2 param set``), as in MAVROS."""

PLUGIN_NODES = {
    node: tuple(replace(p, read_only=False) if p.name in HONOURED.get(node, ()) else p for p in params)
    for node, params in PLUGIN_NODES.items()
}


def all_parameters() -> tuple[Param, ...]:
    """The main node's parameters and every plugin node's, once per name: what ``-p name:=value`` on the command
    line (which reaches every node of the process) or ``./deltanav up --set bridge.name=value`` may set."""
    out = {p.name: p for p in MAVROS_NODE}
    for params in PLUGIN_NODES.values():
        for p in params:
            out.setdefault(p.name, p)
    return tuple(out.values())


NODES = {"bridge_node": all_parameters()}
"""Executable -> its parameters (what the supervisor checks ``--set`` against)."""

NODE_TABLES = {
    "bridge_node": [("the main node `<ns>/<name>` (MAVROS's `mavros`)", MAVROS_NODE)]
    + [(f"node `<ns>/mavros/{node}`", params) for node, params in PLUGIN_NODES.items() if params]
}
"""The parameters node by node, as the docs show them."""
