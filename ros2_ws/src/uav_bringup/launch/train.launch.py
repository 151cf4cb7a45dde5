# GENERATED from uav_bringup/profiles.py by `python -m uav_bringup.profiles --write-launch`: do not edit.
"""ros2 launch uav_bringup train.launch.py [ARG:=VALUE ...]

Profile `train`: N sims in lockstep (namespaces uavK), a bridge (+delta) + policy each, one trainer over all.
The same node set as `./deltanav up train` (both come from uav_bringup.profiles).

Arguments (default):
  sims:=2              number of sims started here
  sim_offset:=0        index of the first sim here (namespaces uav<offset>...; spread over machines)
  total_sims:=0        sims the trainer listens to, over all machines (0 = sim_offset + sims)
  trainer:=true        start the trainer here
  variant:=gru_delta   model variant (delta nodes only for gru_delta) (gru_delta|gru|lstm)
  world:=corridor      sim world (corridor|tunnel)
  layout:=-1           obstacle layout (0-5; -1: a random one per episode, from the seed)
  seed:=0              sim seed (train: vehicle k gets seed+k)
  clock:=lockstep      lockstep (as fast as the chain allows) or realtime (realtime|lockstep)
  respawn:=false       restart nodes that exit (like `up --restart always`)
  stop_on_exit:=false  end the launch when a node exits (like `up --stop-on-exit`; false: the others keep running)
  overrides:=''        parameter overrides 'NODE.param=value ...' (like `up --set`)

Nodes with the defaults:
  /uav0/sim: uav_sim sim_node
      parameters: world='corridor', layout=-1, seed=0, clock_mode='lockstep', mavlink_instance=0, mavlink_local_port=14580, mavlink_remote_port=14540, lockstep_timeout=5.0
      remappings: /clock -> /uav0/clock
  /uav0/bridge: offboard_bridge bridge_node
      parameters: fcu_url='udp://127.0.0.1:14540@127.0.0.1:14580', use_sim_time=true, time.timesync_mode='PASSTHROUGH'
      remappings: /clock -> /uav0/clock
  /uav0/delta: lidar_delta delta_node
      parameters: use_sim_time=true, max_wait=1.0
      remappings: /clock -> /uav0/clock
  /uav0/policy: ppo_gru_agent policy_node
      parameters: policy='topic:gru_delta', world='corridor', deterministic=false, use_sim_time=true, max_wait=1.0
      remappings: /clock -> /uav0/clock, agent/policy -> /agent/policy
  /uav1/sim: uav_sim sim_node
      parameters: world='corridor', layout=-1, seed=1, clock_mode='lockstep', mavlink_instance=1, mavlink_local_port=14581, mavlink_remote_port=14541, lockstep_timeout=5.0
      remappings: /clock -> /uav1/clock
  /uav1/bridge: offboard_bridge bridge_node
      parameters: fcu_url='udp://127.0.0.1:14541@127.0.0.1:14581', use_sim_time=true, time.timesync_mode='PASSTHROUGH'
      remappings: /clock -> /uav1/clock
  /uav1/delta: lidar_delta delta_node
      parameters: use_sim_time=true, max_wait=1.0
      remappings: /clock -> /uav1/clock
  /uav1/policy: ppo_gru_agent policy_node
      parameters: policy='topic:gru_delta', world='corridor', deterministic=false, use_sim_time=true, max_wait=1.0
      remappings: /clock -> /uav1/clock, agent/policy -> /agent/policy
  /trainer: ppo_gru_agent trainer_node
      parameters: variant='gru_delta', seed=0, namespaces=["/uav0", "/uav1"]
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PROFILE = 'train'

# (name, default, description, choices): the options of profile 'train'
ARGUMENTS = [
    ('sims', '2', 'number of sims started here', None),
    ('sim_offset', '0', 'index of the first sim here (namespaces uav<offset>...; spread over machines)', None),
    ('total_sims', '0', 'sims the trainer listens to, over all machines (0 = sim_offset + sims)', None),
    ('trainer', 'true', 'start the trainer here', None),
    ('variant', 'gru_delta', 'model variant (delta nodes only for gru_delta)', ('gru_delta', 'gru', 'lstm')),
    ('world', 'corridor', 'sim world', ('corridor', 'tunnel')),
    ('layout', '-1', 'obstacle layout (0-5; -1: a random one per episode, from the seed)', None),
    ('seed', '0', 'sim seed (train: vehicle k gets seed+k)', None),
    ('clock', 'lockstep', 'lockstep (as fast as the chain allows) or realtime', ('realtime', 'lockstep')),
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
