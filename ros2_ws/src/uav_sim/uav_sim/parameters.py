"""The parameters of ``sim_node`` (plain data: read by the node, the supervisor, the docs and the tests).

The node builds a :class:`~uav_sim.sim_runner.RunnerConfig` from them and validates it as the env validates its
own :class:`~uav_sim.simulator.SimConfig`, so the node and the env accept the same values.
"""

from uav_common.parameters import Param

from .world import MAX_CORRIDOR_NARROWING, NUM_CORRIDOR_LAYOUTS, WORLDS

CASTERS = ("analytic", "pybullet")
CLOCK_MODES = ("realtime", "lockstep")
MAX_MAVLINK_INSTANCE = 99

SIM_NODE = (
    Param("world", "corridor", "the world flown: corridor (training) or tunnel (unseen test world)", choices=WORLDS),
    Param(
        "layout",
        -1,
        "static obstacle layout (corridor 0-5, tunnel 0); -1: one drawn per episode",
        min=-1,
        max=NUM_CORRIDOR_LAYOUTS - 1,
    ),
    Param(
        "lidar_noise_std",
        None,
        "LiDAR range noise sigma (m)",
        type="double",
        min=0.0,
        unset="the world's: corridor 0.01, tunnel 0.03",
    ),
    Param(
        "clock_mode",
        "realtime",
        "realtime (20 Hz wall-clock timer) or lockstep (a step per policy answer)",
        choices=CLOCK_MODES,
    ),
    Param(
        "lockstep_timeout",
        0.5,
        "lockstep: s to wait for the policy's answer before stepping anyway",
        min=0.001,
        max=3600.0,
        read_only=False,
    ),
    Param("max_episodes", 0, "stop stepping after this many episodes; 0: no limit", min=0, read_only=False),
    Param("frame_id", "base_scan", "frame_id of the published scans", nonempty=True),
    Param(
        "mavlink_local_port", 0, "UDP port the MAVLink endpoint binds; 0: 14580 + mavlink_instance", min=0, max=65535
    ),
    Param("mavlink_remote_port", 0, "UDP port MAVLink goes to; 0: PX4 SITL's for mavlink_instance", min=0, max=65535),
    Param("num_dynamic_obstacles", -1, "moving obstacles; -1: the world's (corridor 7, tunnel 5)", min=-1, max=20),
    Param("obstacle_speed_scale", 1.0, "multiplies every moving obstacle's speed", min=0.0, max=5.0),
    Param("obstacle_fraction", 1.0, "share of the obstacles present (< 1: a fixed curriculum stage)", min=0.0, max=1.0),
    Param("corridor_narrowing", 0.0, "corridor: half-width 3 m less U[0, this] m", min=0.0, max=MAX_CORRIDOR_NARROWING),
    Param("caster", "analytic", "LiDAR ray caster: analytic (fast) or pybullet (the reference)", choices=CASTERS),
    Param("seed", 0, "seed of the episodes (world, start, goal, movers, range noise)", min=0),
    Param("max_episode_steps", 600, "steps before an episode is truncated", min=1, max=1_000_000),
    Param(
        "mavlink_instance",
        0,
        "PX4 SITL instance number: picks the default MAVLink ports",
        min=0,
        max=MAX_MAVLINK_INSTANCE,
    ),
    Param(
        "mavlink_system_id",
        1,
        "the autopilot's MAVLink system id (PX4's MAV_SYS_ID) on both links; 0: 1 + mavlink_instance, as PX4 SITL "
        "started with -i mavlink_instance",
        min=0,
        max=255,
    ),
    Param("mavlink_bind_host", "127.0.0.1", "address the MAVLink endpoint binds", nonempty=True),
    Param(
        "mavlink_gcs",
        True,
        "PX4 SITL's ground-station link beside the offboard one (18570 + mavlink_instance "
        "-> 14550, where QGroundControl listens); false: none",
    ),
    Param(
        "mavlink_gcs_local_port",
        0,
        "UDP port the ground-station link binds; 0: 18570 + mavlink_instance",
        min=0,
        max=65535,
    ),
    Param("mavlink_gcs_remote_host", "127.0.0.1", "address the ground-station link streams to", nonempty=True),
    Param("mavlink_gcs_remote_port", 0, "UDP port the ground-station link streams to; 0: 14550", min=0, max=65535),
    Param(
        "ground_start",
        False,
        "start landed on the ground under the start point and fly as PX4 SITL's vehicle (arm, take-off to "
        "MIS_TAKEOFF_ALT, land, disarm); false: at flight altitude, on the stand, as in training",
    ),
    Param("stats_file", "", "write latency and MAVLink statistics as JSON here at exit; '': none"),
    Param(
        "mavlink_signing_key_file",
        "",
        "MAVLink 2 signing key (32 bytes or 64 hex digits, mode 0600) of both links; a file not there yet: "
        "unsigned until a SETUP_SIGNING installs one (written there); '': no signing",
    ),
)

NODES = {"sim_node": SIM_NODE}
"""Executable -> its parameters (what the supervisor checks ``--set`` against)."""
