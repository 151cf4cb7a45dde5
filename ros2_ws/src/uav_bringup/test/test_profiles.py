"""The one description of the node sets (uav_bringup.profiles)."""

import pytest
import yaml

from uav_bringup import profiles
from uav_bringup.profiles import ProfileError, build, format_param_value


def test_fly_is_sim_bridge_delta_policy_with_matching_mavlink_ports():
    prof = build('fly')
    assert [(n.package, n.executable, n.label) for n in prof.nodes] == [
        ('uav_sim', 'sim_node', 'sim'),
        ('offboard_bridge', 'bridge_node', 'bridge'),
        ('lidar_delta', 'delta_node', 'delta'),
        ('ppo_gru_agent', 'policy_node', 'policy'),
    ]
    sim, bridge = prof.node('sim'), prof.node('bridge')
    assert sim.parameters['clock_mode'] == 'realtime' and not bridge.parameters['use_sim_time']
    # PX4 SITL instance 0 offboard pair: sim binds 14580 and talks to 14540, where the bridge listens
    assert (sim.parameters['mavlink_local_port'], sim.parameters['mavlink_remote_port']) == (14580, 14540)
    assert bridge.parameters['fcu_url'] == 'udp://127.0.0.1:14540@127.0.0.1:14580'
    assert prof.node('policy').parameters['policy'] == 'gru_delta'


def test_fly_options_and_record():
    prof = build('fly', {'namespace': '/uav3', 'instance': '3', 'clock': 'lockstep', 'record': 'true'})
    assert all(n.namespace == 'uav3' for n in prof.nodes)
    assert prof.node('uav3/bridge').parameters == {
        'fcu_url': 'udp://127.0.0.1:14543@127.0.0.1:14583',
        'use_sim_time': True,
        'timesync_mode': 'PASSTHROUGH',
    }
    rec = prof.node('uav3/recorder')
    assert (rec.package, rec.executable) == ('uav_bringup', 'record')
    assert rec.arguments == profiles.RECORD_TOPICS.split() and 'scan' in rec.arguments
    rec = build('fly', record=True, record_output='/tmp/b', record_topics='-a').node('recorder')
    assert rec.arguments == ['-o', '/tmp/b', '-a']
    with pytest.raises(ProfileError, match='record_topics is empty'):
        build('fly', record=True, record_topics=' ')


def test_train_namespaces_ports_clocks_and_one_trainer():
    prof = build('train', sims=3)
    labels = [n.label for n in prof.nodes]
    assert labels == [f'uav{k}/{n}' for k in range(3) for n in ('sim', 'bridge', 'delta', 'policy')] + ['trainer']
    ports = set()
    for k in range(3):
        sim = prof.node(f'uav{k}/sim')
        assert sim.parameters['seed'] == k and sim.parameters['clock_mode'] == 'lockstep'
        ports |= {sim.parameters['mavlink_local_port'], sim.parameters['mavlink_remote_port']}
        assert prof.node(f'uav{k}/bridge').parameters['fcu_url'] == f'udp://127.0.0.1:{14540 + k}@127.0.0.1:{14580 + k}'
        for name in ('sim', 'bridge', 'delta', 'policy'):
            assert ('/clock', f'/uav{k}/clock') in prof.node(f'uav{k}/{name}').remappings
        # the delta node reads no clock: no /clock subscription on a lane's step
        assert 'use_sim_time' not in prof.node(f'uav{k}/delta').parameters
        assert prof.node(f'uav{k}/bridge').parameters['use_sim_time'] is True
        assert prof.node(f'uav{k}/policy').parameters['use_sim_time'] is True
        assert ('agent/policy', '/agent/policy') in prof.node(f'uav{k}/policy').remappings
    assert len(ports) == 6
    trainer = prof.node('trainer')
    assert trainer.namespace == '' and trainer.ends_run
    assert trainer.parameters['namespaces'] == ['/uav0', '/uav1', '/uav2']


def test_train_spread_over_machines_and_variants():
    prof = build('train', sims=2, sim_offset=2, trainer=False, variant='gru')
    assert [n.label for n in prof.nodes] == [
        'uav2/sim',
        'uav2/bridge',
        'uav2/policy',
        'uav3/sim',
        'uav3/bridge',
        'uav3/policy',
    ]  # no delta for gru
    only = build('train', sims=0, total_sims=4)
    assert [n.label for n in only.nodes] == ['trainer']
    assert only.node('trainer').parameters['namespaces'] == [f'/uav{k}' for k in range(4)]
    with pytest.raises(ProfileError, match='at most 40'):
        build('train', sims=41)
    with pytest.raises(ProfileError, match='nothing to start'):
        build('train', sims=0, trainer=False)


def test_mavlink_and_replay():
    m = build('mavlink', fcu_url='serial:///dev/ttyACM0:921600')
    assert [n.label for n in m.nodes] == ['bridge', 'delta', 'policy']
    assert m.node('bridge').parameters == {'fcu_url': 'serial:///dev/ttyACM0:921600'}
    assert build('mavlink').node('bridge').parameters['fcu_url'] == profiles.DEFAULT_FCU_URL
    r = build('replay', bag='runs/x/bag', use_sim_time=True)
    assert [n.label for n in r.nodes] == ['replay', 'delta', 'policy']
    inputs = ['/scan', '/mavros/local_position/odom', '/mavros/state', '/sim/goal', '/sim/episode_end']
    assert r.node('replay').arguments == ['runs/x/bag', '--topics', *inputs, '--clock'] and r.node('replay').ends_run
    assert build('replay', bag='b', replay_topics='').node('replay').arguments == ['b']  # every topic
    assert build('replay', bag='b', namespace='uav1', replay_topics='scan /clock').node('uav1/replay').arguments == [
        'b',
        '--topics',
        '/uav1/scan',
        '/clock',
    ]
    assert r.node('policy').parameters['use_sim_time'] is True and 'use_sim_time' not in r.node('delta').parameters
    assert not any(n.package == 'uav_sim' for n in r.nodes)
    with pytest.raises(ProfileError, match='needs a bag'):
        build('replay')


def test_overrides_and_bad_input():
    prof = build(
        'train',
        sims=2,
        overrides=[
            'sim.lidar_noise_std=0.03',
            'uav1/policy.policy=ckpt/a.safetensors',
            'trainer.namespaces=[/uav0, /uav1]',
            'sim.lockstep_timeout=2',
        ],
    )
    assert prof.node('uav0/sim').parameters['lidar_noise_std'] == 0.03
    assert prof.node('uav1/sim').parameters['lidar_noise_std'] == 0.03
    assert prof.node('uav1/policy').parameters['policy'] == 'ckpt/a.safetensors'
    assert prof.node('uav0/policy').parameters['policy'] == 'topic:gru_delta'
    assert prof.node('trainer').parameters['namespaces'] == ['/uav0', '/uav1']
    assert prof.node('uav0/sim').parameters['lockstep_timeout'] == 2.0  # an integer for a double: passed as 2.0
    for bad, match in [(['ghost.x=1'], 'no node'), (['sim=1'], 'NODE.param'), (['sim.x'], 'NODE.param')]:
        with pytest.raises(ProfileError, match=match):
            build('fly', overrides=bad)
    with pytest.raises(ProfileError, match=r"no parameter 'unknown'; its parameters: caster, clock_mode, .*world"):
        build('fly', overrides=['sim.unknown=1'])
    with pytest.raises(ProfileError, match=r'max_wait = -5.0 is out of range'):
        build('fly', overrides=['delta.max_wait=-5.0'])
    with pytest.raises(ProfileError, match=r"recorder .*no parameter 'x'"):
        build('fly', record=True, overrides=['recorder.x=1'])
    with pytest.raises(ProfileError, match='unknown profile'):
        build('hover')
    with pytest.raises(ProfileError, match='unknown option'):
        build('fly', sims=2)
    with pytest.raises(ProfileError, match='not one of'):
        build('fly', world='moon')
    with pytest.raises(ProfileError, match='bad namespace'):
        build('fly', namespace='1bad')


@pytest.mark.parametrize(
    'value',
    [
        True,
        False,
        0,
        3,
        -2,
        0.5,
        1.0,
        1e-9,
        2.5e20,
        'corridor',
        'true',
        '3',
        '',
        "it's",
        'udp://:14540@127.0.0.1:14557',
        'a b',
        '[x]',
        ['/uav0', '/uav1'],
        [1, 2],
        [0.5, 1.5],
        [True, False],
        ['a,b', "c'd"],
    ],
)
def test_param_values_keep_their_type_through_yaml(value):
    # rcl parses the VALUE of `-p name:=VALUE` as YAML (checked against rclpy by hand: same types)
    assert yaml.safe_load(format_param_value(value)) == value
    assert type(yaml.safe_load(format_param_value(value))) is type(value)


def test_ros_args():
    spec = build('train', sims=1).node('uav0/policy')
    assert spec.ros_args() == [
        '--ros-args',
        '-r',
        '__node:=policy',
        '-r',
        '__ns:=/uav0',
        '-p',
        "policy:='topic:gru_delta'",
        '-p',
        'world:=corridor',
        '-p',
        'deterministic:=false',
        '-p',
        'use_sim_time:=true',
        '-p',
        'max_wait:=1.0',
        '-r',
        '/clock:=/uav0/clock',
        '-r',
        'agent/policy:=/agent/policy',
    ]


def test_compose_puts_each_vehicles_bridge_delta_policy_in_one_container_with_their_own_command_lines():
    from uav_bringup.container import parse_node

    separate = build('train', sims=2, clock='lockstep')
    composed = build('train', sims=2, clock='lockstep', compose=True)
    assert [(n.executable, n.label) for n in composed.nodes] == [
        ('sim_node', 'uav0/sim'),
        ('container', 'uav0/vehicle'),
        ('sim_node', 'uav1/sim'),
        ('container', 'uav1/vehicle'),
        ('trainer_node', 'trainer'),
    ]
    for k in range(2):
        container = composed.node(f'uav{k}/vehicle')
        assert container.package == 'uav_bringup' and container.parameters == {} and container.remappings == []
        texts = container.arguments[1::2]
        assert container.arguments[0::2] == ['--node'] * 3
        # each hosted node gets exactly the arguments it gets as a process of its own
        assert [parse_node(t) for t in texts] == [
            (n.package, n.executable, n.arguments + n.ros_args())
            for n in separate.nodes
            if n.namespace == f'uav{k}' and n.executable != 'sim_node'
        ]
    # the sims and the trainer are untouched; --set still reaches a composed node
    assert composed.node('uav0/sim') == separate.node('uav0/sim')
    assert composed.node('trainer') == separate.node('trainer')
    fly = build('fly', compose=True, overrides=['policy.max_wait=0.3'])
    assert [n.label for n in fly.nodes] == ['sim', 'vehicle']
    assert 'max_wait:=0.3' in fly.node('vehicle').arguments[-1]
