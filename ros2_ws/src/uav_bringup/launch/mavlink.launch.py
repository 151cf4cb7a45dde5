# GENERATED from uav_bringup/profiles.py by `python -m uav_bringup.profiles --write-launch`: do not edit.
"""ros2 launch uav_bringup mavlink.launch.py [ARG:=VALUE ...]

Profile `mavlink`: bridge + delta + policy against an external autopilot (PX4 SITL or hardware) at fcu_url.
The same node set as `./deltanav up mavlink` (both come from uav_bringup.profiles).

Arguments (default):
  namespace:=''                                                                                                                                                         the vehicle's namespace ('' = root; e.g. uav1)
  fcu_url:=udp://127.0.0.1:14540@127.0.0.1:14557                                                                                                                        MAVLink endpoint of the autopilot (MAVROS syntax: udp://, serial://)
  policy:=gru_delta                                                                                                                                                     policy_node policy: a shipped name (gru_delta, gru, lstm, baseline) or a checkpoint path
  record:=false                                                                                                                                                         also start the recorder (uav_bringup record)
  record_output:=''                                                                                                                                                     recorder output bag (up: default runs/<name>/bag; '' = the recorder's default)
  record_topics:=scan scan_delta sim/ground_truth/odom sim/episode sim/goal mavros/state mavros/local_position/odom mavros/setpoint_velocity/cmd_vel agent/step /clock  what the recorder records (relative names resolve in the vehicle namespace; '-a' = all)
  respawn:=false                                                                                                                                                        restart nodes that exit (like `up --restart always`)
  stop_on_exit:=false                                                                                                                                                   end the launch when a node exits (like `up --stop-on-exit`; false: the others keep running)
  overrides:=''                                                                                                                                                         parameter overrides 'NODE.param=value ...' (like `up --set`)

Nodes with the defaults:
  /bridge: offboard_bridge bridge_node
      parameters: fcu_url='udp://127.0.0.1:14540@127.0.0.1:14557'
  /delta: lidar_delta delta_node
  /policy: ppo_gru_agent policy_node
      parameters: policy='gru_delta'
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PROFILE = 'mavlink'

# (name, default, description, choices): the options of profile 'mavlink'
ARGUMENTS = [
    ('namespace', '', "the vehicle's namespace ('' = root; e.g. uav1)", None),
    ('fcu_url', 'udp://127.0.0.1:14540@127.0.0.1:14557', 'MAVLink endpoint of the autopilot (MAVROS syntax: udp://, serial://)', None),
    ('policy', 'gru_delta', 'policy_node policy: a shipped name (gru_delta, gru, lstm, baseline) or a checkpoint path', None),
    ('record', 'false', 'also start the recorder (uav_bringup record)', None),
    ('record_output', '', "recorder output bag (up: default runs/<name>/bag; '' = the recorder's default)", None),
    ('record_topics', 'scan scan_delta sim/ground_truth/odom sim/episode sim/goal mavros/state mavros/local_position/odom mavros/setpoint_velocity/cmd_vel agent/step /clock', "what the recorder records (relative names resolve in the vehicle namespace; '-a' = all)", None),
]


def _true(text):
    return str(text).strip().lower() in ('1', 'true', 'yes', 'on')


def _nodes(context, *args, **kwargs):
    from uav_bringup import profiles  # the one description of the node sets

    values = {a[0]: LaunchConfiguration(a[0]).perform(context) for a in ARGUMENTS}
    overrides = LaunchConfiguration('overrides').perform(context)
    respawn = _true(LaunchConfiguration('respawn').perform(context))
    stop_on_exit = _true(LaunchConfiguration('stop_on_exit').perform(context))
    actions = []
    for spec in profiles.build_from_launch(PROFILE, values, overrides).nodes:
        # a node that exits leaves the others running (the sim's failsafe acts), unless asked otherwise
        extra = {'respawn': True, 'respawn_delay': 2.0} if respawn and not spec.ends_run else {}
        if spec.ends_run or (stop_on_exit and not respawn):
            extra = {'on_exit': Shutdown()}
        actions.append(Node(
            package=spec.package,
            executable=spec.executable,
            name=spec.name,
            namespace=spec.namespace or None,
            parameters=[dict(spec.parameters)],
            remappings=list(spec.remappings),
            arguments=list(spec.arguments),
            output='screen',
            **extra,
        ))
    return actions


def generate_launch_description():
    declared = [
        DeclareLaunchArgument(n, default_value=d, description=h, **({'choices': list(c)} if c else {}))
        for n, d, h, c in ARGUMENTS
    ]
    declared += [
        DeclareLaunchArgument('respawn', default_value='false', description='restart nodes that exit',
                              choices=['true', 'false']),
        DeclareLaunchArgument('stop_on_exit', default_value='false',
                              description='end the launch when a node exits (default: the others keep running)',
                              choices=['true', 'false']),
        DeclareLaunchArgument('overrides', default_value='', description="parameter overrides 'NODE.param=value ...'"),
    ]
    return LaunchDescription(declared + [OpaqueFunction(function=_nodes)])
