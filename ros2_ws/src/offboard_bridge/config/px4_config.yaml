# MAVROS 2 plugin configuration for a PX4 autopilot, in the layout of MAVROS's launch/px4_config.yaml:
# one block per plugin node, matched by name in any namespace (/**/<plugin>), so the same file configures
# a real MAVROS and deltanav's bridge_node:
#   ./deltanav run offboard_bridge bridge_node --ros-args --params-file <this file>
# Plugins the bridge does not emulate keep their blocks; ROS ignores parameters no node declares.

/**:
  ros__parameters:
    startup_px4_usb_quirk: false

# ---- system plugins

/**/sys:
  ros__parameters:
    min_voltage: [10.0]     # V per battery, for diagnostics
    disable_diag: false
    heartbeat_rate: 1.0     # Hz of the companion's HEARTBEAT
    conn_timeout: 10.0      # s without an FCU HEARTBEAT until disconnected

/**/time:
  ros__parameters:
    time_ref_source: "fcu"
    timesync_mode: MAVLINK  # NONE, MAVLINK, ONBOARD or PASSTHROUGH
    timesync_avg_alpha: 0.6
    timesync_rate: 10.0     # Hz of TIMESYNC requests (0: none)
    system_time_rate: 1.0   # Hz of SYSTEM_TIME to the FCU (0: none)

# ---- plugins (alphabetical)

/**/cmd:
  ros__parameters:
    use_comp_id_system_control: false

/**/global_position:
  ros__parameters:
    frame_id: "map"
    child_frame_id: "base_link"
    rot_covariance: 99999.0
    gps_uere: 1.0           # m, user equivalent range error
    use_relative_alt: true  # global_position/local z: altitude above home
    tf.send: false
    tf.frame_id: "map"
    tf.global_frame_id: "earth"
    tf.child_frame_id: "base_link"

/**/imu:
  ros__parameters:
    frame_id: "base_link"
    linear_acceleration_stdev: 0.0003
    angular_velocity_stdev: 0.0003490659  # 0.02 deg/s
    orientation_stdev: 1.0
    magnetic_stdev: 0.0

/**/local_position:
  ros__parameters:
    frame_id: "map"
    tf.send: false
    tf.frame_id: "map"
    tf.child_frame_id: "base_link"
    tf.send_fcu: false

/**/setpoint_accel:
  ros__parameters:
    send_force: false

/**/setpoint_attitude:
  ros__parameters:
    reverse_thrust: false
    use_quaternion: false
    tf.listen: false
    tf.frame_id: "map"
    tf.child_frame_id: "target_attitude"
    tf.rate_limit: 50.0

/**/setpoint_raw:
  ros__parameters:
    thrust_scaling: 1.0     # PX4 takes normalised thrust (0..1) as given

/**/setpoint_position:
  ros__parameters:
    tf.listen: false
    tf.frame_id: "map"
    tf.child_frame_id: "target_position"
    tf.rate_limit: 50.0
    mav_frame: LOCAL_NED

/**/setpoint_velocity:
  ros__parameters:
    mav_frame: LOCAL_NED

/**/mission:
  ros__parameters:
    pull_after_gcs: true
    use_mission_item_int: true
