"""The parameters of ``bridge_node`` (plain data: read by the node, the supervisor, the docs and the tests).

Names and defaults as MAVROS's; ``fcu_url`` is parsed by :func:`offboard_bridge.fcu_link.parse_fcu_url`.
"""

from uav_common.parameters import Param

DEFAULT_FCU_URL = "udp://127.0.0.1:14540@127.0.0.1:14557"
"""MAVROS' px4.launch default (``udp://:14540@127.0.0.1:14557``) but bound to loopback only; reaches PX4 SITL
instance 0 and deltanav's sim endpoint alike. Give ``udp://:14540@...`` (all interfaces) to accept an FCU on
another machine."""

MAV_FRAMES = ("LOCAL_NED", "LOCAL_OFFSET_NED", "BODY_NED", "BODY_OFFSET_NED")
TIMESYNC_MODES = ("NONE", "PASSTHROUGH")

BRIDGE_NODE = (
    Param(
        "fcu_url",
        DEFAULT_FCU_URL,
        "the autopilot's MAVLink endpoint, MAVROS syntax (udp://, udp-b://, udp-pb://, "
        "tcp://, tcp-l://, serial://, serial-hwfc://)",
        nonempty=True,
    ),
    Param("gcs_url", "", "accepted for MAVROS compatibility; no GCS bridge"),
    Param("system_id", 1, "this end's MAVLink system id", min=1, max=255),
    Param("component_id", 240, "this end's MAVLink component id", min=1, max=255),
    Param("target_system_id", 1, "the autopilot's system id", min=0, max=255),
    Param("target_component_id", 1, "the autopilot's component id", min=0, max=255),
    Param("conn_timeout", 10.0, "s without a heartbeat before the FCU counts as disconnected", min=0.1, max=3600.0),
    Param("command_ack_timeout", 5.0, "s a command waits for its COMMAND_ACK", min=0.1, max=600.0),
    Param("heartbeat_rate", 1.0, "Hz of this end's heartbeat to the FCU; 0: none", min=0.0, max=100.0),
    Param(
        "setpoint_velocity.mav_frame",
        "LOCAL_NED",
        "MAVLink frame of mavros/setpoint_velocity/cmd_vel",
        choices=MAV_FRAMES,
    ),
    Param("frame_id", "map", "frame of the local position and velocity", nonempty=True),
    Param("child_frame_id", "base_link", "body frame of the odometry and the IMU", nonempty=True),
    Param(
        "time.timesync_mode",
        "NONE",
        "NONE: stamps are the receive time; PASSTHROUGH: the FCU's time_boot_ms",
        choices=TIMESYNC_MODES,
    ),
)

NODES = {"bridge_node": BRIDGE_NODE}
"""Executable -> its parameters (what the supervisor checks ``--set`` against)."""
