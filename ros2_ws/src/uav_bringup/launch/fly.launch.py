# GENERATED from uav_bringup/profiles.py by `python -m uav_bringup.profiles --write-launch`: do not edit.
"""ros2 launch uav_bringup fly.launch.py [ARG:=VALUE ...]

Profile `fly`: sim + bridge + delta + policy: one vehicle flies the shipped policy (the default graph).
The same node set as `./deltanav up fly` (both come from uav_bringup.profiles).

Arguments (default):
  namespace:=''                                                                                                                                                         the vehicle's namespace ('' = root; e.g. uav1)
  world:=corridor                                                                                                                                                       sim world (corridor|tunnel)
  layout:=-1                                                                                                                                                            obstacle layout (0-5; -1: a random one per episode, from the seed)
  seed:=0                                                                                                                                                               sim seed (train: vehicle k gets seed+k)
  policy:=gru_delta                                                                                                                                                     policy_node policy: a shipped name (gru_delta, gru, lstm, baseline) or a checkpoint path
  clock:=realtime                                                                                                                                                       realtime (wall clock, 20 Hz) or lockstep (/clock, use_sim_time) (realtime|lockstep)
  instance:=0                                                                                                                                                           MAVLink instance: sim on UDP 14580+i, bridge on 14540+i
  record:=false                                                                                                                                                         also start the recorder (uav_bringup record)
  record_output:=''                                                                                                                                                     recorder output bag (up: default runs/<name>/bag; '' = the recorder's default)
  record_topics:=scan scan_delta sim/ground_truth/odom sim/episode sim/goal mavros/state mavros/local_position/odom mavros/setpoint_velocity/cmd_vel agent/step /clock  what the recorder records (relative names resolve in the vehicle namespace; '-a' = all)
  respawn:=false                                                                                                                                                        restart nodes that exit (like `up --restart always`)
  stop_on_exit:=false                                                                                                                                                   end the launch when a node exits (like `up --stop-on-exit`; false: the others keep running)
  overrides:=''                                                                                                                                                         parameter overrides 'NODE.param=value ...' (like `up --set`)

Nodes with the defaults:
  /sim: uav_sim sim_node
      parameters: world='corridor', layout=-1, seed=0, clock_mode='realtime', mavlink_instance=0, mavlink_local_port=14580, mavlink_remote_port=14540
  /bridge: offboard_bridge bridge_node
      parameters: fcu_url='udp://127.0.0.1:14540@127.0.0.1:14580', use_sim_time=false
  /delta: lidar_delta delta_node
      parameters: use_sim_time=false
  /policy: ppo_gru_agent policy_node
      parameters: policy='gru_delta', world='corridor', use_sim_time=false
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PROFILE = 'fly'

# (name, default, description, choices): the options of profile 'fly'
ARGUMENTS = [
    ('namespace', '', "the vehicle's namespace ('' = root; e.g. uav1)", None),
    ('world', 'corridor', 'sim world', ('corridor', 'tunnel')),
    ('layout', '-1', 'obstacle layout (0-5; -1: a random one per episode, from the seed)', None),
    ('seed', '0', 'sim seed (train: vehicle k gets seed+k)', None),
    ('policy', 'gru_delta', 'policy_node policy: a shipped name (gru_delta, gru, lstm, baseline) or a checkpoint path', None),
    ('clock', 'realtime', 'realtime (wall clock, 20 Hz) or lockstep (/clock, use_sim_time)', ('realtime', 'lockstep')),
    ('instance', '0', 'MAVLink instance: sim on UDP 14580+i, bridge on 14540+i', None),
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
